// winograd_gemm_sg: winograd_gemm.wgsl's products (same params, same U, V and M) with the
// weights shared through subgroup broadcasts, as conv2d_sg does: each lane loads ONE weight per
// input channel (output channel co0 + lane % 8) and subgroupBroadcast gives all 8 to every lane
// (on lavapipe a load whose address is uniform costs a branch and a broadcast, one whose address
// differs per lane a per-lane loop; a register shuffle costs neither). One invocation computes 8
// consecutive tiles (two vec4 loads of V per input channel) x 8 output channels: 64
// accumulators. Needs subgroups of at least 8 invocations; every lane reaches every broadcast
// (tiles past the chunk compute on clamped reads and are not stored).
//
// Grid: ceil(cout / 8) x ceil(tc / 8 / 64) x alpha^2, workgroup (64, 1, 1); the output channel
// block and the position come from the workgroup id.
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read u, 2 storage read v (vec4), 3 storage read_write m.

@compute @workgroup_size(64, 1, 1)
fn main(
    @builtin(local_invocation_id) lid: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    let tc4 = P.tc / 4u;
    // First vec4 of this lane's 8 tiles; the second is the next vec4 (clamped into the chunk).
    let t4 = (wid.y * 64u + lid.x) * 2u;
    let ta = min(t4, tc4 - 1u);
    let tb = min(t4 + 1u, tc4 - 1u);
    let co0 = wid.x * 8u;
    let q = wid.z;
    let ul = (q * P.cout + min(co0 + lane % 8u, P.cout - 1u)) * P.cin;
    var a0: array<vec4<f32>, 8>;
    var a1: array<vec4<f32>, 8>;
    var vb = q * P.cin * tc4;
    for (var ci = 0u; ci < P.cin; ci++) {
        let wl = u[ul + ci];
        let w0 = vec4<f32>(subgroupBroadcast(wl, 0u), subgroupBroadcast(wl, 1u), subgroupBroadcast(wl, 2u), subgroupBroadcast(wl, 3u));
        let w1 = vec4<f32>(subgroupBroadcast(wl, 4u), subgroupBroadcast(wl, 5u), subgroupBroadcast(wl, 6u), subgroupBroadcast(wl, 7u));
        let x0 = v[vb + ta];
        let x1 = v[vb + tb];
        for (var j = 0u; j < 4u; j++) {
            a0[j] = fma(vec4<f32>(x0[j]), w0, a0[j]);
            a1[j] = fma(vec4<f32>(x0[j]), w1, a1[j]);
            a0[j + 4u] = fma(vec4<f32>(x1[j]), w0, a0[j + 4u]);
            a1[j + 4u] = fma(vec4<f32>(x1[j]), w1, a1[j + 4u]);
        }
        vb += tc4;
    }
    // a0[j] holds tile t4 * 4 + j for channels co0..co0+3, a1[j] for co0+4..co0+7.
    let t0 = t4 * 4u;
    for (var j = 0u; j < 8u; j++) {
        let t = t0 + j;
        if (t >= P.tc) {
            break;
        }
        for (var c = 0u; c < 4u; c++) {
            if (co0 + c < P.cout) {
                m[(q * P.cout + co0 + c) * P.tc + t] = a0[j][c];
            }
            if (co0 + 4u + c < P.cout) {
                m[(q * P.cout + co0 + 4u + c) * P.tc + t] = a1[j][c];
            }
        }
    }
}
