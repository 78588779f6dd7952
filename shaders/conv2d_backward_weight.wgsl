// conv2d_backward_weight, stage 1 of 2: partial sums of dL/dW and dL/db over a chunk of images.
//   dW[co][ci][ky][kx] = sum_{n,y,x} dY[n][co][y][x] * X[n][ci][y+ky-p][x+kx-p],  db[co] = sum dY
// Stage 2 (conv2d_backward_weight_reduce.wgsl) adds the chunks in a fixed order, so the result is
// deterministic without float atomics.
//
// Layout: X (Cin channels) and dY (Cout channels) in the padded activation layout of conv2d.wgsl
// (PAD 3, pitch, rows); the zero border supplies the convolution's zero padding.
// Register blocking: one invocation = 4 output channels x one (ci, ky) x 8 taps kx = 0..7 (8 vec4
// accumulators). A sliding window along x makes it 1 X load + 4 dY loads per 32 FMAs. Taps kx >= k
// are computed and dropped (they may read the next row; never written anywhere).
//
// Partials (vec4 over co): part[((chunk*cobs + cob)*jcount + j)*8 + kx] with j = ci*k + ky,
// then the bias partials at part[bias_base + chunk*cobs + cob], bias_base = chunks*cobs*jcount*8.
// Grid: ceil(cobs*jcount/64) x chunks x 1, workgroup 64.
// Bindings: 0 uniform Params, 1 storage read X, 2 storage read dY, 3 storage read_write part.

struct Params {
    n: u32,
    cin: u32,
    cout: u32,
    h: u32,
    w: u32,
    k: u32,
    pitch: u32,
    rows: u32,
    cobs: u32,
    chunks: u32,
    per_chunk: u32,
    jcount: u32,
}

const PAD: u32 = 3u;

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> x: array<f32>;
@group(0) @binding(2) var<storage, read> dy: array<f32>;
@group(0) @binding(3) var<storage, read_write> part: array<vec4<f32>>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let lin = gid.x;
    let chunk = gid.y;
    if (lin >= P.cobs * P.jcount || chunk >= P.chunks) {
        return;
    }
    let cob = lin / P.jcount;
    let j = lin % P.jcount;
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
    var a7 = vec4<f32>(0.0);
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
            var v0 = x[xr];
            var v1 = x[xr + 1u];
            var v2 = x[xr + 2u];
            var v3 = x[xr + 3u];
            var v4 = x[xr + 4u];
            var v5 = x[xr + 5u];
            var v6 = x[xr + 6u];
            for (var xx = 0u; xx < P.w; xx++) {
                let v7 = x[xr + xx + 7u];
                let g = vec4<f32>(dy[d0 + xx], dy[d1 + xx], dy[d2 + xx], dy[d3 + xx]);
                a0 = fma(g, vec4<f32>(v0), a0);
                a1 = fma(g, vec4<f32>(v1), a1);
                a2 = fma(g, vec4<f32>(v2), a2);
                a3 = fma(g, vec4<f32>(v3), a3);
                a4 = fma(g, vec4<f32>(v4), a4);
                a5 = fma(g, vec4<f32>(v5), a5);
                a6 = fma(g, vec4<f32>(v6), a6);
                a7 = fma(g, vec4<f32>(v7), a7);
                ab += g;
                v0 = v1;
                v1 = v2;
                v2 = v3;
                v3 = v4;
                v4 = v5;
                v5 = v6;
                v6 = v7;
            }
        }
    }
    let o = ((chunk * P.cobs + cob) * P.jcount + j) * 8u;
    part[o + 0u] = a0 * mask;
    part[o + 1u] = a1 * mask;
    part[o + 2u] = a2 * mask;
    part[o + 3u] = a3 * mask;
    part[o + 4u] = a4 * mask;
    part[o + 5u] = a5 * mask;
    part[o + 6u] = a6 * mask;
    part[o + 7u] = a7 * mask;
    if (j == 0u) {
        part[P.chunks * P.cobs * P.jcount * 8u + chunk * P.cobs + cob] = ab * mask;
    }
}
