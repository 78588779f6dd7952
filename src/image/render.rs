//! Pictures for people: side-by-side comparisons with labels, and false-colour renderings
//! (inferno, ironbow) of a gray result. The gray output stays the primary result.

use image::{Rgb, RgbImage};

use crate::image::plane::Plane;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Colormap {
    Gray,
    /// Perceptually uniform black - purple - orange - yellow (matplotlib's inferno, polynomial fit).
    Inferno,
    /// The classic thermal-camera palette: black - blue/purple - red - orange - yellow - white.
    Ironbow,
}

impl Colormap {
    pub fn name(&self) -> &'static str {
        match self {
            Colormap::Gray => "gray",
            Colormap::Inferno => "inferno",
            Colormap::Ironbow => "ironbow",
        }
    }

    /// Colour of t in [0, 1].
    pub fn color(&self, t: f32) -> [u8; 3] {
        let t = t.clamp(0.0, 1.0) as f64;
        let c = match self {
            Colormap::Gray => [t, t, t],
            Colormap::Inferno => {
                // Matt Zucker's degree-6 fit of matplotlib's inferno (public domain).
                const C: [[f64; 3]; 7] = [
                    [0.000_218_940_369_142_6, 0.001_651_004_631_080_5, -0.019_480_898_437_091],
                    [0.106_513_419_853_578_8, 0.563_956_436_710_015_4, 3.932_712_388_889_277],
                    [11.602_493_082_773_39, -3.972_853_965_665_698, -15.942_394_106_383_73],
                    [-41.703_996_131_394_66, 17.436_398_882_406_57, 44.354_145_199_258_38],
                    [77.162_935_699_427_42, -33.402_358_042_868_8, -81.807_309_348_519_12],
                    [-71.319_428_245_161_82, 32.626_064_264_548_72, 73.209_519_858_032_18],
                    [25.131_126_224_999_11, -12.242_668_733_128_89, -23.070_325_002_050_82],
                ];
                let mut v = [0.0; 3];
                // Horner, highest degree first.
                for row in C.iter().rev() {
                    for j in 0..3 {
                        v[j] = v[j] * t + row[j];
                    }
                }
                v
            }
            Colormap::Ironbow => {
                const K: [(f64, [f64; 3]); 6] = [
                    (0.0, [0.0, 0.0, 0.0]),
                    (0.2, [0.2, 0.0, 0.55]),
                    (0.45, [0.8, 0.0, 0.45]),
                    (0.7, [1.0, 0.45, 0.0]),
                    (0.9, [1.0, 0.85, 0.1]),
                    (1.0, [1.0, 1.0, 1.0]),
                ];
                let i = K.iter().rposition(|(p, _)| *p <= t).unwrap_or(0).min(K.len() - 2);
                let (p0, c0) = K[i];
                let (p1, c1) = K[i + 1];
                let f = ((t - p0) / (p1 - p0)).clamp(0.0, 1.0);
                [c0[0] + f * (c1[0] - c0[0]), c0[1] + f * (c1[1] - c0[1]), c0[2] + f * (c1[2] - c0[2])]
            }
        };
        c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
    }

    pub fn render(&self, p: &Plane) -> RgbImage {
        RgbImage::from_fn(p.w as u32, p.h as u32, |x, y| Rgb(self.color(p.at(x as usize, y as usize))))
    }
}

/// 3x5 glyphs for the labels (bit 2 = left column), enough for "BICUBIC", "TEN", "GROUND TRUTH".
fn glyph(c: char) -> [u8; 5] {
    // One row of the table per four letters.
    #[rustfmt::skip]
    const GLYPHS: [(char, [u8; 5]); 12] = [
        ('B', [6, 5, 6, 5, 6]), ('I', [7, 2, 2, 2, 7]), ('C', [3, 4, 4, 4, 3]), ('U', [5, 5, 5, 5, 7]),
        ('T', [7, 2, 2, 2, 2]), ('E', [7, 4, 6, 4, 7]), ('N', [5, 7, 7, 5, 5]), ('G', [3, 4, 5, 5, 3]),
        ('R', [6, 5, 6, 5, 5]), ('O', [2, 5, 5, 5, 2]), ('D', [6, 5, 5, 5, 6]), ('H', [5, 5, 7, 5, 5]),
    ];
    GLYPHS.iter().find(|(g, _)| *g == c).map_or([0; 5], |(_, bits)| *bits)
}

pub(crate) fn label(img: &mut RgbImage, x0: u32, text: &str) {
    let s = (img.width() / 160).clamp(1, 4);
    for (i, c) in text.chars().enumerate() {
        for (row, bits) in glyph(c).iter().enumerate() {
            for col in 0..3u32 {
                if bits & (4 >> col) != 0 {
                    for dy in 0..s {
                        for dx in 0..s {
                            let (x, y) = (x0 + 2 * s + (i as u32 * 4 + col) * s + dx, 2 * s + row as u32 * s + dy);
                            if x < img.width() && y < img.height() {
                                img.put_pixel(x, y, Rgb([255, 255, 0]));
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Panels side by side, each labelled, separated by 2-pixel bars.
pub fn compare(panels: &[(&str, &Plane)], map: Colormap) -> RgbImage {
    let (w, h) = (panels[0].1.w as u32, panels[0].1.h as u32);
    let n = panels.len() as u32;
    let mut img = RgbImage::from_pixel(n * w + (n - 1) * 2, h, Rgb([40, 40, 40]));
    for (k, (name, p)) in panels.iter().enumerate() {
        let x0 = k as u32 * (w + 2);
        let r = map.render(p);
        for (x, y, px) in r.enumerate_pixels() {
            img.put_pixel(x0 + x, y, *px);
        }
        label(&mut img, x0, name);
    }
    img
}
