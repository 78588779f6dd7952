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
        "convert" => vec![p(&f.models[0]), "-o".into(), "w.safetensors".into()],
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

/// How one run's standard streams are set up.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Streams {
    /// stdout and stderr captured: the reference run.
    Normal,
    /// stdout a pipe whose reader is gone before the first write (`| head -c 0`).
    StdoutClosed,
    /// stdout on /dev/full (every write fails with ENOSPC).
    StdoutFull,
    /// stderr on /dev/full, stdout captured.
    StderrFull,
}

struct Run {
    code: Option<i32>,
    stdout: Vec<u8>,
    stderr: String,
    files: Vec<PathBuf>,
}

fn run_with(sub: &str, args: &[String], streams: Streams) -> Run {
    use std::process::Stdio;
    let cwd = tempfile::tempdir().unwrap();
    let full = || Stdio::from(std::fs::OpenOptions::new().write(true).open("/dev/full").expect("/dev/full"));
    let mut c = common::cli::bin();
    c.arg(sub).args(args).current_dir(cwd.path()).stdin(Stdio::null());
    match streams {
        Streams::Normal => c.stdout(Stdio::piped()).stderr(Stdio::piped()),
        Streams::StdoutClosed => c.stdout(Stdio::piped()).stderr(Stdio::piped()),
        Streams::StdoutFull => c.stdout(full()).stderr(Stdio::piped()),
        Streams::StderrFull => c.stdout(Stdio::piped()).stderr(full()),
    };
    let mut child = c.spawn().unwrap();
    if streams == Streams::StdoutClosed {
        drop(child.stdout.take());
    }
    let o = child.wait_with_output().unwrap();
    let mut files: Vec<PathBuf> = files_under(cwd.path()).iter().map(|p| p.strip_prefix(cwd.path()).unwrap().to_path_buf()).collect();
    files.sort();
    Run { code: o.status.code(), stdout: o.stdout, stderr: String::from_utf8_lossy(&o.stderr).into_owned(), files }
}

/// Every subcommand, with its report in text and (where it has one) in JSON, and `enhance`
/// writing its image to stdout: with stdout closed early it ends quietly with the status of the
/// normal run; with stdout on a full disk it fails with one error naming `<stdout>` (when it
/// has a report to write) and keeps every file it wrote; with stderr on a full disk it exits
/// as the normal run. Never a panic or exit 101.
#[test]
fn every_subcommand_survives_a_failing_stdout_or_stderr() {
    let f = fixture();
    let root = cli::Cli::command();
    let mut invocations = Vec::new();
    for sub in root.get_subcommands() {
        let name = sub.get_name().to_string();
        let b = base(&name, &f);
        let has = |id: &str| sub.get_arguments().any(|a| a.get_id() == id);
        // The report in text: without --quiet where the base has it.
        invocations.push((name.clone(), b.iter().filter(|a| *a != "--quiet").cloned().collect::<Vec<_>>()));
        if has("json") {
            invocations.push((name.clone(), b.iter().cloned().chain(["--json".to_string()]).collect()));
        }
    }
    let p = |p: &Path| p.display().to_string();
    invocations.push(("enhance".into(), vec![p(&f.small), "-o".into(), "-".into(), "--device".into(), "cpu".into()]));
    let mut failures = Vec::new();
    for (sub, args) in &invocations {
        let what = format!("ten {sub} {}", args.join(" "));
        let normal = run_with(sub, args, Streams::Normal);
        assert!(matches!(normal.code, Some(0..=1)), "{what}: the reference run exits {:?}: {}", normal.code, normal.stderr);
        for streams in [Streams::StdoutClosed, Streams::StdoutFull, Streams::StderrFull] {
            let r = run_with(sub, args, streams);
            let how = format!("{what} ({streams:?})");
            if r.code == Some(101) || r.stderr.contains("panicked") {
                failures.push(format!("{how}: panicked (exit {:?}): {}", r.code, r.stderr));
                continue;
            }
            let image_to_stdout = args.iter().any(|a| a == "-");
            match streams {
                // The image itself on a closed stdout is an error (the output was not delivered).
                Streams::StdoutClosed if image_to_stdout => {
                    if r.code != Some(1) || !r.stderr.contains("error: ") {
                        failures.push(format!("{how}: expected a clear error and exit 1, got {:?}: {}", r.code, r.stderr));
                    }
                }
                Streams::StdoutClosed => {
                    if r.code != normal.code || r.stderr.contains("<stdout>") {
                        failures.push(format!("{how}: expected a quiet end with exit {:?}, got {:?}: {}", normal.code, r.code, r.stderr));
                    }
                }
                Streams::StdoutFull => {
                    let wrote_stdout = !normal.stdout.is_empty();
                    let errors: Vec<&str> = r.stderr.lines().filter(|l| l.contains("error")).collect();
                    if wrote_stdout && (r.code != Some(1) || errors.len() != 1 || !errors[0].contains("<stdout>")) {
                        failures.push(format!("{how}: expected one error naming <stdout> and exit 1, got {:?}: {}", r.code, r.stderr));
                    } else if !wrote_stdout && r.code != normal.code {
                        failures.push(format!("{how}: writes nothing to stdout, yet exits {:?} (normally {:?})", r.code, normal.code));
                    }
                    if r.files != normal.files {
                        failures.push(format!("{how}: left {:?}, the normal run {:?}", r.files, normal.files));
                    }
                }
                Streams::StderrFull | Streams::Normal => {
                    if r.code != normal.code || r.stdout.is_empty() != normal.stdout.is_empty() || r.files != normal.files {
                        failures.push(format!(
                            "{how}: exit {:?}, {} bytes of stdout, {:?}; the normal run {:?}, {}, {:?}",
                            r.code,
                            r.stdout.len(),
                            r.files,
                            normal.code,
                            normal.stdout.len(),
                            normal.files
                        ));
                    }
                }
            }
        }
    }
    assert!(invocations.len() >= 10, "only {} invocations", invocations.len());
    assert!(failures.is_empty(), "{} runs misbehaved:\n{}", failures.len(), failures.join("\n"));
}
