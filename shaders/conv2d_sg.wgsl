// conv2d_sg: Y = conv(X, W) + b, optional fused ReLU; the subgroup variant of conv2d.wgsl (same
// params, same packed weights, same result). Square kernel K (pipeline constant: 1, 3, 5 or 7),
// zero padding (K-1)/2, stride 1. Needs subgroups of at least 8 invocations.
//
// Layout ("padded activation", src/engine/tensor.rs): N x C x rows x pitch, row-major, f32, zero border of
// PAD = 3 pixels, pitch = align8(W) + 8, rows = H + 6; (n, c, y, x) lives at
// ((n*C + c)*rows + y + 3)*pitch + x + 3. X is read as vec4s: pitch, rows*pitch and the 8-pixel
// blocks are multiples of 4 floats, so a block's input row [x0 - p, x0 + 8 + p) lies inside the
// four aligned vec4s at x0 .. x0 + 15 (p <= 3), and x0 + 15 < pitch; for K <= 3 it lies in the
// first three (NV below), and only those are loaded. No bounds checks in the loop.
//
// Weights: `conv2d_pack` output read as f32: vec4 index ((cob*Cin + ci)*K + ky)*K + kx holds
// W[4cob..4cob+3][ci][ky][kx]; then cobs bias vec4s.
//
// One invocation = 8 consecutive x pixels x 8 output channels (two vec4 groups cob, cob+1):
// 64 accumulators. Why this shape on lavapipe (llvmpipe runs 8 invocations as the lanes of one
// SIMD register): a load whose address differs per lane is a per-lane scalar loop, a load whose
// address is uniform costs a branch and a broadcast, and both cost more than the 64 multiply-adds
// they feed. So each lane loads ONE weight per tap (lane l: channel 4*(l/4) + l%4 of groups
// cob/cob+1) and subgroupBroadcast hands all 8 to every lane (a register shuffle), and the input
// row is NV (3 or 4) vec4 loads for K*8*8 multiply-adds. The kx taps (in loops of at most 4, see `tap`)
// and pixels are loops over constants that Mesa unrolls; the ky loop stays a loop (unrolling it
// too measured slower: register pressure). Partial blocks (x past W, rows past H) compute on in-range padding or robust reads
// and are not stored, so every lane reaches every subgroupBroadcast.
//
// Grid and mapping as conv2d.wgsl: x = tiles, y = 1, z = N*ceil(cobs/2), workgroup 64;
// tiles_x > 0: 8x8 tiles of (block, row); tiles_x = 0: blocks numbered row after row.
// n and cob come from workgroup_id, so the weights are the same for the whole subgroup.
//
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read X (as vec4), 2 storage read wt (as f32),
// 3 storage read_write Y.

// PAD (the activation layout's zero border) is appended from `engine::tensor::PAD`
// (`KernelSpec::prelude`).
const PX: u32 = 8u;
override K: u32 = 3u;
// Aligned vec4s that hold a block's input row: the window is v[PAD - p, PAD + PX + p), so 3 for
// K <= 3 (the 4th would be loaded for nothing) and 4 for K = 5, 7.
override NV: u32 = (PAD - (K - 1u) / 2u + PX + K - 1u + 3u) / 4u;

// Tap kx of one row: wl is this lane's weight (channel cob*4 + lane of the two groups); the
// broadcasts give every lane all 8, and 8 pixels x 8 channels take their multiply-add.
fn tap(kx: u32, wl: f32, v: ptr<function, array<f32, 16>>, a0: ptr<function, array<vec4<f32>, 8>>, a1: ptr<function, array<vec4<f32>, 8>>) {
    let off = PAD - (K - 1u) / 2u;
    let w0 = vec4<f32>(subgroupBroadcast(wl, 0u), subgroupBroadcast(wl, 1u), subgroupBroadcast(wl, 2u), subgroupBroadcast(wl, 3u));
    let w1 = vec4<f32>(subgroupBroadcast(wl, 4u), subgroupBroadcast(wl, 5u), subgroupBroadcast(wl, 6u), subgroupBroadcast(wl, 7u));
    for (var j = 0u; j < PX; j++) {
        let xv = vec4<f32>((*v)[j + kx + off]);
        (*a0)[j] = fma(xv, w0, (*a0)[j]);
        (*a1)[j] = fma(xv, w1, (*a1)[j]);
    }
}

@compute @workgroup_size(64, 1, 1)
fn main(
    @builtin(local_invocation_index) li: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(subgroup_invocation_id) sid: u32,
) {
    let zper = (P.cobs + 1u) / 2u;
    let n = wid.z / zper;
    let cob = (wid.z % zper) * 2u;
    var xb: u32;
    var oy: u32;
    if (P.tiles_x > 0u) {
        xb = (wid.x % P.tiles_x) * 8u + li % 8u;
        oy = (wid.x / P.tiles_x) * 8u + li / 8u;
    } else {
        let i = wid.x * 64u + li;
        xb = i % P.xblocks;
        oy = i / P.xblocks;
    }
    let p = (K - 1u) / 2u;
    // Offset of the first tap inside the aligned vec4 window.
    let off = PAD - p;
    let cin = P.cin;
    let kk = K * K;
    let pitch4 = P.pitch / 4u;
    let plane4 = P.rows * pitch4;
    let x0 = xb * PX;
    // Rows past H read rows further down (or past the end: robust reads); never stored.
    var ib = (n * cin * P.rows + oy + PAD - p) * pitch4 + x0 / 4u;
    // This lane's weight: group cob + l/4, channel l%4 (past the last group: the bias or robust
    // reads, for channels that are never stored).
    let lane = sid & 7u;
    var wb = ((cob + (lane >> 2u)) * cin * kk) * 4u + (lane & 3u);
    var a0: array<vec4<f32>, 8>;
    var a1: array<vec4<f32>, 8>;
    for (var ci = 0u; ci < cin; ci++) {
        for (var ky = 0u; ky < K; ky++) {
            var v: array<f32, 16>;
            for (var q = 0u; q < NV; q++) {
                let t = x4[ib + ky * pitch4 + q];
                v[4u * q] = t.x;
                v[4u * q + 1u] = t.y;
                v[4u * q + 2u] = t.z;
                v[4u * q + 3u] = t.w;
            }
            // The kx taps in two loops of at most 4: Mesa unrolls a loop only below a size limit,
            // and one loop of 7 taps (c1) stayed a loop, which put v in scratch memory (every
            // v[j + kx] a per-lane gather; c1 ran at half the speed per FMA of c2).
            for (var kx = 0u; kx < min(K, 4u); kx++) {
                tap(kx, wt[wb + (ky * K + kx) * 4u], &v, &a0, &a1);
            }
            for (var kx = 4u; kx < K; kx++) {
                tap(kx, wt[wb + (ky * K + kx) * 4u], &v, &a0, &a1);
            }
        }
        ib += plane4;
        wb += kk * 4u;
    }
    if (oy >= P.h) {
        return;
    }
    let plane = P.rows * P.pitch;
    let pix = (oy + PAD) * P.pitch + x0 + PAD;
    let bb = P.cobs * cin * kk * 4u + cob * 4u;
    for (var c = 0u; c < 8u; c++) {
        let co = cob * 4u + c;
        if (co < P.cout) {
            let bias = wt[bb + c];
            let yb = (n * P.cout + co) * plane + pix;
            for (var j = 0u; j < PX; j++) {
                var o = select(a0[j][c & 3u], a1[j][c & 3u], c >= 4u) + bias;
                if (P.relu != 0u) {
                    o = max(o, 0.0);
                }
                if (x0 + j < P.w) {
                    y[yb + j] = o;
                }
            }
        }
    }
}
