//! `ten eval`: JSON fields and the plot.

mod common;

use common::cli::*;

#[test]
fn eval_json_fields_and_plot_png() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let gt = d.path().join("gt");
    std::fs::create_dir(&gt).unwrap();
    gray_png(&gt.join("a.png"), 40, 30);
    gray_png(&gt.join("b.png"), 33, 27);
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
