// winograd_filter: Winograd's filter transform U = G g G^T of every filter of one layer, read from
// the flat parameter buffer, for the convolution it serves: U[q][o][i] (the layout winograd_gemm
// reads) for output channel o and input channel i of that convolution. The forward pass
// (flip = 0) convolves with the layer itself: o = co, i = ci, g = W[co][ci]. The input gradient
// (flip = 1) convolves dY with the filters flipped and transposed (as conv2d_pack's flip): o = ci,
// i = co, g = W[co][ci] turned by 180 degrees. Training runs it after every optimizer step, so
// the weights are transformed where they live; inference transforms once on the host
// (`cook_toom::Transform::filters`, the CPU twin: `cpu::winograd_filter`).
//
// W: cout x cin x R x R floats at `offset` of the parameter buffer.
// The transform: ALPHA, R and apply_g (G times one column of R floats, alpha results) are
// generated per variant by `kernels::cook_toom::Transform::wgsl` and appended to this text,
// with tile_column / tile_row (one column or row of an 8 x 8 working tile).
// Grid: ceil(cin * cout / 64) x 1 x 1, workgroup (64, 1, 1), one filter per invocation.
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read params, 2 storage read_write u.

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = gid.x;
    if (idx >= P.cin * P.cout) {
        return;
    }
    // The served convolution's channels: outs x ins filters.
    var outs = P.cout;
    var ins = P.cin;
    if (P.flip != 0u) {
        outs = P.cin;
        ins = P.cout;
    }
    let o = idx / ins;
    let i = idx % ins;
    var co = o;
    var ci = i;
    if (P.flip != 0u) {
        co = i;
        ci = o;
    }
    let base = P.offset + (co * P.cin + ci) * R * R;
    var g: array<f32, 64>;
    for (var y = 0u; y < R; y++) {
        for (var x = 0u; x < R; x++) {
            var at = base + y * R + x;
            if (P.flip != 0u) {
                at = base + (R - 1u - y) * R + (R - 1u - x);
            }
            g[y * 8u + x] = params[at];
        }
    }
    // t = G g column by column (alpha x R), then U = t G^T row by row (each row of U is G times a
    // row of t).
    var t: array<f32, 64>;
    for (var x = 0u; x < R; x++) {
        let c = apply_g(tile_column(&g, x));
        for (var a = 0u; a < ALPHA; a++) {
            t[a * 8u + x] = c[a];
        }
    }
    for (var a = 0u; a < ALPHA; a++) {
        let r = apply_g(tile_row(&t, a));
        for (var b = 0u; b < ALPHA; b++) {
            u[((a * ALPHA + b) * outs + o) * ins + i] = r[b];
        }
    }
}
