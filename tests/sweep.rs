//! Hostile values for every option of every subcommand: the options are read from the CLI's own
//! clap definition (the binary's `src/cli` compiled in here), so a new flag is swept without
//! editing this test. Each value runs the real binary in a fresh working directory; no run may
//! panic (exit 101, "panicked"), exit with anything but 0, 1 or 2, print more than a few lines
//! of error, or leave a file behind when it fails.

mod common;

#[allow(dead_code, unused_imports)]
#[path = "../src/cli/mod.rs"]
mod cli;

use std::path::{Path, PathBuf};

use clap::CommandFactory;

/// Lines of stderr a failing run may print (the adapter line and the recipe may precede the
/// error line; clap adds a blank line and a hint).
const MAX_ERROR_LINES: usize = 6;

fn gray_png(path: &Path, w: u32, h: u32) {
    image::GrayImage::from_fn(w, h, |x, y| image::Luma([((x * 7 + y * 13) % 256) as u8])).save(path).unwrap();
}

/// Files (not directories) under `dir`, recursively.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files_under(&p));
        } else {
            out.push(p);
        }
    }
    out
}

struct Fixture {
    _root: tempfile::TempDir,
    data: PathBuf,
    small: PathBuf,
    models: [PathBuf; 2],
}

fn fixture() -> Fixture {
    let root = tempfile::tempdir().unwrap();
    let data = root.path().join("data");
    std::fs::create_dir(&data).unwrap();
    gray_png(&data.join("a.png"), 40, 40);
    let small = root.path().join("small.png");
    gray_png(&small, 16, 12);
    let models = [1, 2].map(|seed| {
        let p = root.path().join(format!("m{seed}.safetensors"));
        ten::Weights::he_init(2, seed).save(&p, false, &Vec::new()).unwrap();
        p
    });
    Fixture { _root: root, data, small, models }
}

/// A quick, valid invocation of each subcommand; outputs are relative (they land in the run's
/// fresh working directory).
fn base(sub: &str, f: &Fixture) -> Vec<String> {
    let p = |p: &Path| p.display().to_string();
    let v: Vec<String> = match sub {
        "enhance" => vec![p(&f.small), "-o".into(), "out.png".into(), "--device".into(), "cpu".into(), "--quiet".into()],
        "eval" => vec!["--data".into(), p(&f.data), "--device".into(), "cpu".into(), "--quiet".into()],
        "init-weights" => vec!["-o".into(), "w.safetensors".into()],
        "blend" => vec![p(&f.models[0]), p(&f.models[1]), "-t".into(), "0.5".into(), "-o".into(), "w.safetensors".into()],
        "bench" => vec!["--size".into(), "16x16".into(), "--runs".into(), "1".into()],
        "train" => [
            "--data",
            &p(&f.data),
            "--val",
            &p(&f.data),
            "-o",
            "run",
            "--epochs",
            "1",
            "--max-steps",
            "2",
            "--batch",
            "2",
            "--patches-per-epoch",
            "4",
            "--patch",
            "16",
            "--quiet",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        "devices" => vec![],
        "tune" => vec!["--size".into(), "16x16".into()],
        other => panic!("no base invocation for the subcommand `{other}`: add one to tests/sweep.rs"),
    };
    v
}

/// `base` with the option `long` (and its value) removed, if present.
fn without(base: &[String], long: &str, short: Option<char>) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < base.len() {
        let a = &base[i];
        if *a == format!("--{long}") || short.is_some_and(|c| *a == format!("-{c}")) {
            i += 2;
            continue;
        }
        out.push(a.clone());
        i += 1;
    }
    out
}

#[test]
fn every_option_survives_hostile_values() {
    let f = fixture();
    let hostile_dir = tempfile::tempdir().unwrap();
    let values: Vec<String> = vec![
        "0".into(),
        "1".into(),
        "-1".into(),
        "99999999999999999999".into(),
        "nan".into(),
        "inf".into(),
        "".into(),
        "garbage".into(),
        "/nonexistent/ten-sweep/x.png".into(),
        hostile_dir.path().display().to_string(),
    ];
    let root = cli::Cli::command();
    let (mut runs, mut swept, mut failures) = (0, Vec::new(), Vec::new());
    for sub in root.get_subcommands() {
        let name = sub.get_name().to_string();
        let b = base(&name, &f);
        for arg in sub.get_arguments() {
            if !arg.get_action().takes_values() {
                continue;
            }
            let id = arg.get_id().to_string();
            let long = arg.get_long().map(str::to_string);
            swept.push(format!("{name} {}", long.as_deref().map_or(format!("<{id}>"), |l| format!("--{l}"))));
            for v in &values {
                let args: Vec<String> = match &long {
                    Some(l) => {
                        let mut a = without(&b, l, arg.get_short());
                        a.push(format!("--{l}"));
                        a.push(v.clone());
                        a
                    }
                    // The positional (enhance's inputs) is replaced by the hostile value.
                    None => std::iter::once(v.clone()).chain(b.iter().skip(1).cloned()).collect(),
                };
                let cwd = tempfile::tempdir().unwrap();
                let o = common::cli::bin().arg(&name).args(&args).current_dir(cwd.path()).output().unwrap();
                runs += 1;
                let err = String::from_utf8_lossy(&o.stderr);
                let code = o.status.code();
                let lines = err.lines().filter(|l| !l.trim().is_empty()).count();
                let what = format!("ten {name} {}", args.join(" "));
                if code == Some(101) || err.contains("panicked") {
                    failures.push(format!("{what}: panicked (exit {code:?}): {err}"));
                } else if !matches!(code, Some(0..=2)) {
                    failures.push(format!("{what}: exit {code:?}, expected 0, 1 or 2: {err}"));
                } else if code != Some(0) {
                    let left = files_under(cwd.path());
                    if lines > MAX_ERROR_LINES {
                        failures.push(format!("{what}: {lines} lines of stderr (at most {MAX_ERROR_LINES}): {err}"));
                    } else if !err.to_lowercase().contains("error") {
                        failures.push(format!("{what}: failed (exit {code:?}) without an error line: {err}"));
                    } else if !left.is_empty() {
                        failures.push(format!("{what}: failed but left {left:?}"));
                    }
                }
            }
        }
    }
    eprintln!("swept {} options with {} runs: {}", swept.len(), runs, swept.join(", "));
    assert!(swept.len() >= 30, "only {} options found in the CLI definition: {swept:?}", swept.len());
    assert!(failures.is_empty(), "{} of {runs} runs misbehaved:\n{}", failures.len(), failures.join("\n"));
}
