// fma_peak: the FMA-bound ceiling that `ten bench` reports beside each layer. Each invocation runs
// 8 independent vec4 FMA chains for `iters` iterations (8 chains x 4 lanes x
// 2 FLOPs = 64 FLOPs per iteration) and writes one value so the work cannot be optimised away.
// Grid: groups x 1 x 1, workgroup 256. Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read_write out.

@compute @workgroup_size(256, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let s = P.seed + f32(gid.x) * 1e-7;
    let m = vec4<f32>(0.999999, 0.9999991, 0.9999992, 0.9999993);
    let c = vec4<f32>(1e-7);
    var a0 = vec4<f32>(s);
    var a1 = vec4<f32>(s + 1.0);
    var a2 = vec4<f32>(s + 2.0);
    var a3 = vec4<f32>(s + 3.0);
    var a4 = vec4<f32>(s + 4.0);
    var a5 = vec4<f32>(s + 5.0);
    var a6 = vec4<f32>(s + 6.0);
    var a7 = vec4<f32>(s + 7.0);
    for (var i = 0u; i < P.iters; i++) {
        a0 = fma(a0, m, c);
        a1 = fma(a1, m, c);
        a2 = fma(a2, m, c);
        a3 = fma(a3, m, c);
        a4 = fma(a4, m, c);
        a5 = fma(a5, m, c);
        a6 = fma(a6, m, c);
        a7 = fma(a7, m, c);
    }
    let t = a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7;
    out[gid.x] = t.x + t.y + t.z + t.w;
}
