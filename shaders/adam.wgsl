// adam: one Adam step (Kingma & Ba), PyTorch's formulation, with optional coupled L2 decay:
//   g' = g + wd*w;  m <- b1 m + (1-b1) g';  v <- b2 v + (1-b2) g'^2
//   w <- w - lr * (m / bc1) / (sqrt(v / bc2) + eps),  bc1 = 1 - b1^t, bc2 = 1 - b2^t (host computes)
// Flat f32 buffers of `count` parameters. One element per invocation.
// Grid: ceil(count/256) x 1 x 1, workgroup 256.
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read_write w, 2 storage read g, 3 storage read_write m,
// 4 storage read_write v.

@compute @workgroup_size(256, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.count) {
        return;
    }
    let wi = w[i];
    let gi = g[i] + P.wd * wi;
    let mi = P.beta1 * m[i] + (1.0 - P.beta1) * gi;
    let vi = P.beta2 * v[i] + (1.0 - P.beta2) * gi * gi;
    m[i] = mi;
    v[i] = vi;
    w[i] = wi - P.lr * (mi / P.bc1) / (sqrt(vi / P.bc2) + P.eps);
}
