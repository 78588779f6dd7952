// conv2d_backward_weight_sg, stage 1 of 2 (subgroup variant of conv2d_backward_weight.wgsl, same
// params, same partials, same stage 2): partial sums of dL/dW and dL/db over a chunk of images.
//   dW[co][ci][ky][kx] = sum_{n,y,x} dY[n][co][y][x] * X[n][ci][y+ky-p][x+kx-p],  db[co] = sum dY
// Needs subgroups of at least 8 invocations.
//
// Layout: X (Cin channels) and dY (Cout channels) in the padded activation layout (PAD 3,
// pitch = align8(W) + 8, rows = H + 6), both read as vec4s. The loop runs over dY's padded
// columns in aligned vec4 steps c = 4q .. 4q+3; border columns hold zero dY and add nothing.
// Column c, tap kx needs X at padded column c + kx - p, which lies in the vec4s q-1, q, q+1 of the
// X row (a sliding window of three; the one before column 0 is taken as zeros, only border dY
// meets it), and q+1 stays inside the row's pitch for every W.
//
// One invocation = 8 output channels (groups cob = 2*wid.y and +1) x one (ci, ky) row j x K taps
// (2K vec4 accumulators over channels). Lane l loads dY of channel 8*wid.y + l%8 (one vec4 =
// 4 columns); subgroupBroadcast hands every lane the 8 channels' values, column by column, so a
// step of 4 columns is 1 dY load + 1 X load for 4*8*K multiply-adds (the UCO kernel: 5 loads per
// 4*K). db comes from each lane's own dY sums, gathered by broadcast at the end.
// Grid: ceil(jcount/WG) x ceil(cobs/2) x chunks, workgroup WG (64, or 8 for layers with few
// rows; 16 and 32 are tuning candidates), j = wid.x*WG + lane index; lanes past jcount compute a
// clamped duplicate (they must reach every broadcast) and do not write.
// Partials as stage 1 of conv2d_backward_weight.wgsl: part[((chunk*cobs + cob)*jcount + j)*8 + kx]
// (vec4 over co), bias partials at part[chunks*cobs*jcount*8 + chunk*cobs + cob].
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read X (vec4), 2 storage read dY (vec4),
// 3 storage read_write part.

// PAD (the activation layout's zero border) is appended from `engine::tensor::PAD`
// (`KernelSpec::prelude`).
override K: u32 = 5u;
// Invocations per workgroup: 64, or 8 for layers with at most 8 (ci, ky) rows (TEN's C1 has 7),
// where 64 would leave 57 lanes computing clamped duplicates.
override WG: u32 = 64u;

// v of lanes 0..3 and of lanes 4..7.
fn bcast_lo(v: f32) -> vec4<f32> {
    return vec4<f32>(subgroupBroadcast(v, 0u), subgroupBroadcast(v, 1u), subgroupBroadcast(v, 2u), subgroupBroadcast(v, 3u));
}

fn bcast_hi(v: f32) -> vec4<f32> {
    return vec4<f32>(subgroupBroadcast(v, 4u), subgroupBroadcast(v, 5u), subgroupBroadcast(v, 6u), subgroupBroadcast(v, 7u));
}

@compute @workgroup_size(WG, 1, 1)
fn main(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
    @builtin(subgroup_invocation_id) sid: u32,
) {
    let cob8 = wid.y;
    let chunk = wid.z;
    let jj = wid.x * WG + li;
    let live = jj < P.jcount;
    let j = min(jj, P.jcount - 1u);
    let ci = j / K;
    let ky = j % K;
    let p = (K - 1u) / 2u;
    let pitch4 = P.pitch / 4u;
    // This lane's dY channel; past Cout it reads channel Cout-1 and those sums are masked.
    let co_l = min(cob8 * 8u + (sid & 7u), P.cout - 1u);
    // Padded dY columns 0 .. W+2 hold the interior: that many vec4 steps.
    let steps = (P.w + PAD + 3u) / 4u;

    var a: array<vec4<f32>, 7>;
    var b: array<vec4<f32>, 7>;
    var dsum = vec4<f32>(0.0);
    let n0 = chunk * P.per_chunk;
    let n1 = min(P.n, n0 + P.per_chunk);
    for (var n = n0; n < n1; n++) {
        for (var yy = 0u; yy < P.h; yy++) {
            // X row for output row yy and tap row ky: padded row yy + ky - p + PAD.
            let xr = ((n * P.cin + ci) * P.rows + yy + ky + PAD - p) * pitch4;
            let dr = ((n * P.cout + co_l) * P.rows + yy + PAD) * pitch4;
            var prev = vec4<f32>(0.0);
            var cur = x4[xr];
            for (var q = 0u; q < steps; q++) {
                let g = dy4[dr + q];
                let nx = x4[xr + q + 1u];
                dsum += g;
                var win: array<f32, 12>;
                win[0] = prev.x;
                win[1] = prev.y;
                win[2] = prev.z;
                win[3] = prev.w;
                win[4] = cur.x;
                win[5] = cur.y;
                win[6] = cur.z;
                win[7] = cur.w;
                win[8] = nx.x;
                win[9] = nx.y;
                win[10] = nx.z;
                win[11] = nx.w;
                for (var i = 0u; i < 4u; i++) {
                    let d0 = bcast_lo(g[i]);
                    let d1 = bcast_hi(g[i]);
                    for (var kx = 0u; kx < K; kx++) {
                        // Column 4q + i + kx - p of the row: window index 4 + i + kx - p.
                        let xv = vec4<f32>(win[4u + i + kx - p]);
                        a[kx] = fma(d0, xv, a[kx]);
                        b[kx] = fma(d1, xv, b[kx]);
                    }
                }
                prev = cur;
                cur = nx;
            }
        }
    }
    // db of the 8 channels: lane c holds channel 8*cob8 + c's sum in its dsum components.
    let s = dsum.x + dsum.y + dsum.z + dsum.w;
    let db0 = bcast_lo(s);
    let db1 = bcast_hi(s);
    if (!live) {
        return;
    }
    let cob0 = cob8 * 2u;
    let co4 = vec4<u32>(cob0 * 4u) + vec4<u32>(0u, 1u, 2u, 3u);
    let m0 = select(vec4<f32>(0.0), vec4<f32>(1.0), co4 < vec4<u32>(P.cout));
    let m1 = select(vec4<f32>(0.0), vec4<f32>(1.0), co4 + vec4<u32>(4u) < vec4<u32>(P.cout));
    let o0 = ((chunk * P.cobs + cob0) * P.jcount + j) * 8u;
    let has1 = cob0 + 1u < P.cobs;
    let o1 = ((chunk * P.cobs + cob0 + 1u) * P.jcount + j) * 8u;
    for (var kx = 0u; kx < K; kx++) {
        part[o0 + kx] = a[kx] * m0;
        if (has1) {
            part[o1 + kx] = b[kx] * m1;
        }
    }
    if (j == 0u) {
        let bb = P.chunks * P.cobs * P.jcount * 8u + chunk * P.cobs + cob0;
        part[bb] = db0 * m0;
        if (has1) {
            part[bb + 1u] = db1 * m1;
        }
    }
}
