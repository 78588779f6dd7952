//! Keypoints and descriptors for the registration evaluation, built on imageproc: FAST-9 corners
//! with non-maximum suppression and 256-bit BRIEF descriptors (seeded test pairs), on an image
//! pyramid of up to 4 octaves (each a 2x smaller, smoothed copy), so that a blurred view still
//! finds the structure it keeps at a coarser scale while a sharp view adds its fine corners:
//! views of different quality are compared over the same scales, the way SIFT's scale space
//! does. Matching is brute-force Hamming nearest neighbour with Lowe's ratio test, within an
//! octave (the views of a pair differ by a mild homography, not by a scale step).

use glam::DVec2;
use image::{imageops, GrayImage, Luma};
use imageproc::binary_descriptors::brief::{brief, BriefDescriptor, TestPair};
use imageproc::binary_descriptors::BinaryDescriptor;
use imageproc::point::Point;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::image::plane::Plane;

/// Detector and descriptor settings (`ten eval --task registration` uses the defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detector {
    /// FAST threshold, 8-bit levels: 10, chosen on `val/` and `thermal-val/` (never the test
    /// folders), where the ground-truth views register with a median corner error of 0.21 and
    /// 0.34 px at 10 against 0.27 and 0.73 px at 20, OpenCV ORB's default.
    pub threshold: u8,
    /// Octaves at most (octave o is 2^o times smaller); one stops where the side is under 64.
    pub octaves: usize,
    /// Strongest keypoints kept per octave (bounds the matching time).
    pub per_octave: usize,
    /// Lowe's ratio: a match is kept when its distance is below ratio x the second best's.
    pub ratio: f64,
}

impl Default for Detector {
    fn default() -> Self {
        Detector { threshold: 10, octaves: 4, per_octave: 1500, ratio: 0.8 }
    }
}

/// A keypoint at full resolution with its descriptor and octave.
pub struct Feature {
    pub at: DVec2,
    pub octave: usize,
    pub descriptor: BriefDescriptor,
}

/// BRIEF's patch is 31 px wide and each test averages a 5-px radius: keypoints keep this far
/// from the border of their octave.
const MARGIN: u32 = 15 + 6;
const BITS: usize = 256;

/// The seeded BRIEF test pairs (imageproc draws them from an unseeded generator otherwise):
/// isotropic Gaussian, sigma 6.6 px, inside the 31 x 31 patch, as imageproc and Calonder et al.
pub fn test_pairs() -> Vec<TestPair> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x7E4_B41E);
    // Box-Muller: one normal deviate from two uniforms in (0, 1].
    let mut normal = || {
        let (u, v): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random::<f64>());
        16.0 + 6.6 * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let mut pairs = Vec::with_capacity(BITS);
    while pairs.len() < BITS {
        let v = [normal(), normal(), normal(), normal()];
        if v.iter().all(|&c| (0.0..31.0).contains(&c)) {
            pairs.push(TestPair { p0: Point::new(v[0] as u32, v[1] as u32), p1: Point::new(v[2] as u32, v[3] as u32) });
        }
    }
    pairs
}

fn to_gray(p: &Plane) -> GrayImage {
    GrayImage::from_fn(p.w as u32, p.h as u32, |x, y| Luma([(p.data[y as usize * p.w + x as usize].clamp(0.0, 1.0) * 255.0).round() as u8]))
}

/// Detects and describes the keypoints of a plane (values in [0, 1]) over the pyramid.
pub fn detect(plane: &Plane, d: &Detector, pairs: &[TestPair]) -> Vec<Feature> {
    let mut img = to_gray(plane);
    let mut out = Vec::new();
    let pairs = pairs.to_vec();
    for octave in 0..d.octaves.max(1) {
        if octave > 0 {
            let (w, h) = (img.width() / 2, img.height() / 2);
            if w.min(h) < 64 {
                break;
            }
            img = imageops::resize(&imageops::blur(&img, 1.0), w, h, imageops::FilterType::Triangle);
        }
        let (w, h) = img.dimensions();
        if w <= 2 * MARGIN || h <= 2 * MARGIN {
            break;
        }
        let corners = imageproc::corners::corners_fast9(&img, d.threshold);
        let mut kept: Vec<_> = imageproc::suppress::local_maxima(&corners, 3)
            .into_iter()
            .filter(|c| c.x >= MARGIN && c.y >= MARGIN && c.x < w - MARGIN && c.y < h - MARGIN)
            .collect();
        kept.sort_by(|a, b| b.score.total_cmp(&a.score).then((a.y, a.x).cmp(&(b.y, b.x))));
        kept.truncate(d.per_octave);
        let points: Vec<Point<u32>> = kept.iter().map(|c| Point::new(c.x, c.y)).collect();
        let Ok((descs, _)) = brief(&img, &points, BITS, Some(&pairs)) else { continue };
        let f = (1usize << octave) as f64;
        for desc in descs {
            let (dx, dy) = subpixel(&img, desc.corner.x, desc.corner.y);
            let at = DVec2::new((desc.corner.x as f64 + dx + 0.5) * f - 0.5, (desc.corner.y as f64 + dy + 0.5) * f - 0.5);
            out.push(Feature { at, octave, descriptor: desc });
        }
    }
    out
}

/// The offset (each within +-0.5 px) of the peak of a parabola through the FAST scores of a
/// corner and its neighbours, in x and in y: a coarse octave's integer positions are 2^o px
/// apart at full resolution, which would otherwise set the registration error.
fn subpixel(img: &GrayImage, x: u32, y: u32) -> (f64, f64) {
    let score = |x: u32, y: u32| imageproc::corners::fast_corner_score(img, 0, x, y, imageproc::corners::Fast::Nine) as f64;
    let peak = |l: f64, c: f64, r: f64| {
        let d = l - 2.0 * c + r;
        if d < 0.0 {
            (0.5 * (l - r) / d).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    };
    let c = score(x, y);
    (peak(score(x - 1, y), c, score(x + 1, y)), peak(score(x, y - 1), c, score(x, y + 1)))
}

/// Matches of `a` into `b`: for each feature of `a`, the nearest of `b` in the same octave by
/// Hamming distance, kept when it beats the second nearest by `ratio`. Pairs of indices.
pub fn match_features(a: &[Feature], b: &[Feature], ratio: f64) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (i, fa) in a.iter().enumerate() {
        let (mut best, mut second, mut at) = (u32::MAX, u32::MAX, None);
        for (j, fb) in b.iter().enumerate().filter(|(_, fb)| fb.octave == fa.octave) {
            let dist = fa.descriptor.hamming_distance(&fb.descriptor);
            if dist < best {
                (second, best, at) = (best, dist, Some(j));
            } else if dist < second {
                second = dist;
            }
        }
        if let Some(j) = at {
            if second == u32::MAX || (best as f64) < ratio * second as f64 {
                out.push((i, j));
            }
        }
    }
    out
}
