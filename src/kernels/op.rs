//! One description per op, shared by its CPU twin (`cpu::`), its launcher (`kernels::`) and the
//! tests: a conv layer's filter bank ([`Filter`]) and a conv call ([`Conv2dShape`]), a bicubic
//! tile ([`BicubicShape`]), the optimizer steps ([`SgdStep`], [`AdamStep`]). Sizes, FLOPs and the
//! checks on them are written here once; the launchers turn them into their `#[repr(C)]` params.

use crate::engine::tensor::{Layout, Rect};
use crate::error::{Error, Result};

/// A conv layer's filters: `cin` -> `cout` channels, `k` x `k` taps (odd, at most 7: the padded
/// layout's border), stored as `W[cout][cin][k][k]` then `b[cout]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Filter {
    pub cin: usize,
    pub cout: usize,
    pub k: usize,
}

impl Filter {
    pub const fn new(cin: usize, cout: usize, k: usize) -> Filter {
        Filter { cin, cout, k }
    }
    /// Weights `cout * cin * k * k` (without the biases).
    pub fn weights(&self) -> usize {
        self.cout * self.cin * self.k * self.k
    }
    /// Weights and biases.
    pub fn len(&self) -> usize {
        self.weights() + self.cout
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Groups of 4 output channels (the vec4 blocks of the packed layout).
    pub fn cobs(&self) -> usize {
        self.cout.div_ceil(4)
    }
    /// vec4s of the packed layout `conv2d` reads: weights per (cout block, cin, tap), then biases.
    pub fn packed_len(&self) -> usize {
        self.cobs() * self.cin * self.k * self.k + self.cobs()
    }
    /// The filters of the input gradient: channels swapped (`conv2d_pack` with flip packs them).
    pub fn transposed(&self) -> Filter {
        Filter { cin: self.cout, cout: self.cin, k: self.k }
    }
    /// Multiply-adds per output pixel.
    pub fn macs(&self) -> usize {
        self.cin * self.cout * self.k * self.k
    }
    /// The one choice of a per-kernel-size pipeline: `specs[i]` serves k = 2i + 1.
    pub fn per_k<T: Copy>(&self, specs: [T; 4]) -> T {
        specs[(self.k / 2).min(3)]
    }
    /// Odd k up to 7 and at least one channel each way.
    pub fn check(&self, op: &str) -> Result<()> {
        if self.k.is_multiple_of(2) || self.k > 7 || self.cin == 0 || self.cout == 0 {
            return Err(Error::Shape(format!("{op}: filters {self:?} (k must be odd and <= 7, channels >= 1)")));
        }
        Ok(())
    }
}

/// A conv call: N x cin x H x W -> N x cout x H x W through `f`, zero padding (k-1)/2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Conv2dShape {
    pub n: usize,
    pub h: usize,
    pub w: usize,
    pub f: Filter,
}

impl Conv2dShape {
    pub fn new(n: usize, h: usize, w: usize, f: Filter) -> Conv2dShape {
        Conv2dShape { n, h, w, f }
    }
    /// The shape of a call from `x` to `y` through k x k filters, checked: the layouts agree in
    /// N, H and W, and the filters are valid.
    pub fn between(op: &str, x: Layout, y: Layout, k: usize) -> Result<Conv2dShape> {
        if (x.n, x.h, x.w) != (y.n, y.h, y.w) {
            return Err(Error::Shape(format!("{op}: input {x:?} and output {y:?} differ")));
        }
        let s = Conv2dShape { n: x.n, h: x.h, w: x.w, f: Filter::new(x.c, y.c, k) };
        s.f.check(op)?;
        Ok(s)
    }
    pub fn input(&self) -> Layout {
        Layout::new(self.n, self.f.cin, self.h, self.w)
    }
    pub fn output(&self) -> Layout {
        Layout::new(self.n, self.f.cout, self.h, self.w)
    }
    /// FLOPs (2 per multiply-add).
    pub fn flops(&self) -> f64 {
        2.0 * (self.n * self.h * self.w) as f64 * self.f.macs() as f64
    }
}

/// Where a resize's output pixels sample its source: the output size and, when the caller gave
/// a factor, the source step per output pixel. Destination pixel d samples source
/// (d + 0.5) * ratio - 0.5. With `ratio` None the ratio is source / output size, OpenCV's
/// `resize(src, dsize)` (and PyTorch's `size=`); with a factor f it is 1 / f, OpenCV's
/// `resize(src, None, fx=f, fy=f)` (PyTorch's `scale_factor=f, recompute_scale_factor=False`).
/// At a whole factor the two are the same number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resize {
    pub w: usize,
    pub h: usize,
    /// (x, y) source samples per output pixel; None: by the sizes.
    pub ratio: Option<(f64, f64)>,
}

impl Resize {
    /// To `w` x `h`, mapped by the sizes.
    pub fn to_size(w: usize, h: usize) -> Resize {
        Resize { w, h, ratio: None }
    }

    /// To `w` x `h`, mapped by the factors `fx`, `fy` (the size is the caller's rounding of
    /// source x factor).
    pub fn by_factors(w: usize, h: usize, fx: f64, fy: f64) -> Resize {
        Resize { w, h, ratio: Some((1.0 / fx, 1.0 / fy)) }
    }

    /// The (x, y) ratios for a `src_w` x `src_h` source.
    pub fn ratios(self, src_w: usize, src_h: usize) -> (f64, f64) {
        self.ratio.unwrap_or((src_w as f64 / self.w as f64, src_h as f64 / self.h as f64))
    }

    /// The same resize of the transposed image (sides and ratios swapped).
    pub fn transposed(self) -> Resize {
        Resize { w: self.h, h: self.w, ratio: self.ratio.map(|(x, y)| (y, x)) }
    }

    pub fn size(self) -> (usize, usize) {
        (self.w, self.h)
    }
}

/// An output size, mapped by the sizes.
impl From<(usize, usize)> for Resize {
    fn from((w, h): (usize, usize)) -> Resize {
        Resize::to_size(w, h)
    }
}

/// A bicubic tile: the full source is `src_w` x `src_h`; the buffer holds `crop` of it; the
/// output tile's top-left pixel is `dst` = (x, y) of the source resized to `out_w` x `out_h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BicubicShape {
    /// The full source.
    pub src_w: usize,
    pub src_h: usize,
    /// The part of the source the buffer holds.
    pub crop: Rect,
    /// The full output.
    pub out_w: usize,
    pub out_h: usize,
    /// Source samples per output pixel, x and y ([`Resize::ratios`]).
    pub ratio_x: f64,
    pub ratio_y: f64,
    /// Output coordinates of the tile's top-left pixel; negative inside the border the network
    /// adds around an image (`net::network::BORDER`).
    pub dst: (i64, i64),
}

impl BicubicShape {
    /// The whole source upscaled by the integer `scale` into a tile at the origin.
    pub fn whole(src_w: usize, src_h: usize, scale: usize) -> BicubicShape {
        Self::to_size(src_w, src_h, src_w * scale, src_h * scale)
    }

    /// The whole source resized to out_w x out_h into a tile at the origin.
    pub fn to_size(src_w: usize, src_h: usize, out_w: usize, out_h: usize) -> BicubicShape {
        Self::resized(src_w, src_h, Resize::to_size(out_w, out_h))
    }

    /// The whole source resized by `r` into a tile at the origin.
    pub fn resized(src_w: usize, src_h: usize, r: Resize) -> BicubicShape {
        let (ratio_x, ratio_y) = r.ratios(src_w, src_h);
        BicubicShape { src_w, src_h, crop: Rect { x: 0, y: 0, w: src_w, h: src_h }, out_w: r.w, out_h: r.h, ratio_x, ratio_y, dst: (0, 0) }
    }
}

/// Hyper-parameters of one momentum SGD step (Caffe's form, coupled weight decay).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SgdStep {
    pub lr: f32,
    pub momentum: f32,
    pub wd: f32,
}

/// Hyper-parameters of one Adam step; `t` counts steps from 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamStep {
    pub lr: f32,
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
    pub wd: f32,
    pub t: u64,
}

impl AdamStep {
    /// Adam's usual moment decays and epsilon (Kingma and Ba; PyTorch's defaults), what training
    /// uses: beta1 0.9, beta2 0.999, eps 1e-8.
    pub const BETA1: f32 = 0.9;
    pub const BETA2: f32 = 0.999;
    pub const EPS: f32 = 1e-8;

    /// The bias corrections 1 - beta1^t and 1 - beta2^t.
    pub fn corrections(&self) -> (f32, f32) {
        ((1.0 - (self.beta1 as f64).powf(self.t as f64)) as f32, (1.0 - (self.beta2 as f64).powf(self.t as f64)) as f32)
    }
}

/// The loss kernel's op (`mse`): the error of `planes` h x w outputs against the ground truth,
/// squared or, with `l1`, absolute, counted only at pixels `margin` px or more inside every
/// edge (margin = the network's radius: only pixels whose receptive field lies in the patch);
/// dY = grad_scale * (Y - G), or grad_scale * sign(Y - G), there and 0 elsewhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossOp {
    pub planes: usize,
    pub h: usize,
    pub w: usize,
    pub margin: usize,
    pub l1: bool,
    pub grad_scale: f32,
}

impl LossOp {
    /// Whether pixel (y, x) of a plane counts.
    pub fn inside(&self, y: usize, x: usize) -> bool {
        y >= self.margin && x >= self.margin && y + self.margin < self.h && x + self.margin < self.w
    }

    /// Pixels that count, over all planes.
    pub fn count(&self) -> usize {
        self.planes * self.h.saturating_sub(2 * self.margin) * self.w.saturating_sub(2 * self.margin)
    }
}

/// Where one conv layer lives in a flat parameter buffer: `W[cout][cin][k][k]` at `offset`, then
/// `b[cout]` (the kernels that read or write a layer's parameters take it; `net::model::slots`
/// lays TEN's layers out).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerSlot {
    pub f: Filter,
    pub offset: usize,
}
