//! Activation tensors: the padded N x C x H x W layout every conv kernel reads and writes, host
//! conversions to and from plain NCHW, `GpuTensor` (a buffer with its layout), and `Rect` (a
//! window of an image: tiles, crops).

/// Zero border, in pixels, kept around every activation plane. 3 = the radius of the largest
/// kernel (7x7), so no conv kernel needs bounds checks in its inner loop.
pub const PAD: usize = 3;

/// The WGSL declaration of [`PAD`] that every shader reading the padded layout is built with
/// (appended to its text, `KernelSpec::prelude`): the one source of the border, never copied
/// into shader text by hand.
pub fn layout_wgsl() -> String {
    format!("\n// Generated from engine::tensor::PAD.\nconst PAD: u32 = {PAD}u;\n")
}

/// Padded layout of an N x C x H x W tensor: plane rows = H + 6, pitch = align8(W) + 8 (room for
/// the 8-pixel register blocks of conv2d and the right border).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    pub n: usize,
    pub c: usize,
    pub h: usize,
    pub w: usize,
}

impl Layout {
    pub fn new(n: usize, c: usize, h: usize, w: usize) -> Self {
        Layout { n, c, h, w }
    }
    pub fn pitch(&self) -> usize {
        self.w.div_ceil(8) * 8 + 8
    }
    pub fn rows(&self) -> usize {
        self.h + 2 * PAD
    }
    pub fn plane(&self) -> usize {
        self.rows() * self.pitch()
    }
    /// Floats in the padded buffer (always a multiple of 8).
    pub fn len(&self) -> usize {
        self.n * self.c * self.plane()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn bytes(&self) -> u64 {
        (self.len() * 4) as u64
    }
    /// Interior elements N*C*H*W.
    pub fn count(&self) -> usize {
        self.n * self.c * self.h * self.w
    }
    /// Index of interior element (plane, y, x), plane = n*C + c.
    pub fn index(&self, plane: usize, y: usize, x: usize) -> usize {
        (plane * self.rows() + y + PAD) * self.pitch() + x + PAD
    }
    pub fn with_c(&self, c: usize) -> Self {
        Layout { c, ..*self }
    }
    /// Plain NCHW -> padded (border zero).
    pub fn pad(&self, plain: &[f32]) -> Vec<f32> {
        assert_eq!(plain.len(), self.count(), "pad: {self:?}");
        let mut out = vec![0.0; self.len()];
        for p in 0..self.n * self.c {
            for y in 0..self.h {
                let src = &plain[(p * self.h + y) * self.w..][..self.w];
                let d = self.index(p, y, 0);
                out[d..d + self.w].copy_from_slice(src);
            }
        }
        out
    }
    /// Padded -> plain NCHW.
    pub fn unpad(&self, padded: &[f32]) -> Vec<f32> {
        assert_eq!(padded.len(), self.len(), "unpad: {self:?}");
        let mut out = Vec::with_capacity(self.count());
        for p in 0..self.n * self.c {
            for y in 0..self.h {
                let s = self.index(p, y, 0);
                out.extend_from_slice(&padded[s..s + self.w]);
            }
        }
        out
    }
}

/// A device buffer holding a tensor in the padded layout. The buffer may be larger than the
/// layout needs (workspaces are sized for the largest tile and reused).
pub struct GpuTensor {
    pub buffer: wgpu::Buffer,
    pub layout: Layout,
}

/// A rectangle of an image: origin and size, in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x: usize,
    pub y: usize,
    pub w: usize,
    pub h: usize,
}
