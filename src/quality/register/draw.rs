//! `--draw`: a picture of one pair's inlier matches, one row per method (view A | view B, the
//! method's name in the corner, each inlier a line from its point in A to its point in B, in
//! a colour that changes along the row so that crossing lines can be told apart).

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_hollow_circle_mut, draw_line_segment_mut};

use super::{PairResult, View};
use crate::image::render::{label, Colormap};

const GAP: u32 = 4;

/// The rows of `methods` (in that order) for `pair`, stacked top to bottom.
pub fn matches(pair: &PairResult, methods: &[View]) -> RgbImage {
    let rows: Vec<RgbImage> = methods
        .iter()
        .filter_map(|m| pair.outcomes.iter().position(|o| o.method == *m))
        .filter_map(|k| Some(row(pair.views.get(k)?, &pair.outcomes[k])))
        .collect();
    let w = rows.iter().map(|r| r.width()).max().unwrap_or(1);
    let h = rows.iter().map(|r| r.height() + GAP).sum::<u32>().saturating_sub(GAP).max(1);
    let mut out = RgbImage::from_pixel(w, h, Rgb([40, 40, 40]));
    let mut y0 = 0;
    for r in rows {
        image::imageops::replace(&mut out, &r, 0, y0 as i64);
        y0 += r.height() + GAP;
    }
    out
}

fn row(views: &(crate::image::plane::Plane, crate::image::plane::Plane), o: &super::Outcome) -> RgbImage {
    let (a, b) = views;
    let (w, h) = (a.w as u32, a.h.max(b.h) as u32);
    let mut img = RgbImage::from_pixel(2 * w + GAP, h, Rgb([40, 40, 40]));
    image::imageops::replace(&mut img, &Colormap::Gray.render(a), 0, 0);
    image::imageops::replace(&mut img, &Colormap::Gray.render(b), (w + GAP) as i64, 0);
    let n = o.inlier_points.len().max(1) as f32;
    for (i, (p, q)) in o.inlier_points.iter().enumerate() {
        let c = Colormap::Inferno.color(0.35 + 0.6 * i as f32 / n);
        let (p, q) = ((p.x as f32, p.y as f32), (q.x as f32 + (w + GAP) as f32, q.y as f32));
        draw_line_segment_mut(&mut img, p, q, Rgb(c));
        draw_hollow_circle_mut(&mut img, (p.0 as i32, p.1 as i32), 3, Rgb(c));
        draw_hollow_circle_mut(&mut img, (q.0 as i32, q.1 as i32), 3, Rgb(c));
    }
    let name = match o.method {
        View::Bicubic => "BICUBIC",
        View::Ten => "TEN",
        View::Truth => "GROUND TRUTH",
    };
    label(&mut img, 0, name);
    img
}
