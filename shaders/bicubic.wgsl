// bicubic: resize with Keys' cubic, a = -0.75, half-pixel centres and replicated edges: the
// same function as OpenCV's resize(src, (W, H), interpolation=INTER_CUBIC) on f32 images, by
// any factor. Destination pixel dx samples source fx = (dx + 0.5) * ratio_x - 0.5 (ratio_x =
// src_w / W, the inverse of the x factor), taps floor(fx)-1 .. floor(fx)+2, each tap index
// clamped to [0, src_w-1] (likewise y).
//
// Tiling: the source is a crop (crop_x0, crop_y0, crop_w x crop_h) of a src_w x src_h image, plain
// planes (c, y, x) row-major with no border; the destination is the tile whose top-left pixel is
// (dst_x0, dst_y0) of the full upscaled image (negative inside the border the network adds
// around an image: clamped taps continue the edge), out_w x out_h, written into the padded activation
// layout of conv2d.wgsl (PAD 3, pitch, rows). Clamping uses the full image size, so tiles agree with
// the whole-image result; the host guarantees every clamped tap lies inside the crop.
//
// Grid: ceil(out_w/8) x ceil(out_h/8) x planes, workgroup (8, 8, 1), one output pixel each.
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read src, 2 storage read_write dst.

// PAD (the activation layout's zero border) is appended from `engine::tensor::PAD`
// (`KernelSpec::prelude`).
const A: f32 = -0.75;

fn weights(t: f32) -> vec4<f32> {
    let w0 = ((A * (t + 1.0) - 5.0 * A) * (t + 1.0) + 8.0 * A) * (t + 1.0) - 4.0 * A;
    let w1 = ((A + 2.0) * t - (A + 3.0)) * t * t + 1.0;
    let u = 1.0 - t;
    let w2 = ((A + 2.0) * u - (A + 3.0)) * u * u + 1.0;
    return vec4<f32>(w0, w1, w2, 1.0 - w0 - w1 - w2);
}

// Crop-relative index of source tap `base + j`, clamped to the full image.
fn tap(base: i32, j: i32, size: u32, origin: u32) -> u32 {
    return u32(clamp(base + j, 0, i32(size) - 1)) - origin;
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let ox = gid.x;
    let oy = gid.y;
    let plane = gid.z;
    if (ox >= P.out_w || oy >= P.out_h) {
        return;
    }
    let fx = (f32(i32(ox) + P.dst_x0) + 0.5) * P.ratio_x - 0.5;
    let fy = (f32(i32(oy) + P.dst_y0) + 0.5) * P.ratio_y - 0.5;
    let sx = floor(fx);
    let sy = floor(fy);
    let wx = weights(fx - sx);
    let wy = weights(fy - sy);
    let bx = i32(sx) - 1;
    let by = i32(sy) - 1;
    let sbase = plane * P.crop_w * P.crop_h;
    let c0 = tap(bx, 0, P.src_w, P.crop_x0);
    let c1 = tap(bx, 1, P.src_w, P.crop_x0);
    let c2 = tap(bx, 2, P.src_w, P.crop_x0);
    let c3 = tap(bx, 3, P.src_w, P.crop_x0);
    // Horizontal pass per source row, then vertical, as OpenCV does.
    var acc = 0.0;
    for (var j = 0; j < 4; j++) {
        let r = sbase + tap(by, j, P.src_h, P.crop_y0) * P.crop_w;
        let h = wx.x * src[r + c0] + wx.y * src[r + c1] + wx.z * src[r + c2] + wx.w * src[r + c3];
        acc += wy[j] * h;
    }
    dst[(plane * P.rows + oy + PAD) * P.pitch + ox + PAD] = acc;
}
