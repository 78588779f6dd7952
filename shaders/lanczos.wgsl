// lanczos: downscales a dense single-plane image (src_w x src_h, row-major) to dst_w x dst_h with
// the antialiased Lanczos filter of `lobes` lobes (Pillow's way of shrinking): the kernel
// sinc(t) sinc(t / lobes) is widened by the shrink, so on each axis output pixel x takes the
// source pixels within lobes * wide of its centre c = (x + 0.5) / scale - 0.5 (scale = dst / src,
// wide = max(1 / scale, 1)), weighted by the kernel at (i - c) / wide; taps past the edge are
// dropped and the weights renormalised.
// Grid: ceil(dst_w / 8) x ceil(dst_h / 8) x 1, workgroup 8x8; one invocation per output pixel.
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read
// src, 2 storage read_write dst.

const PI: f32 = 3.14159265358979;

fn sinc(t: f32) -> f32 {
    if (abs(t) < 1e-6) {
        return 1.0;
    }
    return sin(PI * t) / (PI * t);
}

fn kernel(t: f32) -> f32 {
    let a = f32(P.lobes);
    if (abs(t) >= a) {
        return 0.0;
    }
    return sinc(t) * sinc(t / a);
}

// The centre, the widening and the first and last source taps of output index o on an axis of
// src source and dst output pixels.
struct Axis {
    c: f32,
    wide: f32,
    lo: u32,
    hi: u32,
}

fn axis(o: u32, src: u32, dst: u32) -> Axis {
    let scale = f32(dst) / f32(src);
    let wide = max(1.0 / scale, 1.0);
    let c = (f32(o) + 0.5) / scale - 0.5;
    let reach = f32(P.lobes) * wide;
    let lo = u32(max(floor(c - reach), 0.0));
    let hi = min(u32(max(ceil(c + reach), 0.0)), src - 1u);
    return Axis(c, wide, lo, hi);
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let x = gid.x;
    let y = gid.y;
    if (x >= P.dst_w || y >= P.dst_h) {
        return;
    }
    let ax = axis(x, P.src_w, P.dst_w);
    let ay = axis(y, P.src_h, P.dst_h);
    var sx = 0.0;
    for (var i = ax.lo; i <= ax.hi; i++) {
        sx += kernel((f32(i) - ax.c) / ax.wide);
    }
    var sy = 0.0;
    var acc = 0.0;
    for (var j = ay.lo; j <= ay.hi; j++) {
        let wy = kernel((f32(j) - ay.c) / ay.wide);
        sy += wy;
        var row = 0.0;
        for (var i = ax.lo; i <= ax.hi; i++) {
            row += kernel((f32(i) - ax.c) / ax.wide) * src[j * P.src_w + i];
        }
        acc += wy * row;
    }
    dst[y * P.dst_w + x] = acc / (sx * sy);
}
