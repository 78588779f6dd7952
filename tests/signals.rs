//! Preemption (`ten::util::interrupt`, src/cli/signals.rs): SIGTERM or SIGINT stops a batch
//! after the frames in flight (exit 143 / 130, no partial or temporary file, a summary of what was
//! not started) and a training run after a checkpoint; a second signal stops at once, still
//! leaving no temporary file; after SIGKILL every output under its own name is whole. Each case is
//! finished by a rerun (`--skip-existing`, `--resume`) and compared byte for byte (parameter for
//! parameter for training) with an uninterrupted run.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use common::cli::{bin, gray_png, s, stderr};

fn frames(dir: &Path, n: usize) -> PathBuf {
    let d = dir.join("in");
    std::fs::create_dir_all(&d).unwrap();
    for i in 0..n {
        gray_png(&d.join(format!("f{i:02}.png")), 200 + i as u32, 150);
    }
    d
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).map(|r| r.flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect()).unwrap_or_default();
    v.sort();
    v
}

fn signal(child: &Child, sig: &str) {
    let ok = std::process::Command::new("kill").arg(format!("-{sig}")).arg(child.id().to_string()).status().unwrap().success();
    assert!(ok, "kill -{sig} failed");
}

/// Waits until `dir` holds at least `n` finished outputs (PNG files under their own names).
fn wait_for_outputs(dir: &Path, n: usize) {
    let t = Instant::now();
    while names(dir).iter().filter(|f| f.ends_with(".png") && !f.starts_with('.')).count() < n {
        assert!(t.elapsed() < Duration::from_secs(120), "no output appeared in {}", dir.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn enhance(input: &Path, out: &Path, extra: &[&str]) -> std::process::Command {
    let mut c = bin();
    c.args(["enhance", s(input), "-o", s(out), "--scale", "2", "--jobs", "1:1", "--queue", "1"]).args(extra);
    c.stdout(Stdio::null()).stderr(Stdio::piped());
    c
}

/// Every output of `reference` is in `out` with the same bytes, and `out` holds nothing else.
fn same_as(reference: &Path, out: &Path) {
    assert_eq!(names(out), names(reference), "{} and {} hold different files", out.display(), reference.display());
    for f in names(reference) {
        assert_eq!(
            std::fs::read(out.join(&f)).unwrap(),
            std::fs::read(reference.join(&f)).unwrap(),
            "{f} differs from the uninterrupted run"
        );
    }
}

/// 16 frames in a fresh directory, and their uninterrupted enhancement in `ref/`.
fn batch_with_reference() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let input = frames(d.path(), 16);
    let reference = d.path().join("ref");
    assert!(enhance(&input, &reference, &[]).status().unwrap().success());
    (d, input, reference)
}

#[test]
fn sigterm_and_sigint_stop_a_batch_cleanly_and_skip_existing_finishes_it() {
    let (d, input, reference) = batch_with_reference();
    for (sig, code) in [("TERM", 143), ("INT", 130)] {
        let out = d.path().join(format!("out-{sig}"));
        let child = enhance(&input, &out, &[]).spawn().unwrap();
        wait_for_outputs(&out, 2);
        signal(&child, sig);
        let o = child.wait_with_output().unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(code), "SIG{sig}: {err}");
        assert!(err.contains("not started") && err.contains("--skip-existing"), "SIG{sig}: {err}");
        let left = names(&out);
        assert!(left.len() < 16, "SIG{sig} came too late to test anything: {left:?}");
        assert!(left.iter().all(|f| !f.starts_with('.')), "SIG{sig} left a temporary file: {left:?}");
        for f in &left {
            assert_eq!(std::fs::read(out.join(f)).unwrap(), std::fs::read(reference.join(f)).unwrap(), "{f} is not whole");
        }
        let o = enhance(&input, &out, &["--skip-existing"]).output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        same_as(&reference, &out);
    }
}

#[test]
fn a_second_signal_stops_at_once_and_kill_9_leaves_whole_outputs() {
    let (d, input, reference) = batch_with_reference();
    // Two SIGTERMs: the second ends the run at once, without temporary files.
    let out = d.path().join("twice");
    let child = enhance(&input, &out, &[]).spawn().unwrap();
    wait_for_outputs(&out, 1);
    signal(&child, "TERM");
    std::thread::sleep(Duration::from_millis(5));
    signal(&child, "TERM");
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(143), "{err}");
    // The second signal ended it, not the first's orderly stop (which prints the summary).
    assert!(err.contains("second signal: stopped at once") && !err.contains("not started"), "{err}");
    assert!(names(&out).iter().all(|f| !f.starts_with('.')), "a temporary file is left: {:?}", names(&out));
    assert!(enhance(&input, &out, &["--skip-existing"]).status().unwrap().success());
    same_as(&reference, &out);
    // SIGKILL at a few seeded moments: whatever is under an output's name is whole; only
    // temporary files (.ten-*.tmp) can be left, and a rerun finishes the batch.
    for (k, ms) in [30u64, 170, 420].iter().enumerate() {
        let out = d.path().join(format!("killed-{k}"));
        let mut child = enhance(&input, &out, &[]).spawn().unwrap();
        wait_for_outputs(&out, 1);
        std::thread::sleep(Duration::from_millis(*ms));
        assert!(child.try_wait().unwrap().is_none(), "the batch ended before SIGKILL at {ms} ms: nothing interrupted");
        child.kill().unwrap();
        child.wait().unwrap();
        for f in names(&out) {
            if f.starts_with(".ten-") && f.ends_with(".tmp") {
                std::fs::remove_file(out.join(&f)).unwrap();
                continue;
            }
            assert_eq!(std::fs::read(out.join(&f)).unwrap(), std::fs::read(reference.join(&f)).unwrap(), "{f} is not whole after SIGKILL");
        }
        assert!(enhance(&input, &out, &["--skip-existing"]).status().unwrap().success());
        same_as(&reference, &out);
    }
}

#[test]
fn sigterm_checkpoints_training_and_resume_matches_an_uninterrupted_run() {
    let d = tempfile::tempdir().unwrap();
    let data = d.path().join("data");
    std::fs::create_dir(&data).unwrap();
    for i in 0..3 {
        gray_png(&data.join(format!("t{i}.png")), 48 + 8 * i, 40);
    }
    // One epoch of 300 steps and no periodic checkpoint: before the end, only the stop itself
    // can write a checkpoint, so one that exists proves the signal was handled mid-run.
    let train = |out: &Path, extra: &[&str]| {
        let mut c = bin();
        c.args(["train", "--data", s(&data), "--val", s(&data), "-o", s(out), "--scale", "2", "--preset", "fast"])
            .args(["--epochs", "1", "--max-steps", "300", "--batch", "2", "--patches-per-epoch", "600", "--patch", "16", "--quiet"])
            .args(["--checkpoint-every", "0"])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        c
    };
    let whole = d.path().join("whole");
    let t = Instant::now();
    let o = train(&whole, &[]).output().unwrap();
    let took = t.elapsed();
    assert!(o.status.success(), "{}", stderr(&o));
    let run = d.path().join("run");
    let mut child = train(&run, &[]).spawn().unwrap();
    // A third of an uninterrupted run on this machine: mid-way (a signal during set-up stops
    // after the first step, still a checkpoint of the stop's own).
    std::thread::sleep(took / 3);
    assert!(child.try_wait().unwrap().is_none(), "training ended within a third of its own time ({took:?})");
    assert!(!run.join("last.safetensors").exists(), "a checkpoint before the stop: the test proves nothing");
    signal(&child, "TERM");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143), "{}", stderr(&o));
    let stopped = ten::Weights::load(&run.join("last.safetensors")).expect("the stop writes a checkpoint");
    let step: u64 = stopped.meta["step"].parse().unwrap();
    assert!(step < 300, "the stop came after the last step ({step})");
    assert!(names(&run).iter().all(|f| !f.starts_with('.')), "a temporary file is left: {:?}", names(&run));
    let o = train(&run, &["--resume"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (ten::Weights::load(&whole.join("last.safetensors")).unwrap(), ten::Weights::load(&run.join("last.safetensors")).unwrap());
    assert_eq!(b.meta["step"], "300");
    assert!(a.params == b.params, "stopped at step {step} and resumed, the weights differ from the uninterrupted run");
}
