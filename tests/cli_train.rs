//! `ten train` as a process: killed with SIGKILL, resumed to the same weights.

mod common;

use std::path::Path;

use common::cli::*;

#[test]
fn training_killed_with_sigkill_resumes_to_the_same_weights() {
    let d = tempfile::tempdir().unwrap();
    for (sub, n) in [("train", 3), ("val", 1)] {
        let p = d.path().join(sub);
        std::fs::create_dir(&p).unwrap();
        for i in 0..n {
            image::GrayImage::from_fn(48, 40, |x, y| image::Luma([(((x / (3 + i)) + (y / 5)) % 2 * 180 + x) as u8]))
                .save(p.join(format!("{i}.png")))
                .unwrap();
        }
    }
    let args = |out: &Path| -> Vec<String> {
        let t = d.path().join("train");
        let v = d.path().join("val");
        [
            "train",
            "--data",
            s(&t),
            "--val",
            s(&v),
            "--preset",
            "fast",
            "--batch",
            "8",
            "--patch",
            "20",
            "--patches-per-epoch",
            "80",
            "--epochs",
            "4",
            "--checkpoint-every",
            "3",
            "--val-crop",
            "0",
            "-o",
            s(out),
        ]
        .iter()
        .map(|a| a.to_string())
        .collect()
    };
    let whole = d.path().join("whole");
    let o = common::cli::bin().args(args(&whole)).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));

    let cut = d.path().join("cut");
    let ckpt = cut.join("last.safetensors");
    let mut child = common::cli::bin().args(args(&cut)).stderr(std::process::Stdio::null()).spawn().unwrap();
    let t0 = std::time::Instant::now();
    // Kill -9 once a checkpoint past step 6 exists (or after 60 s, wherever it is).
    loop {
        let step = std::fs::read(&ckpt)
            .ok()
            .and_then(|b| ten::Weights::from_bytes(&b, &ckpt).ok())
            .and_then(|(w, _)| w.meta.get("step").and_then(|v| v.parse::<u64>().ok()))
            .unwrap_or(0);
        if step >= 6 || t0.elapsed().as_secs() > 60 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // The run is still going: the kill interrupts it (a finished run would resume trivially).
    assert!(child.try_wait().unwrap().is_none(), "training finished before the kill");
    child.kill().unwrap();
    child.wait().unwrap();
    // Whatever the moment, the checkpoint is whole, and short of the end.
    let (killed, _) = ten::Weights::from_bytes(&std::fs::read(&ckpt).unwrap(), &ckpt).expect("checkpoint corrupt after kill -9");
    let at: u64 = killed.meta["step"].parse().unwrap();
    assert!(at < 40, "killed at step {at}: nothing was left to resume");
    let mut resume = args(&cut);
    resume.push("--resume".into());
    let o = common::cli::bin().args(&resume).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let load = |p: &Path| ten::Weights::from_bytes(&std::fs::read(p).unwrap(), p).unwrap();
    let (a, ea) = load(&whole.join("last.safetensors"));
    let (b, eb) = load(&ckpt);
    assert_eq!(a.meta.get("step"), Some(&"40".to_string()));
    assert!(a.params == b.params && ea == eb, "killed and resumed run differs from the uninterrupted run");
}

/// The training flags reach the run's recipe and the checkpoint's metadata: each non-default
/// value given on the command line is in `recipe`, and the command itself in `command`.
#[test]
fn training_flags_reach_the_recipe_metadata() {
    let d = tempfile::tempdir().unwrap();
    let data = d.path().join("data");
    std::fs::create_dir(&data).unwrap();
    for i in 0..2 {
        gray_png(&data.join(format!("{i}.png")), 40 + 4 * i, 36);
    }
    let out = d.path().join("run");
    let o = ten(&[
        "train",
        "--data",
        s(&data),
        "--val",
        s(&data),
        "-o",
        s(&out),
        "--scale",
        "3",
        "--preset",
        "paper",
        "--lr",
        "0.0037",
        "--weight-decay",
        "0.00017",
        "--batch",
        "3",
        "--patch",
        "18",
        "--epochs",
        "2",
        "--patches-per-epoch",
        "6",
        "--seed",
        "97",
        "--max-steps",
        "2",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let w = ten::Weights::load(&out.join("last.safetensors")).unwrap();
    let recipe = &w.meta["recipe"];
    for want in ["preset paper", "lr 0.0037", "wd 0.00017", "epochs 2", "batch 3", "patch 18", "per_epoch: 6", "seed 97"] {
        assert!(recipe.contains(want), "recipe lacks {want:?}: {recipe}");
    }
    assert_eq!((w.scale, w.meta["step"].as_str()), (3, "2"));
    assert!(w.meta["command"].contains("--lr 0.0037") && w.meta["command"].contains("--seed 97"), "{}", w.meta["command"]);
}
