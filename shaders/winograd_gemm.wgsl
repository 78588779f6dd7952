// winograd_gemm: the products of Winograd's F(m x m, r x r) at every transform position q, one
// matrix product per position: M[q][co][t] = sum_ci U[q][co][ci] V[q][ci][t] (a 1x1
// convolution of the transformed tiles with the transformed filters).
//
// U: [alpha^2][cout][cin] (the filters transformed once on the host, `cpu::Transform::filters`);
// V: [alpha^2][cin][tc] (winograd_input); M: [alpha^2][cout][tc]; tc is a multiple of 4.
// One invocation computes 8 output channels x 4 consecutive tiles (a vec4 of V per input
// channel, the 8 weights uniform across the workgroup; on lavapipe this beat 4 and 16 channels
// x vec4, 1 tile x 8 to 32 channels and 4 tiles 64 apart, docs/performance.md). Rows of U past
// cout repeat row cout - 1 and are not written.
// Grid: ceil(cout / 8) x ceil(tc / 4 / 64) x alpha^2, workgroup (64, 1, 1): the output channel
// block varies fastest, so consecutive workgroups read the same block of V (from cache); the
// block and the position come from the workgroup id.
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read u, 2 storage read v (vec4), 3 storage read_write m (vec4).

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let tc4 = P.tc / 4u;
    let t4 = wid.y * 64u + lid.x;
    let co0 = wid.x * 8u;
    let q = wid.z;
    if (t4 >= tc4) {
        return;
    }
    var a0 = vec4<f32>(0.0); var a1 = vec4<f32>(0.0); var a2 = vec4<f32>(0.0); var a3 = vec4<f32>(0.0);
    var a4 = vec4<f32>(0.0); var a5 = vec4<f32>(0.0); var a6 = vec4<f32>(0.0); var a7 = vec4<f32>(0.0);
    let last = P.cout - 1u;
    let ub = q * P.cout;
    let u0 = (ub + min(co0, last)) * P.cin;
    let u1 = (ub + min(co0 + 1u, last)) * P.cin;
    let u2 = (ub + min(co0 + 2u, last)) * P.cin;
    let u3 = (ub + min(co0 + 3u, last)) * P.cin;
    let u4 = (ub + min(co0 + 4u, last)) * P.cin;
    let u5 = (ub + min(co0 + 5u, last)) * P.cin;
    let u6 = (ub + min(co0 + 6u, last)) * P.cin;
    let u7 = (ub + min(co0 + 7u, last)) * P.cin;
    let vb = q * P.cin * tc4 + t4;
    for (var ci = 0u; ci < P.cin; ci++) {
        let x = v[vb + ci * tc4];
        a0 += u[u0 + ci] * x; a1 += u[u1 + ci] * x; a2 += u[u2 + ci] * x; a3 += u[u3 + ci] * x;
        a4 += u[u4 + ci] * x; a5 += u[u5 + ci] * x; a6 += u[u6 + ci] * x; a7 += u[u7 + ci] * x;
    }
    let mb = (q * P.cout + co0) * tc4 + t4;
    let acc = array<vec4<f32>, 8>(a0, a1, a2, a3, a4, a5, a6, a7);
    for (var j = 0u; j < 8u; j++) {
        if (co0 + j < P.cout) {
            m[mb + j * tc4] = acc[j];
        }
    }
}
