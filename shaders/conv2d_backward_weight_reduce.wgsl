// conv2d_backward_weight_reduce, stage 2 of 2: adds the per-chunk partials of
// conv2d_backward_weight.wgsl in chunk order 0, 1, ... (deterministic) and writes dW (standard
// layout [co][ci][ky][kx]) followed by db[co] into the flat gradient buffer at g_off, the same
// place the layer's weights have in the flat parameter buffer.
// Grid: ceil(total/64) x 1 x 1, workgroup 64, total = cout*cin*k*k + cout, one element each.
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read part (vec4), 2 storage read_write grad (f32).

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let e = gid.x;
    if (e >= P.total) {
        return;
    }
    let kk = P.k * P.k;
    let nw = P.cout * P.cin * kk;
    var s = 0.0;
    if (e < nw) {
        let co = e / (P.cin * kk);
        let r = e % (P.cin * kk);
        let ci = r / kk;
        let t = r % kk;
        let j = ci * P.k + t / P.k;
        let kx = t % P.k;
        for (var c = 0u; c < P.chunks; c++) {
            s += part[((c * P.cobs + co / 4u) * P.jcount + j) * 8u + kx][co % 4u];
        }
    } else {
        let co = e - nw;
        let base = P.chunks * P.cobs * P.jcount * 8u;
        for (var c = 0u; c < P.chunks; c++) {
            s += part[base + c * P.cobs + co / 4u][co % 4u];
        }
    }
    grad[P.g_off + e] = s;
}
