//! `ten eval`: JSON fields and the plot.

mod common;

use common::cli::*;

#[test]
fn eval_json_fields_and_plot_png() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let gt = gray_pngs(d.path(), "gt", &[("a.png", 40, 30), ("b.png", 33, 27)]);
    let plot = d.path().join("gain.png");
    let o = ten(&["eval", "--data", s(&gt), "--scale", "2", "--weights", s(&w), "--json", "--plot", s(&plot)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let imgs = v["images"].as_array().unwrap();
    assert_eq!(imgs.len(), 2);
    for r in imgs.iter().chain(std::iter::once(&v["mean"])) {
        for k in ["psnr_bicubic", "psnr_ten", "psnr_gain", "ssim_bicubic", "ssim_ten"] {
            assert!(r[k].as_f64().is_some_and(f64::is_finite), "{k} missing in {r}");
        }
    }
    assert_eq!((v["scale"].as_u64(), v["degrade"].as_str()), (Some(2), Some("bicubic")));
    let p = image::open(&plot).unwrap();
    assert!(p.width() > 100 && p.height() > 100);
}

/// Dark pixels in the plot's left 50 columns: the y axis' label and tick values (a chart drawn
/// without text leaves that band white).
fn text_pixels_left(p: &image::RgbImage) -> usize {
    p.enumerate_pixels().filter(|(x, _, px)| *x < 50 && px.0.iter().all(|&c| c < 128)).count()
}

#[test]
fn eval_plot_has_labels() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let gt = gray_pngs(d.path(), "gt", &[("a.png", 40, 30)]);
    let plot = d.path().join("gain.png");
    let o = ten(&["eval", "--data", s(&gt), "--scale", "2", "--weights", s(&w), "--plot", s(&plot), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let p = image::open(&plot).unwrap().into_rgb8();
    assert!(text_pixels_left(&p) > 100, "no axis text in the plot ({} dark pixels)", text_pixels_left(&p));
}

#[test]
fn registration_json_plot_and_match_pictures() {
    let d = tempfile::tempdir().unwrap();
    let gt = d.path().join("gt");
    std::fs::create_dir(&gt).unwrap();
    let camera = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/camera_256.png");
    std::fs::copy(camera, gt.join("a.png")).unwrap();
    std::fs::copy(camera, gt.join("b.png")).unwrap();
    let (plot, draw) = (d.path().join("hist.png"), d.path().join("draw"));
    let args = ["eval", "--task", "registration", "--data", s(&gt), "--scale", "2", "--json", "--plot", s(&plot), "--draw", s(&draw)];
    let o = ten(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let pairs = v["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 2);
    for p in pairs {
        let m = p["methods"].as_array().unwrap();
        let names: Vec<&str> = m.iter().map(|o| o["method"].as_str().unwrap()).collect();
        assert_eq!(names, ["bicubic", "ten", "ground truth"]);
        for o in m {
            for k in ["keypoints", "matches", "inliers", "inlier_ratio", "registered"] {
                assert!(!o[k].is_null(), "{k} missing in {o}");
            }
        }
        // The full-resolution views of a textured photo register within the 3-px criterion.
        assert_eq!(m[2]["registered"].as_bool(), Some(true), "{}", m[2]);
        assert!(m[2]["corner_error_px"].as_f64().is_some_and(|e| e < 1.0), "{}", m[2]);
    }
    for s in v["mean"].as_array().unwrap() {
        assert!(s["registered_share"].as_f64().is_some() && s["keypoints_per_view"].as_f64().is_some_and(|k| k > 0.0), "{s}");
    }
    let p = image::open(&plot).unwrap().into_rgb8();
    assert!(p.width() > 500 && text_pixels_left(&p) > 100, "histogram plot without axis text");
    for i in 1..=2 {
        let pic = image::open(draw.join(format!("pair{i:03}.png"))).unwrap();
        // Two rows (bicubic, TEN) of the two 210x210 views side by side, 4-px gaps.
        assert_eq!((pic.width(), pic.height()), (2 * 210 + 4, 2 * 210 + 4));
    }
    // --draw belongs to the registration task.
    let o = ten(&["eval", "--data", s(&gt), "--draw", s(&draw)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn registration_sequence_pairs_have_no_truth_and_need_two_frames() {
    let d = tempfile::tempdir().unwrap();
    let seq = d.path().join("seq");
    std::fs::create_dir(&seq).unwrap();
    let camera = image::open(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/camera_256.png")).unwrap().into_luma8();
    // Three frames of a camera panning by (5, 4) px per frame.
    for i in 0..3u32 {
        image::imageops::crop_imm(&camera, 5 * i, 4 * i, 200, 200).to_image().save(seq.join(format!("f{i}.png"))).unwrap();
    }
    let o = ten(&["eval", "--task", "registration", "--pairs", "sequence", "--data", s(&seq), "--scale", "2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let pairs = v["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 2, "3 frames make 2 consecutive pairs");
    assert_eq!(pairs[0]["pair"].as_str(), Some("f0.png -> f1.png"));
    for p in pairs {
        for m in p["methods"].as_array().unwrap() {
            assert!(m["corner_error_px"].is_null(), "no truth, no corner error: {m}");
        }
        assert_eq!(p["methods"][2]["registered"].as_bool(), Some(true), "{}", p["methods"][2]);
    }
    // One frame is no sequence: a usage error naming the folder.
    let one = d.path().join("one");
    std::fs::create_dir(&one).unwrap();
    std::fs::copy(seq.join("f0.png"), one.join("f0.png")).unwrap();
    let o = ten(&["eval", "--task", "registration", "--pairs", "sequence", "--data", s(&one)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("at least 2 images"), "{}", stderr(&o));
}

#[test]
fn registration_goes_on_past_a_pair_that_fails_and_reports_it() {
    let d = tempfile::tempdir().unwrap();
    let gt = d.path().join("gt");
    std::fs::create_dir(&gt).unwrap();
    std::fs::copy(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/camera_256.png"), gt.join("a.png")).unwrap();
    // Too small for a homography pair with its 8 % margin, and a file that is no image.
    gray_png(&gt.join("b_tiny.png"), 20, 20);
    std::fs::write(gt.join("c_broken.png"), b"not a png").unwrap();
    let o = ten(&["eval", "--task", "registration", "--data", s(&gt), "--scale", "2", "--json"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["pairs"].as_array().unwrap().len(), 1, "the good pair is still measured");
    let failed: Vec<&str> = v["failed"].as_array().unwrap().iter().map(|f| f["pair"].as_str().unwrap()).collect();
    assert_eq!(failed, ["b_tiny.png", "c_broken.png"]);
    let err = stderr(&o);
    assert!(err.contains("b_tiny.png") && err.contains("too small") && err.contains("c_broken.png"), "{err}");
    assert!(err.contains("2 of 3 pairs failed"), "{err}");
}

#[test]
fn eval_method_ten_x8_is_reported_and_bicubic_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let gt = gray_pngs(d.path(), "gt", &[("a.png", 40, 30)]);
    let run = |m: &str| ten(&["eval", "--data", s(&gt), "--weights", s(&w), "--json", "--method", m]);
    let (x8, one) = (run("ten-x8"), run("ten"));
    assert!(x8.status.success() && one.status.success(), "{} {}", stderr(&x8), stderr(&one));
    let (a, b): (serde_json::Value, serde_json::Value) =
        (serde_json::from_slice(&x8.stdout).unwrap(), serde_json::from_slice(&one.stdout).unwrap());
    assert_eq!((a["method"].as_str(), b["method"].as_str()), (Some("ten-x8"), Some("ten")));
    assert_eq!(a["mean"]["psnr_bicubic"], b["mean"]["psnr_bicubic"], "bicubic must not depend on --method");
    assert_ne!(a["mean"]["psnr_ten"], b["mean"]["psnr_ten"], "ten-x8 scored the single pass");
    let o = run("bicubic");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--method bicubic"), "{}", stderr(&o));
}

/// `ten eval`'s PSNRs recomputed in the test from their definition (values rounded to 8 bits,
/// a border of s pixels excluded, peak 255), on the degradation the library documents: bicubic
/// to within 1e-6 dB, TEN (GPU in the binary, the CPU reference here) within 0.02 dB.
#[test]
fn eval_psnr_is_the_psnr_of_its_images() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let gt = gray_pngs(d.path(), "gt", &[("a.png", 41, 30)]);
    let o = ten(&["eval", "--data", s(&gt), "--scale", "2", "--weights", s(&w), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let row = &v["images"][0];
    let truth = ten::imageio::load(&gt.join("a.png"), Default::default(), ten::imageio::Range::Full).unwrap().luma;
    let (truth, low) = ten::degrade::degrade_by(&truth, ten::Factor::int(2), ten::degrade::Degrade::Bicubic);
    let psnr = |a: &ten::Plane, b: &ten::Plane| {
        let q = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as f64;
        let (mut se, mut n) = (0.0, 0usize);
        for y in 2..a.h - 2 {
            for x in 2..a.w - 2 {
                se += (q(a.data[y * a.w + x]) - q(b.data[y * a.w + x])).powi(2);
                n += 1;
            }
        }
        10.0 * (255.0f64 * 255.0 / (se / n as f64)).log10()
    };
    let bicubic = psnr(&low.resize(truth.w, truth.h), &truth);
    let model = ten::Weights::load(&w).unwrap();
    let tenned = psnr(&ten::network::enhance_cpu_to(&model, &low, (truth.w, truth.h)), &truth);
    let (eb, et) = (row["psnr_bicubic"].as_f64().unwrap(), row["psnr_ten"].as_f64().unwrap());
    assert!((eb - bicubic).abs() < 1e-6, "bicubic: eval {eb}, recomputed {bicubic}");
    assert!((et - tenned).abs() < 0.02, "TEN: eval {et}, recomputed {tenned}");
}
