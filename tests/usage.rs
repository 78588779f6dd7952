//! Usage errors: values at the edges of the ranges give one-line errors naming the flag, exit
//! code 2 for usage and 1 for runtime failures, and the library's errors sort into kinds.

mod common;

use std::path::Path;
use std::process::Output;

use ten::train::{Config, Preset};
use ten::ErrorKind;

fn ten(cwd: &Path, args: &[&str]) -> Output {
    common::cli::bin().args(args).current_dir(cwd).output().expect("run ten")
}

fn gray_png(path: &Path, w: u32, h: u32) {
    image::GrayImage::from_fn(w, h, |x, y| image::Luma([((x * 7 + y * 13) % 256) as u8])).save(path).unwrap();
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn train_skips_images_smaller_than_the_patch_and_refuses_when_none_is_left() {
    let d = tempfile::tempdir().unwrap();
    let data = d.path().join("data");
    std::fs::create_dir(&data).unwrap();
    gray_png(&data.join("big.png"), 40, 40);
    gray_png(&data.join("tiny.png"), 24, 20);
    let data_s = data.to_str().unwrap();
    let args = [
        "train",
        "--data",
        data_s,
        "--val",
        data_s,
        "-o",
        "run",
        "--epochs",
        "1",
        "--max-steps",
        "1",
        "--batch",
        "2",
        "--patches-per-epoch",
        "2",
        "--quiet",
    ];
    let o = ten(d.path(), &args);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("warning: skipped") && err.contains("tiny.png") && err.contains("24x20"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    std::fs::remove_file(data.join("big.png")).unwrap();
    let args2: Vec<&str> = args.iter().map(|a| if *a == "run" { "run2" } else { a }).collect();
    let o = ten(d.path(), &args2);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no image large enough") && err.contains("tiny.png"), "{err}");
    assert!(!d.path().join("run2").exists(), "a refused run leaves no run directory");
}

#[test]
fn zero_batch_stride_runs_and_nan_lr_are_usage_errors_naming_the_flag() {
    let d = tempfile::tempdir().unwrap();
    for (args, flag) in [
        (&["train", "--data", "d", "--val", "d", "-o", "r", "--batch", "0"][..], "--batch"),
        (&["train", "--data", "d", "--val", "d", "-o", "r", "--grid-stride", "0"][..], "--grid-stride"),
        (&["train", "--data", "d", "--val", "d", "-o", "r", "--lr", "nan"][..], "--lr"),
        (&["train", "--data", "d", "--val", "d", "-o", "r", "--patch", "14"][..], "--patch"),
        (&["train", "--data", "d", "--val", "d", "-o", "r", "--scale", "1"][..], "--scale"),
        (&["train", "--data", "d", "--val", "d", "-o", "r", "--mix-noise", "4..1"][..], "--mix-noise"),
        (&["train", "--data", "d", "--val", "d", "-o", "r", "--mix-noise", "1..x"][..], "--mix-noise"),
        (&["bench", "--runs", "0"][..], "--runs"),
        (&["bench", "--train", "--batch", "0"][..], "--batch"),
    ] {
        let o = ten(d.path(), args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        let first = err.lines().next().unwrap_or_default();
        assert!(first.starts_with("error:") && first.contains(flag), "{args:?}: {err}");
    }
    // A runtime failure (a data folder that does not exist) exits 1.
    let o = ten(d.path(), &["train", "--data", "nowhere", "--val", "nowhere", "-o", "r", "--quiet"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
}

#[test]
fn config_validate_guards_library_callers_with_usage_errors() {
    let ok = Config::preset(Preset::Fast, 2, "d".into(), "v".into(), "o".into());
    assert!(ok.validate().is_ok());
    type Breaker = fn(&mut Config);
    // The library names its own settings (the CLI names them as flags: cli_* tests).
    let cases: [(&str, Breaker); 6] = [
        ("`Config.batch`", |c| c.batch = 0),
        ("`Config.lr`", |c| c.lr = f32::NAN),
        ("`Config.patch`", |c| c.patch = 1),
        ("`Config.scale`", |c| c.scale = 1),
        ("`Sampling::Grid.stride`", |c| c.sampling = ten::train::data::Sampling::Grid { stride: 0 }),
        // A margin of half the patch leaves no pixel to train on.
        ("`Config.loss_margin`", |c| c.loss_margin = c.patch / 2),
    ];
    for (flag, break_it) in cases {
        let mut c = ok.clone();
        break_it(&mut c);
        let e = c.validate().expect_err(flag);
        assert_eq!(e.kind(), ErrorKind::Usage, "{flag}: {e}");
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains(flag), "{flag}: {e}");
    }
    let diverged = ten::Error::Diverged { step: 3, loss: f64::NAN };
    assert_eq!((diverged.kind(), diverged.exit_code()), (ErrorKind::Diverged, 1));
    assert_eq!(ten::Error::Internal("x".into()).kind(), ErrorKind::Internal);
}

/// `ten blend` writes (1 - t) A + t B with its command and both models' provenance, refuses a
/// t outside 0..=1 and models of two scales with one line each, and never overwrites unasked.
#[test]
fn blend_writes_the_interpolation_and_refuses_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let (a, b, x3) = (d.path().join("a.safetensors"), d.path().join("b.safetensors"), d.path().join("x3.safetensors"));
    ten::Weights::he_init(2, 1).save(&a, false, &Vec::new()).unwrap();
    ten::Weights::he_init(2, 2).save(&b, false, &Vec::new()).unwrap();
    ten::Weights::he_init(3, 1).save(&x3, false, &Vec::new()).unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let o = ten(d.path(), &["blend", &s(&a), &s(&b), "-t", "0.3", "-o", "m.safetensors"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = ten::Weights::load(&d.path().join("m.safetensors")).unwrap();
    let want = ten::Weights::blend(&ten::Weights::load(&a).unwrap(), &ten::Weights::load(&b).unwrap(), 0.3).unwrap();
    assert_eq!(m.params, want.params);
    assert!(m.meta["command"].contains("blend") && m.meta.contains_key("commit") && m.meta["blend"].contains("t = 0.3"), "{:?}", m.meta);
    let before = std::fs::read(d.path().join("m.safetensors")).unwrap();
    for (args, code, says) in
        [(vec!["-t", "0.5"], 1, "exists"), (vec!["-t", "1.5", "--overwrite"], 2, "0..=1"), (vec!["-t", "nan", "--overwrite"], 2, "0..=1")]
    {
        let mut all = vec!["blend".to_string(), s(&a), s(&b), "-o".into(), "m.safetensors".into()];
        all.extend(args.iter().map(|v| v.to_string()));
        let o = ten(d.path(), &all.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(o.status.code(), Some(code), "{all:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{all:?}: {}", stderr(&o));
    }
    let o = ten(d.path(), &["blend", &s(&a), &s(&x3), "-t", "0.5", "-o", "m3.safetensors"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("x2 and x3") && !d.path().join("m3.safetensors").exists(), "{}", stderr(&o));
    assert_eq!(std::fs::read(d.path().join("m.safetensors")).unwrap(), before, "refused runs left m.safetensors as it was");
}
