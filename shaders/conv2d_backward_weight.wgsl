// conv2d_backward_weight, stage 1 of 2: partial sums of dL/dW and dL/db over a chunk of images.
//   dW[co][ci][ky][kx] = sum_{n,y,x} dY[n][co][y][x] * X[n][ci][y+ky-p][x+kx-p],  db[co] = sum dY
// Stage 2 (conv2d_backward_weight_reduce.wgsl) adds the chunks in a fixed order, so the result is
// deterministic without float atomics.
//
// Layout: X (Cin channels) and dY (Cout channels) in the padded activation layout of conv2d.wgsl
// (PAD 3, pitch, rows); the zero border supplies the convolution's zero padding.
// Register blocking: one invocation = 4 output channels x one (ci, ky) x KT = k taps kx (KT vec4
// accumulators). A sliding window along x makes it 1 X load + 4 dY loads per 4*KT FMAs. KT is a
// pipeline constant (one pipeline per k), so no FMA is spent on taps that do not exist.
//
// Two mappings of invocations to work (pipeline constant UCO):
//   UCO = 1: workgroup (wx, cob, chunk), lane l -> j = wx*64 + l. Every lane of a workgroup has
//            the same output channels, so the 4 dY addresses depend only on the workgroup and
//            the loop counters: the compiler sees them uniform and loads each once for the whole
//            subgroup (on lavapipe a scalar load instead of a gather: loads decide speed there).
//            For layers with many (ci, ky) rows (jcount >= 32).
//   UCO = 0: gid.x -> (cob, j), j fastest, over cobs*jcount: packs lanes when jcount is small
//            (C1: 1 x 7 rows), at the price of per-lane dY loads.
// Lanes past the work compute a clamped duplicate and do not write.
//
// Partials (vec4 over co): part[((chunk*cobs + cob)*jcount + j)*8 + kx] with j = ci*k + ky,
// then the bias partials at part[bias_base + chunk*cobs + cob], bias_base = chunks*cobs*jcount*8.
// Grid: UCO 1: ceil(jcount/64) x cobs x chunks; UCO 0: ceil(cobs*jcount/64) x chunks x 1.
// Workgroup 64. Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read X, 2 storage read dY,
// 3 storage read_write part.

// PAD (the activation layout's zero border) is appended from `engine::tensor::PAD`
// (`KernelSpec::prelude`).
// Taps per row = the layer's k (3, 5 or 7).
override KT: u32 = 5u;
override UCO: bool = true;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) l: u32) {
    var cob: u32;
    var jj: u32;
    var chunk: u32;
    if (UCO) {
        cob = wid.y;
        jj = wid.x * 64u + l;
        chunk = wid.z;
    } else {
        let lin = wid.x * 64u + l;
        cob = lin / P.jcount;
        jj = lin % P.jcount;
        chunk = wid.y;
    }
    let live = jj < P.jcount && cob < P.cobs;
    let j = min(jj, P.jcount - 1u);
    cob = min(cob, P.cobs - 1u);
    let ci = j / P.k;
    let ky = j % P.k;
    let p = (P.k - 1u) / 2u;
    let off = PAD - p;
    let plane = P.rows * P.pitch;
    // Channels past Cout read channel Cout-1 (in bounds) and are masked to zero.
    let last = P.cout - 1u;
    let c0 = min(cob * 4u + 0u, last);
    let c1 = min(cob * 4u + 1u, last);
    let c2 = min(cob * 4u + 2u, last);
    let c3 = min(cob * 4u + 3u, last);
    let co4 = vec4<u32>(cob * 4u) + vec4<u32>(0u, 1u, 2u, 3u);
    let mask = select(vec4<f32>(0.0), vec4<f32>(1.0), co4 < vec4<u32>(P.cout));

    var a0 = vec4<f32>(0.0);
    var a1 = vec4<f32>(0.0);
    var a2 = vec4<f32>(0.0);
    var a3 = vec4<f32>(0.0);
    var a4 = vec4<f32>(0.0);
    var a5 = vec4<f32>(0.0);
    var a6 = vec4<f32>(0.0);
    var ab = vec4<f32>(0.0);

    let n0 = chunk * P.per_chunk;
    let n1 = min(P.n, n0 + P.per_chunk);
    for (var n = n0; n < n1; n++) {
        for (var yy = 0u; yy < P.h; yy++) {
            let xr = (n * P.cin + ci) * plane + (yy + off + ky) * P.pitch + off;
            let dr = (yy + PAD) * P.pitch + PAD;
            let d0 = (n * P.cout + c0) * plane + dr;
            let d1 = (n * P.cout + c1) * plane + dr;
            let d2 = (n * P.cout + c2) * plane + dr;
            let d3 = (n * P.cout + c3) * plane + dr;
            // Window v0..v(KT-2) preloaded; the last tap is loaded in the loop. Reads past the
            // row's k-1 extra columns stay inside the padded plane.
            var v0 = x[xr];
            var v1 = x[xr + 1u];
            var v2 = 0.0;
            var v3 = 0.0;
            var v4 = 0.0;
            var v5 = 0.0;
            if (KT > 3u) {
                v2 = x[xr + 2u];
                v3 = x[xr + 3u];
            }
            if (KT > 5u) {
                v4 = x[xr + 4u];
                v5 = x[xr + 5u];
            }
            for (var xx = 0u; xx < P.w; xx++) {
                let g = vec4<f32>(dy[d0 + xx], dy[d1 + xx], dy[d2 + xx], dy[d3 + xx]);
                let vn = x[xr + xx + KT - 1u];
                a0 = fma(g, vec4<f32>(v0), a0);
                a1 = fma(g, vec4<f32>(v1), a1);
                ab += g;
                if (KT == 3u) {
                    a2 = fma(g, vec4<f32>(vn), a2);
                    v0 = v1;
                    v1 = vn;
                } else if (KT == 5u) {
                    a2 = fma(g, vec4<f32>(v2), a2);
                    a3 = fma(g, vec4<f32>(v3), a3);
                    a4 = fma(g, vec4<f32>(vn), a4);
                    v0 = v1;
                    v1 = v2;
                    v2 = v3;
                    v3 = vn;
                } else {
                    a2 = fma(g, vec4<f32>(v2), a2);
                    a3 = fma(g, vec4<f32>(v3), a3);
                    a4 = fma(g, vec4<f32>(v4), a4);
                    a5 = fma(g, vec4<f32>(v5), a5);
                    a6 = fma(g, vec4<f32>(vn), a6);
                    v0 = v1;
                    v1 = v2;
                    v2 = v3;
                    v3 = v4;
                    v4 = v5;
                    v5 = vn;
                }
            }
        }
    }
    if (!live) {
        return;
    }
    let o = ((chunk * P.cobs + cob) * P.jcount + j) * 8u;
    part[o + 0u] = a0 * mask;
    part[o + 1u] = a1 * mask;
    part[o + 2u] = a2 * mask;
    if (KT > 3u) {
        part[o + 3u] = a3 * mask;
        part[o + 4u] = a4 * mask;
    }
    if (KT > 5u) {
        part[o + 5u] = a5 * mask;
        part[o + 6u] = a6 * mask;
    }
    if (j == 0u) {
        part[P.chunks * P.cobs * P.jcount * 8u + chunk * P.cobs + cob] = ab * mask;
    }
}
