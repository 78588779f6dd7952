// relu_backward: dA <- dA * [A > 0] in place, where A is the ReLU's output (A > 0 exactly where its
// input was > 0). Both buffers share the padded activation layout; the borders are zero in both,
// so the whole buffer is processed flat, 4 floats per invocation.
// Grid: gx x gy x 1 with workgroup 256; element i = gid.y * row + gid.x (row = gx*256), so more
// than 65535 workgroups' worth of data fits one dispatch.
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read A (vec4), 2 storage read_write dA (vec4).

@compute @workgroup_size(256, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.y * P.row + gid.x;
    if (i >= P.count4) {
        return;
    }
    grad[i] = select(vec4<f32>(0.0), grad[i], act[i] > vec4<f32>(0.0));
}
