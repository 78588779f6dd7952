//! The registration evaluation (`ten::register`): the homography maths on exact points, then
//! detection, matching and RANSAC on a committed textured image under an identity, a pure
//! translation and a random homography, and a flat image that has nothing to register.

mod common;

use glam::{DMat3, DVec2};
use ten::register::{self, homography, Options, View};
use ten::Plane;

fn camera() -> Plane {
    let img = image::open(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/camera_256.png")).unwrap().into_luma8();
    Plane::new(img.width() as usize, img.height() as usize, img.pixels().map(|p| p.0[0] as f32 / 255.0).collect())
}

#[test]
fn fit_recovers_a_homography_from_four_and_from_many_points() {
    let h = homography::random(200, 150, 0.08, 3);
    let mut pts = vec![DVec2::new(10.0, 12.0), DVec2::new(180.0, 20.0), DVec2::new(170.0, 140.0), DVec2::new(25.0, 130.0)];
    pts.extend((0..26).map(|i| DVec2::new((i * 37 % 200) as f64, (i * 53 % 150) as f64)));
    let to: Vec<DVec2> = pts.iter().map(|p| homography::apply(&h, *p).unwrap()).collect();
    for n in [4, 30] {
        let est = homography::fit(&pts[..n], &to[..n]).unwrap();
        let e = homography::corner_error(&est, &h, 200, 150).unwrap();
        assert!(e < 1e-6, "{n} points: corner error {e}");
    }
    // Three points, or four on one line, are no homography.
    assert!(homography::fit(&pts[..3], &to[..3]).is_none());
    let line: Vec<DVec2> = (0..4).map(|i| DVec2::new(i as f64, 2.0 * i as f64)).collect();
    assert!(homography::fit(&line, &line).is_none());
}

#[test]
fn hull_area_of_a_square_with_inner_points_and_of_a_line() {
    let mut pts = vec![DVec2::new(0.0, 0.0), DVec2::new(10.0, 0.0), DVec2::new(10.0, 10.0), DVec2::new(0.0, 10.0)];
    pts.extend((1..9).map(|i| DVec2::new(i as f64, (i * 7 % 9) as f64 + 0.5)));
    assert!((homography::hull_area(&pts) - 100.0).abs() < 1e-9, "{}", homography::hull_area(&pts));
    let line: Vec<DVec2> = (0..5).map(|i| DVec2::new(i as f64, 2.0 * i as f64)).collect();
    assert_eq!(homography::hull_area(&line), 0.0);
    assert_eq!(homography::hull_area(&pts[..2]), 0.0);
}

#[test]
fn ransac_ignores_outliers() {
    let h = homography::random(300, 200, 0.06, 9);
    let mut from = Vec::new();
    let mut to = Vec::new();
    for i in 0..60 {
        let p = DVec2::new((i * 71 % 300) as f64, (i * 29 % 200) as f64);
        from.push(p);
        // Every third match is wrong by 40 px or more.
        let q = homography::apply(&h, p).unwrap() + if i % 3 == 0 { DVec2::new(40.0 + i as f64, -35.0) } else { DVec2::ZERO };
        to.push(q);
    }
    let est = homography::ransac(&from, &to, &[], 2.0, 500, 1).unwrap();
    assert_eq!(est.count(), 40, "inliers");
    assert!(est.inliers.iter().enumerate().all(|(i, &b)| b == (i % 3 != 0)));
    let e = homography::corner_error(&est.h, &h, 300, 200).unwrap();
    assert!(e < 1e-6, "corner error {e}");
}

#[test]
fn identity_pair_every_match_an_inlier_and_no_corner_error() {
    let g = camera();
    let o = register::register(&g, &g, Some(&DMat3::IDENTITY), View::Truth, &Options::default());
    assert!(o.matches >= 50, "{} matches", o.matches);
    assert_eq!(o.inliers, o.matches, "every match of an image with itself is an inlier");
    let e = o.corner_error.unwrap();
    assert!(e < 0.1, "corner error {e} px");
    assert!(o.residual.is_some_and(|r| r < 1e-9), "an image against itself: residual {:?}", o.residual);
    assert!(o.registered);
}

#[test]
fn translation_by_7_3_is_found_within_half_a_pixel() {
    let g = camera();
    let (w, h) = (g.w - 7, g.h - 3);
    // B(x) = A(x - (7, 3)): a point of A at p appears in B at p + (7, 3).
    let a = g.crop(7, 3, w - 7, h - 3);
    let b = g.crop(0, 0, w - 7, h - 3);
    let truth = homography::translation(7.0, 3.0);
    let o = register::register(&a, &b, Some(&truth), View::Truth, &Options::default());
    let e = o.corner_error.unwrap_or(f64::INFINITY);
    assert!(e < 0.5, "corner error {e} px ({} keypoints, {} matches, {} inliers)", o.keypoints[0], o.matches, o.inliers);
}

#[test]
fn random_homography_on_a_textured_image_registers_within_a_pixel() {
    let g = camera();
    let (a, b, truth) = register::homography_views(&g, 0.08, 5).unwrap();
    let o = register::register(&a, &b, Some(&truth), View::Truth, &Options::default());
    let e = o.corner_error.unwrap_or(f64::INFINITY);
    assert!(e < 1.0, "corner error {e} px ({} keypoints, {} matches, {} inliers)", o.keypoints[0], o.matches, o.inliers);
    let j = o.json();
    assert!(o.spread > 0.2 && o.spread <= 1.0, "inliers span {} of the view", o.spread);
    assert!(o.residual.is_some_and(|r| r < 3.0), "inlier residual {:?}", o.residual);
    for k in [
        "method",
        "keypoints",
        "matches",
        "inliers",
        "inlier_ratio",
        "inlier_spread",
        "inlier_residual_px",
        "corner_error_px",
        "registered",
    ] {
        assert!(j.get(k).is_some(), "JSON field {k} missing: {j}");
    }
}

#[test]
fn flat_image_has_no_keypoints_and_is_not_registered() {
    let flat = Plane::new(160, 120, vec![0.5; 160 * 120]);
    let o = register::register(&flat, &flat, Some(&DMat3::IDENTITY), View::Truth, &Options::default());
    assert_eq!((o.keypoints, o.matches, o.inliers), ([0, 0], 0, 0));
    assert!(!o.registered && o.corner_error.is_none() && o.inlier_ratio() == 0.0 && o.spread == 0.0 && o.residual.is_none());
    let s = register::summarise(&[register::PairResult { name: "flat".into(), views: vec![], outcomes: vec![o] }]);
    assert!(s[0].median_corner_error.is_none() && s[0].registered == 0.0 && s[0].inlier_ratio == 0.0);
    assert!(!s[0].json().to_string().contains("NaN"));
}
