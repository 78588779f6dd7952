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
    let cases: [(&str, Breaker); 6] = [
        ("--batch", |c| c.batch = 0),
        ("--lr", |c| c.lr = f32::NAN),
        ("--patch", |c| c.patch = 1),
        ("--scale", |c| c.scale = 1),
        ("--grid-stride", |c| c.sampling = ten::train::data::Sampling::Grid { stride: 0 }),
        // A margin of half the patch leaves no pixel to train on.
        ("--loss-margin", |c| c.loss_margin = c.patch / 2),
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
