//! Replays the fuzz targets' seed corpus (fuzz/seeds/, written by fuzz/seeds/make_seeds.py) and
//! the regressions found by fuzzing (fuzz/regressions/) through the same loaders the targets
//! call, so CI keeps them passing without cargo-fuzz: each file is either accepted with sane
//! contents or rejected with an error that names it, and nothing panics.

use std::path::{Path, PathBuf};

use ten::imageio::{load_bytes, LoadLimits, Range};
use ten::model::Weights;

fn files(dir: &str) -> Vec<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let Ok(rd) = std::fs::read_dir(&d) else { return Vec::new() };
    let mut v: Vec<PathBuf> = rd.map(|e| e.unwrap().path()).filter(|p| p.is_file()).collect();
    v.sort();
    v
}

/// Loads `f` both ways; Ok(accepted) after checking the frame, or Err if any way rejected it
/// (the error must name the file).
fn load_checked(f: &Path) -> bool {
    let bytes = std::fs::read(f).unwrap();
    let mut ok = true;
    for range in [Range::Auto, Range::Full] {
        match load_bytes(&bytes, f, LoadLimits { max_pixels: 1 << 22 }, range) {
            Ok(fr) => {
                assert!(fr.luma.w > 0 && fr.luma.h > 0, "{}", f.display());
                let inside = fr.luma.data.iter().all(|v| v.is_finite() && (-1e-6..=1.0 + 1e-6).contains(v));
                assert!(inside, "{}: luma out of [0, 1]", f.display());
                ten::imageio::encode_png(&fr, Default::default()).unwrap();
            }
            Err(e) => {
                assert!(e.to_string().contains(&*f.to_string_lossy()), "error does not name the file: {e}");
                ok = false;
            }
        }
    }
    ok
}

#[test]
fn image_seeds_and_regressions_load_or_fail_cleanly() {
    let seeds = files("fuzz/seeds/load_image");
    assert!(seeds.len() >= 10, "seed corpus missing: {seeds:?}");
    for f in &seeds {
        // Every seed is a valid image except the truncated PNG.
        let truncated = f.to_string_lossy().contains("truncated");
        assert_eq!(load_checked(f), !truncated, "{}", f.display());
    }
    for f in files("fuzz/regressions/load_image") {
        load_checked(&f);
    }
}

#[test]
fn weights_seeds_and_regressions_are_rejected_with_a_reason() {
    let seeds = files("fuzz/seeds/load_weights");
    assert!(seeds.len() >= 5, "seed corpus missing: {seeds:?}");
    let mut all = seeds;
    all.extend(files("fuzz/regressions/load_weights"));
    for f in &all {
        let bytes = std::fs::read(f).unwrap();
        // Every seed is a malformed model; the loader must say so, naming the file.
        let e = Weights::from_bytes(&bytes, f).err().unwrap_or_else(|| panic!("{} was accepted", f.display()));
        let msg = e.to_string();
        assert!(msg.contains(&*f.to_string_lossy()) && msg.lines().count() == 1, "{msg}");
    }
    // The shipped models, the fuzzer's other seed folder, are accepted and round-trip.
    for s in Weights::shipped_scales() {
        let w = Weights::shipped(s).unwrap().unwrap();
        let b = w.to_bytes(&Vec::new()).unwrap();
        assert_eq!(Weights::from_bytes(&b, Path::new("x")).unwrap().0.params, w.params);
    }
}
