// flat_correct: y <- y - h(x), where x is the network's input (the bicubic upscale), y its output
// and h the model's flat-input offset (src/net/flat.rs) sampled at P.len points from P.lo in steps of
// P.step, interpolated linearly and held at the end values outside. x and y share one
// single-channel padded layout; the whole buffer is processed flat (borders included: x's are
// zero and y's are never read).
// Grid: gx x gy x 1 with workgroup 256; element i = gid.y * row + gid.x (row = gx*256).
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read x, 2 storage read table, 3 storage read_write y.

@compute @workgroup_size(256, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.y * P.row + gid.x;
    if (i >= P.count) {
        return;
    }
    let last = f32(P.len - 1u);
    let t = clamp((x[i] - P.lo) / P.step, 0.0, last);
    let j = min(u32(floor(t)), P.len - 2u);
    let f = t - f32(j);
    let h = table[j] + f * (table[j + 1u] - table[j]);
    y[i] = y[i] - h;
}
