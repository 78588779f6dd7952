// sgd: one step of SGD with momentum and coupled weight decay, Caffe's formulation (the paper's):
//   v <- momentum * v + lr * (g + wd * w);   w <- w - v
// Flat f32 buffers of `count` parameters (all layers, standard layout). One element per invocation.
// Grid: ceil(count/256) x 1 x 1, workgroup 256.
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read_write w, 2 storage read g, 3 storage read_write v.

@compute @workgroup_size(256, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.count) {
        return;
    }
    let wi = w[i];
    let vi = P.momentum * v[i] + P.lr * (g[i] + P.wd * wi);
    v[i] = vi;
    w[i] = wi - vi;
}
