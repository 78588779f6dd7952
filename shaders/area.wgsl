// area: downscales a dense single-plane image (src_w x src_h, row-major) to dst_w x dst_h by
// area averaging (OpenCV's INTER_AREA when shrinking): each output pixel is the mean of the
// source it covers, partial source pixels weighted by the share they overlap.
// Exact coverage in integers: output pixel x spans [x*src_w, (x+1)*src_w) and source pixel i
// spans [i*dst_w, (i+1)*dst_w) in units of 1/(src_w*dst_w) of the image's width, so every
// overlap is a whole number of units (the launcher keeps src_w*dst_w below 2^32; likewise y).
// Grid: ceil(dst_w / 8) x ceil(dst_h / 8) x 1, workgroup 8x8; one invocation per output pixel.
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read
// src, 2 storage read_write dst.

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let x = gid.x;
    let y = gid.y;
    if (x >= P.dst_w || y >= P.dst_h) {
        return;
    }
    // The box in units, and the source pixels it touches.
    let bx0 = x * P.src_w;
    let bx1 = bx0 + P.src_w;
    let by0 = y * P.src_h;
    let by1 = by0 + P.src_h;
    let i0 = bx0 / P.dst_w;
    let i1 = min((bx1 - 1u) / P.dst_w, P.src_w - 1u);
    let j0 = by0 / P.dst_h;
    let j1 = min((by1 - 1u) / P.dst_h, P.src_h - 1u);
    var acc = 0.0;
    for (var j = j0; j <= j1; j++) {
        let oy = min(by1, (j + 1u) * P.dst_h) - max(by0, j * P.dst_h);
        var row = 0.0;
        for (var i = i0; i <= i1; i++) {
            let ox = min(bx1, (i + 1u) * P.dst_w) - max(bx0, i * P.dst_w);
            row += f32(ox) * src[j * P.src_w + i];
        }
        acc += f32(oy) * row;
    }
    dst[y * P.dst_w + x] = acc / (f32(P.src_w) * f32(P.src_h));
}
