// sgd: one step of SGD with momentum and coupled weight decay, Caffe's formulation (the paper's):
//   v <- momentum * v + lr * (g + wd * w);   w <- w - v
// Flat f32 buffers of `count` parameters (all layers, standard layout). One element per invocation.
// Grid: ceil(count/256) x 1 x 1, workgroup 256.
// Bindings: 0 uniform Params, 1 storage read_write w, 2 storage read g, 3 storage read_write v.

struct Params {
    count: u32,
    lr: f32,
    momentum: f32,
    wd: f32,
}

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read_write> w: array<f32>;
@group(0) @binding(2) var<storage, read> g: array<f32>;
@group(0) @binding(3) var<storage, read_write> v: array<f32>;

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
