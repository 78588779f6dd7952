// conv2d_rows: Y = conv(X, W) + b, optional fused ReLU; the one-output-channel variant of
// conv2d.wgsl (same params struct, same packed weights, same result), made for layers with few
// output channels (TEN's c4: 32 -> 1). Square kernel K (pipeline constant: 1, 3, 5 or 7), zero
// padding (K-1)/2, stride 1.
//
// Layout ("padded activation", src/engine/tensor.rs): N x C x rows x pitch, row-major, f32, zero border of
// PAD = 3 pixels, pitch = align8(W) + 8, rows = H + 6; (n, c, y, x) lives at
// ((n*C + c)*rows + y + 3)*pitch + x + 3. X is read as vec4s: pitch and rows*pitch are multiples
// of 4 floats and so is x0 (a multiple of 16), so the input row [x0 - p, x0 + 16 + p) of a unit
// lies in the nv aligned vec4s from x0 (5 for K <= 5, 6 for K = 7). Columns past the row's end
// (the next row, or robust reads past the buffer) only reach outputs x >= W, never stored.
//
// Weights: `conv2d_pack` output read as f32: float ((cob*Cin + ci)*K*K + t)*4 + co%4 holds
// W[co][ci][t] for cob = co/4, tap t = ky*K + kx; then cobs bias vec4s.
//
// One invocation = one output channel co x a unit of 16 consecutive x pixels x R rows (pipeline
// constant R = 2, 4 or 8: 16 R accumulators; 4 is the rule, 2 and 8 are there for tuning). Why:
// with one output channel the 8-px x 8-channel shapes of conv2d / conv2d_sg compute 8 channels
// to keep one (c4: 37-41 ms at 640x512 on lavapipe, this kernel 10 ms). Here every FMA is kept and each input row loaded serves up to R output rows (R + K - 1 row loads per
// channel instead of R*K). co comes from workgroup_id.z, so the weights are uniform: plain loads
// from a uniform address, kept in a shift register of tap rows (wr) so that no array is indexed
// by the row loop's counter (a dynamic index puts the array in scratch memory on lavapipe and
// makes every read a per-lane gather). Loops over constants unroll; the row loop stays a loop
// (unrolled, its per-lane input loads made the code too big to run fast).
//
// Grid: x = workgroups over N images of units, y = 1, z = Cout; workgroup 64.
// tiles_x > 0: each image's units in 8x8 tiles (8 units across = 128 px, 8 bands = 8 R rows),
// workgroup_id.x = n * tiles_x * tiles_y + tile; tiles_x = 0: units numbered row after row over
// all N images (small training patches). `xblocks` holds the number of 16-px units per row.
// Invocations past the last unit or image compute on robust reads and store nothing.
//
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read X (as vec4), 2 storage read wt (as f32),
// 3 storage read_write Y.

// PAD (the activation layout's zero border) is appended from `engine::tensor::PAD`
// (`KernelSpec::prelude`).
const PX: u32 = 16u;
override R: u32 = 4u;
override K: u32 = 3u;

@compute @workgroup_size(64, 1, 1)
fn main(
    @builtin(local_invocation_index) li: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
) {
    let co = wid.z;
    let bands = (P.h + R - 1u) / R;
    var n: u32;
    var xu: u32;
    var band: u32;
    if (P.tiles_x > 0u) {
        let tiles = P.tiles_x * ((bands + 7u) / 8u);
        n = wid.x / tiles;
        let t = wid.x % tiles;
        xu = (t % P.tiles_x) * 8u + li % 8u;
        band = (t / P.tiles_x) * 8u + li / 8u;
    } else {
        let units = P.xblocks * bands;
        let i = wid.x * 64u + li;
        n = i / units;
        xu = i % P.xblocks;
        band = (i % units) / P.xblocks;
    }
    let p = (K - 1u) / 2u;
    // Offset of the first tap inside the aligned vec4 window, and the window's length.
    let off = PAD - p;
    let nv = (PX + PAD + p + 3u) / 4u;
    let kk = K * K;
    let cin = P.cin;
    let pitch4 = P.pitch / 4u;
    let plane4 = P.rows * pitch4;
    let x0 = xu * PX;
    let y0 = band * R;
    // Input row of output row y0, tap ky = 0: padded row y0 + PAD - p.
    var ib = (n * cin * P.rows + y0 + PAD - p) * pitch4 + x0 / 4u;
    let cob = co / 4u;
    var wb = cob * cin * kk * 4u + (co & 3u);
    // Sized for the largest R; every index is a constant once the loops over R, PX and K
    // unroll, so only the 16 R accumulators in use are kept.
    var acc: array<f32, 128>;
    for (var ci = 0u; ci < cin; ci++) {
        // wr[r*K + kx] = W[co][ci][iy - r][kx] at input row iy (the shift register above).
        var wr: array<f32, 56>;
        for (var iy = 0u; iy < R + K - 1u; iy++) {
            for (var i = 1u; i < R; i++) {
                for (var kx = 0u; kx < K; kx++) {
                    wr[(R - i) * K + kx] = wr[(R - i - 1u) * K + kx];
                }
            }
            for (var kx = 0u; kx < K; kx++) {
                wr[kx] = wt[wb + (min(iy, K - 1u) * K + kx) * 4u];
            }
            var v: array<f32, 24>;
            for (var q = 0u; q < nv; q++) {
                let t = x4[ib + iy * pitch4 + q];
                v[4u * q] = t.x;
                v[4u * q + 1u] = t.y;
                v[4u * q + 2u] = t.z;
                v[4u * q + 3u] = t.w;
            }
            // Output row r takes tap row iy - r: a uniform branch skips rows out of range.
            for (var r = 0u; r < R; r++) {
                if (iy >= r && iy - r < K) {
                    for (var kx = 0u; kx < K; kx++) {
                        let wk = wr[r * K + kx];
                        for (var j = 0u; j < PX; j++) {
                            acc[r * PX + j] = fma(v[j + kx + off], wk, acc[r * PX + j]);
                        }
                    }
                }
            }
        }
        ib += plane4;
        wb += kk * 4u;
    }
    if (n >= P.n) {
        return;
    }
    let bias = wt[P.cobs * cin * kk * 4u + co];
    let plane = P.rows * P.pitch;
    let yb = (n * P.cout + co) * plane + (y0 + PAD) * P.pitch + x0 + PAD;
    for (var r = 0u; r < R; r++) {
        for (var j = 0u; j < PX; j++) {
            var o = acc[r * PX + j] + bias;
            if (P.relu != 0u) {
                o = max(o, 0.0);
            }
            if (y0 + r < P.h && x0 + j < P.w) {
                y[yb + r * P.pitch + j] = o;
            }
        }
    }
}
