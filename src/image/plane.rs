//! `Plane`: one f32 image channel, row-major, values nominally in [0, 1].

#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    pub w: usize,
    pub h: usize,
    pub data: Vec<f32>,
}

impl Plane {
    pub fn new(w: usize, h: usize, data: Vec<f32>) -> Plane {
        assert_eq!(data.len(), w * h, "plane {w}x{h}");
        Plane { w, h, data }
    }
    pub fn zeros(w: usize, h: usize) -> Plane {
        Plane { w, h, data: vec![0.0; w * h] }
    }
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.w + x]
    }
    /// A copy of the rectangle (x, y, w, h).
    pub fn crop(&self, x: usize, y: usize, w: usize, h: usize) -> Plane {
        let mut d = Vec::with_capacity(w * h);
        for r in y..y + h {
            d.extend_from_slice(&self.data[r * self.w + x..r * self.w + x + w]);
        }
        Plane::new(w, h, d)
    }
    /// The plane with `p` pixels added on every side, each a copy of the nearest edge pixel.
    pub fn pad_edges(&self, p: usize) -> Plane {
        let (w, h) = (self.w + 2 * p, self.h + 2 * p);
        let mut d = Vec::with_capacity(w * h);
        for y in 0..h {
            let sy = y.saturating_sub(p).min(self.h.saturating_sub(1));
            for x in 0..w {
                let sx = x.saturating_sub(p).min(self.w.saturating_sub(1));
                d.push(self.data[sy * self.w + sx]);
            }
        }
        Plane { w, h, data: d }
    }
    /// Bicubic upscale by s on the CPU (OpenCV INTER_CUBIC).
    pub fn upscale(&self, s: usize) -> Plane {
        Plane::new(self.w * s, self.h * s, crate::cpu::bicubic(&self.data, 1, self.w, self.h, s))
    }
    /// Bicubic resize to ow x oh on the CPU (OpenCV INTER_CUBIC given the output size).
    pub fn resize(&self, ow: usize, oh: usize) -> Plane {
        self.resized(crate::kernels::op::Resize::to_size(ow, oh))
    }
    /// Bicubic resize by `r` on the CPU: to its size, mapped by its sizes or its exact factor
    /// (`kernels::op::Resize`).
    pub fn resized(&self, r: crate::kernels::op::Resize) -> Plane {
        Plane::new(r.w, r.h, crate::cpu::bicubic_region(&self.data, 1, (self.w, self.h), r, (0, 0), r.size()))
    }
    /// The area downscale of the plane to `w` x `h` (`cpu::area`, OpenCV's INTER_AREA when
    /// shrinking); each side at most the plane's.
    pub fn area_to(&self, w: usize, h: usize) -> Plane {
        Plane::new(w, h, crate::cpu::area(&self.data, (self.w, self.h), (w, h)))
    }
    /// The antialiased Lanczos downscale of the plane to `w` x `h` with `lobes` lobes
    /// (`cpu::lanczos`, Pillow's way of shrinking); each side at most the plane's.
    pub fn lanczos_to(&self, w: usize, h: usize, lobes: u32) -> Plane {
        Plane::new(w, h, crate::cpu::lanczos(&self.data, (self.w, self.h), (w, h), lobes))
    }
}
