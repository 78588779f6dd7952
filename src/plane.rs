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
    /// Bicubic upscale by s on the CPU (OpenCV INTER_CUBIC).
    pub fn upscale(&self, s: usize) -> Plane {
        Plane::new(self.w * s, self.h * s, crate::cpu::bicubic(&self.data, 1, self.w, self.h, s))
    }
}
