// mse: loss partial sums and gradient of the error between Y and the ground truth G, squared or
// (l1 = 1) absolute, counted only at pixels `margin` px or more inside every edge of a plane:
//   part[wg] = sum over the workgroup's counted elements of (Y - G)^2 or |Y - G|  (f32, fixed
//              tree order)
//   dY = grad_scale * (Y - G), or grad_scale * sign(Y - G), at counted pixels; 0 elsewhere
// The host adds the partials in order (f64) and divides as its loss convention says: mean
// (grad_scale = 2/count, or 1/count for l1) or Caffe's EuclideanLoss 1/(2N) sum (grad_scale =
// 1/N). No atomics: the same inputs give the same bits.
// Layout: Y, G and dY in the padded activation layout (PAD 3, pitch, rows), `planes` = N*C planes
// of h x w; only interior elements are read and written (dY's border stays zero).
// Grid: gx x gy x 1, workgroup 256; element i = (wid.y*gx + wid.x)*256 + local index.
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read Y, 2 storage read G, 3 storage read_write dY,
// 4 storage read_write part (one f32 per workgroup).

// PAD (the activation layout's zero border) is appended from `engine::tensor::PAD`
// (`KernelSpec::prelude`).

var<workgroup> sums: array<f32, 256>;

@compute @workgroup_size(256, 1, 1)
fn main(@builtin(local_invocation_index) li: u32, @builtin(workgroup_id) wid: vec3<u32>) {
    let wg = wid.y * P.gx + wid.x;
    let i = wg * 256u + li;
    var sq = 0.0;
    if (i < P.count) {
        let hw = P.h * P.w;
        let plane = i / hw;
        let r = i % hw;
        let y = r / P.w;
        let x = r % P.w;
        let idx = (plane * P.rows + y + PAD) * P.pitch + x + PAD;
        let m = P.margin;
        if (y >= m && x >= m && y + m < P.h && x + m < P.w) {
            let d = yv[idx] - gv[idx];
            if (P.l1 != 0u) {
                dy[idx] = P.grad_scale * sign(d);
                sq = abs(d);
            } else {
                dy[idx] = P.grad_scale * d;
                sq = d * d;
            }
        } else {
            dy[idx] = 0.0;
        }
    }
    sums[li] = sq;
    workgroupBarrier();
    // Every invocation reaches every barrier: no early return above.
    for (var s = 128u; s > 0u; s = s / 2u) {
        if (li < s) {
            sums[li] += sums[li + s];
        }
        workgroupBarrier();
    }
    if (li == 0u) {
        part[wg] = sums[0];
    }
}
