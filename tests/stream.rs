//! Raw frame streams through real pipes (`ten enhance --raw WxH:FMT - -o -`): the same bytes as
//! single-file runs, short and empty streams, a downstream reader that goes away, and
//! `--method bicubic`.

mod common;

use std::io::{Read, Write};
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use ten::stream::{RawSpec, RunningRange, StreamRange, RUNNING_DECAY};

const W: usize = 29;
const H: usize = 17;

fn frame16(n: usize) -> Vec<u16> {
    (0..W * H).map(|i| 7000 + ((i % W) * 31 + (i / W) * 17 + n * 5) as u16 % 300).collect()
}

fn bytes16(v: &[u16]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// `ten args` with stdin, stdout and stderr piped.
fn spawn(args: &[&str]) -> std::process::Child {
    common::cli::bin().args(args).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap()
}

/// Runs `ten args` with `input` piped in; returns (exit code, stdout, stderr).
fn piped(args: &[&str], input: Vec<u8>) -> (Option<i32>, Vec<u8>, String) {
    let mut child = spawn(args);
    let mut stdin = child.stdin.take().unwrap();
    let feeder = std::thread::spawn(move || {
        let _ = stdin.write_all(&input);
    });
    let o = child.wait_with_output().unwrap();
    feeder.join().unwrap();
    (o.status.code(), o.stdout, String::from_utf8_lossy(&o.stderr).into_owned())
}

fn single_file_16(dir: &Path, n: usize, extra: &[&str]) -> Vec<u16> {
    let inp = dir.join(format!("f{n}.png"));
    let out = dir.join(format!("o{n}.png"));
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(W as u32, H as u32, frame16(n)).unwrap().save(&inp).unwrap();
    let mut args = vec!["enhance", inp.to_str().unwrap(), "-o", out.to_str().unwrap(), "--range", "full", "--quiet", "--overwrite"];
    args.extend_from_slice(extra);
    let o = common::cli::bin().args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    image::open(&out).unwrap().into_luma16().into_raw()
}

#[test]
fn n_frames_through_a_pipe_equal_n_single_file_runs_byte_for_byte() {
    let d = tempfile::tempdir().unwrap();
    let n = 4;
    for extra in [&[][..], &["--method", "bicubic"][..]] {
        let input: Vec<u8> = (0..n).flat_map(|k| bytes16(&frame16(k))).collect();
        let spec = format!("{W}x{H}:gray16le");
        let mut args = vec!["enhance", "--raw", &spec, "-", "-o", "-", "--range", "full", "--quiet"];
        args.extend_from_slice(extra);
        let (code, out, err) = piped(&args, input);
        assert_eq!(code, Some(0), "{err}");
        let per = 2 * W * H * 4;
        assert_eq!(out.len(), n * per, "{n} frames of {}x{} x 2 bytes", 2 * W, 2 * H);
        for k in 0..n {
            let want = bytes16(&single_file_16(d.path(), k, extra));
            let got = &out[k * per..(k + 1) * per];
            if let Some(i) = (0..per).find(|&i| got[i] != want[i]) {
                panic!("{extra:?} frame {k}: first differing byte {i}: stream {} vs file {}", got[i], want[i]);
            }
        }
    }
}

/// Frame k of a 16-bit stream whose span (over 1,100 counts) and level change from frame to
/// frame, so that each range mode maps it differently.
fn wide16(k: usize) -> Vec<u16> {
    (0..W * H).map(|i| (5000 + ((i % W) * 37 + (i / W) * 101 + k * 13) % 97 * (12 + 3 * k) + 40 * k) as u16).collect()
}

/// What the stream must write for one frame, computed here from the definitions: counts to
/// (c - lo) / (hi - lo), the shipped x2 model by the CPU reference, back to lo + y (hi - lo),
/// rounded and clamped to the format.
fn expected_frame(counts: &[f32], (lo, hi): (f32, f32), max: f32) -> Vec<f32> {
    let w = ten::Weights::shipped(2).unwrap().unwrap();
    let plane = ten::Plane::new(W, H, counts.iter().map(|&c| (c - lo) / (hi - lo)).collect());
    let y = ten::network::enhance_cpu_to(&w, &plane, (2 * W, 2 * H));
    y.data.iter().map(|&v| (lo + v * (hi - lo)).round().clamp(0.0, max)).collect()
}

/// Every range mode end to end by value, on the CPU reference (`--device cpu`, `--model clean`):
/// `full` (v / 65535), `fixed:LO:HI` (a band inside the frames' span, so values outside it
/// extrapolate), `auto` (the running range: frame 1 its own min..max, then widening at once and
/// narrowing by RUNNING_DECAY, computed here by hand), and gray8 (v / 255). Each frame within one
/// count of its expectation; the modes differ from each other by more, so a stream that ignored
/// its range would fail.
#[test]
fn every_range_mode_maps_the_stream_by_value() {
    let n = 3;
    let frames: Vec<Vec<u16>> = (0..n).map(wide16).collect();
    let input: Vec<u8> = frames.iter().flat_map(|f| bytes16(f)).collect();
    let spec = format!("{W}x{H}:gray16le");
    // The running range by its definition.
    let mut running = Vec::new();
    for f in &frames {
        let (fmin, fmax) = (*f.iter().min().unwrap() as f32, *f.iter().max().unwrap() as f32);
        let next = match running.last() {
            None => (fmin, fmax),
            Some(&(lo, hi)) => (
                if fmin < lo { fmin } else { lo + RUNNING_DECAY * (fmin - lo) },
                if fmax > hi { fmax } else { hi + RUNNING_DECAY * (fmax - hi) },
            ),
        };
        running.push(next);
    }
    assert!(running[1] != running[0] && running[2] != running[1], "the running range moves: {running:?}");
    let modes: [(&str, Vec<(f32, f32)>); 3] =
        [("full", vec![(0.0, 65535.0); n]), ("fixed:5100:6000", vec![(5100.0, 6000.0); n]), ("auto", running)];
    let mut outs = Vec::new();
    for (mode, ranges) in &modes {
        let args = ["enhance", "--raw", &spec, "-", "-o", "-", "--range", mode, "--device", "cpu", "--model", "clean", "--quiet"];
        let (code, out, err) = piped(&args, input.clone());
        assert_eq!(code, Some(0), "--range {mode}: {err}");
        let per = 4 * W * H;
        assert_eq!(out.len(), n * per * 2, "--range {mode}: {n} frames of {}x{} x 2 bytes", 2 * W, 2 * H);
        let got: Vec<f32> = out.chunks(2).map(|b| u16::from_le_bytes([b[0], b[1]]) as f32).collect();
        for (k, f) in frames.iter().enumerate() {
            let counts: Vec<f32> = f.iter().map(|&c| c as f32).collect();
            let want = expected_frame(&counts, ranges[k], 65535.0);
            let frame = &got[k * per..(k + 1) * per];
            if let Some(i) = (0..per).find(|&i| (frame[i] - want[i]).abs() > 1.0) {
                panic!("--range {mode} frame {}: first mismatch at pixel {i}: expected {}, actual {}", k + 1, want[i], frame[i]);
            }
        }
        outs.push(got);
    }
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        let most = outs[a].iter().zip(&outs[b]).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
        assert!(most > 2.0, "--range {} and {} write the same frames (at most {most} counts apart)", modes[a].0, modes[b].0);
    }
    // gray8: v / 255 and back.
    let g8: Vec<u8> = (0..2 * W * H).map(|i| (20 + (i * 37 % 211)) as u8).collect();
    let args = ["enhance", "--raw", &format!("{W}x{H}:gray8"), "-", "-o", "-", "--device", "cpu", "--model", "clean", "--quiet"];
    let (code, out, err) = piped(&args, g8.clone());
    assert_eq!(code, Some(0), "gray8: {err}");
    let per = 4 * W * H;
    assert_eq!(out.len(), 2 * per);
    for k in 0..2 {
        let counts: Vec<f32> = g8[k * W * H..(k + 1) * W * H].iter().map(|&c| c as f32).collect();
        let want = expected_frame(&counts, (0.0, 255.0), 255.0);
        if let Some(i) = (0..per).find(|&i| (out[k * per + i] as f32 - want[i]).abs() > 1.0) {
            panic!("gray8 frame {}: first mismatch at pixel {i}: expected {}, actual {}", k + 1, want[i], out[k * per + i]);
        }
    }
}

#[test]
fn gray8_stream_writes_gray8_frames_of_s_times_the_size() {
    let input: Vec<u8> = (0..3 * W * H).map(|i| (i * 7 % 251) as u8).collect();
    let (code, out, err) = piped(&["enhance", "--raw", &format!("{W}x{H}:gray8"), "-", "-o", "-", "--scale", "3", "--quiet"], input);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(out.len(), 3 * 9 * W * H);
}

#[test]
fn a_short_last_frame_is_named_after_the_complete_frames_are_written() {
    let mut input: Vec<u8> = (0..2).flat_map(|k| bytes16(&frame16(k))).collect();
    input.extend_from_slice(&bytes16(&frame16(2))[..100]);
    let (code, out, err) = piped(&["enhance", "--raw", &format!("{W}x{H}:gray16le"), "-", "-o", "-", "--quiet"], input);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(out.len(), 2 * 2 * W * H * 4, "the two complete frames were written");
    assert!(err.contains("frame 3 is short") && err.contains("100 of"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn an_empty_stream_is_an_error() {
    let (code, out, err) = piped(&["enhance", "--raw", &format!("{W}x{H}:gray16le"), "-", "-o", "-", "--quiet"], Vec::new());
    assert_eq!(code, Some(1), "{err}");
    assert!(out.is_empty());
    assert!(err.contains("no frame"), "{err}");
}

#[test]
fn a_reader_that_goes_away_ends_the_stream_with_an_error_not_a_hang() {
    let mut child = spawn(&["enhance", "--raw", &format!("{W}x{H}:gray16le"), "-", "-o", "-", "--quiet", "--method", "bicubic"]);
    let mut stdin = child.stdin.take().unwrap();
    // An endless upstream, as a camera is.
    std::thread::spawn(move || {
        let f = bytes16(&frame16(0));
        while stdin.write_all(&f).is_ok() {}
    });
    let mut stdout = child.stdout.take().unwrap();
    let mut first = vec![0u8; 100];
    stdout.read_exact(&mut first).unwrap();
    drop(stdout);
    let t0 = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if t0.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("ten still running 60 s after its reader went away");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("standard output") && err.to_lowercase().contains("broken pipe"), "{err}");
}

#[test]
fn a_stream_to_a_file_is_atomic() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("big.raw");
    let mut input = bytes16(&frame16(0));
    input.extend_from_slice(&[1, 2, 3]);
    let args = ["enhance", "--raw", &format!("{W}x{H}:gray16le"), "-", "-o", out.to_str().unwrap(), "--quiet"];
    let (code, _, err) = piped(&args, input);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0, "a failed stream leaves no file");
    let (code, _, err) = piped(&args, bytes16(&frame16(0)));
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(std::fs::metadata(&out).unwrap().len() as usize, 2 * W * H * 4);
}

#[test]
fn raw_spec_and_range_parse_and_refuse() {
    assert_eq!("320x256:gray16le".parse::<RawSpec>().unwrap(), RawSpec { w: 320, h: 256, fmt: ten::stream::PixFmt::Gray16le });
    for bad in ["320x256", "0x256:gray8", "320x256:rgb24", "x:gray8", ""] {
        assert!(bad.parse::<RawSpec>().is_err(), "{bad:?}");
    }
    assert_eq!("fixed:100:900".parse::<StreamRange>().unwrap(), StreamRange::Fixed { lo: 100, hi: 900 });
    for bad in ["fixed:900:100", "fixed:1", "fixed:0:70000", "sometimes"] {
        assert!(bad.parse::<StreamRange>().is_err(), "{bad:?}");
    }
}

/// The running range widens at once (nothing clips) and narrows by RUNNING_DECAY of the gap per
/// frame (no flicker when a hot pixel comes and goes).
#[test]
fn running_range_widens_at_once_and_narrows_slowly() {
    let mut r = RunningRange::default();
    assert_eq!(r.update(7000.0, 7300.0), (7000.0, 7300.0));
    assert_eq!(r.update(7000.0, 9000.0), (7000.0, 9000.0), "a hot pixel widens at once");
    let (_, hi) = r.update(7000.0, 7300.0);
    assert!((hi - (9000.0 - RUNNING_DECAY * 1700.0)).abs() < 1e-3, "then narrows by {RUNNING_DECAY} of the gap: {hi}");
    for _ in 0..200 {
        r.update(7000.0, 7300.0);
    }
    let (lo, hi) = r.update(7000.0, 7300.0);
    assert!((lo - 7000.0).abs() < 1e-3 && (hi - 7300.0).abs() < 0.5, "{lo}..{hi}");
    assert_eq!(RunningRange::default().update(5.0, 5.0), (5.0, 6.0), "a flat frame maps 1 count wide");
}

#[test]
fn fixed_range_is_refused_for_files() {
    let d = tempfile::tempdir().unwrap();
    let inp = d.path().join("a.png");
    image::GrayImage::from_fn(8, 8, |x, _| image::Luma([x as u8])).save(&inp).unwrap();
    let o = common::cli::bin()
        .args(["enhance", inp.to_str().unwrap(), "-o", d.path().join("b.png").to_str().unwrap(), "--range", "fixed:0:100"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--raw"));
}

/// A writer the test can read after `stream::run` took it.
#[derive(Clone, Default)]
struct Shared(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);

impl Write for Shared {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Frames of W x H gray8, then (when `panic_after` is set) a read that panics.
struct Frames {
    data: std::io::Cursor<Vec<u8>>,
    panic_after: bool,
}

impl Read for Frames {
    fn read(&mut self, b: &mut [u8]) -> std::io::Result<usize> {
        let n = self.data.read(b)?;
        if n == 0 && self.panic_after {
            panic!("simulated bug in the reader");
        }
        Ok(n)
    }
}

fn gray8_frames(n: usize) -> Vec<u8> {
    (0..n * W * H).map(|i| (i * 7 % 251) as u8).collect()
}

fn stream_opts() -> ten::stream::StreamOptions {
    ten::stream::StreamOptions { spec: format!("{W}x{H}:gray8").parse().unwrap(), range: StreamRange::Full, out: (2 * W, 2 * H), depth: 2 }
}

/// However a stream stops, every frame computed before the error is written first, and the
/// error names the frame: an upscaler error on frame 4, a frame of the wrong size on frame 4, and
/// a reader that panics after 5 frames (an error, never a clean end).
#[test]
fn a_stream_cut_short_writes_every_computed_frame_then_names_the_failure() {
    for case in ["upscaler error", "wrong size", "reader panic"] {
        let out = Shared::default();
        let input = Frames { data: std::io::Cursor::new(gray8_frames(5)), panic_after: case == "reader panic" };
        let mut k = 0;
        let r = ten::stream::run("cam", input, out.clone(), stream_opts(), |p| {
            k += 1;
            match (case, k) {
                ("upscaler error", 4) => Err(ten::Error::Gpu { what: "conv2d".into(), message: "simulated device fault".into() }),
                ("wrong size", 4) => Ok(p.upscale(3)),
                _ => Ok(p.upscale(2)),
            }
        });
        let e = r.expect_err(case).to_string();
        let frames = out.0.lock().unwrap().len() / (4 * W * H);
        match case {
            "reader panic" => {
                assert!(e.contains("panicked"), "{case}: {e}");
                assert_eq!(frames, 5, "{case}: every frame read was written");
            }
            _ => {
                assert!(e.contains("frame 4"), "{case}: the error names the frame: {e}");
                assert_eq!(frames, 3, "{case}: the 3 frames before the failure are written");
            }
        }
        assert_eq!(out.0.lock().unwrap().len() % (4 * W * H), 0, "{case}: whole frames only");
    }
}

/// A raw stream written to a file goes through the one atomic-write path of every output: its
/// mode is what the umask makes of 0666, and SIGTERM mid-stream leaves neither the output nor a
/// temporary file behind.
#[test]
fn a_raw_stream_to_a_file_follows_the_umask_and_leaves_nothing_on_sigterm() {
    use std::os::unix::fs::PermissionsExt;
    let d = tempfile::tempdir().unwrap();
    let spec = format!("{W}x{H}:gray8");
    let ten = env!("CARGO_BIN_EXE_ten");
    for (umask, mode) in [("022", 0o644), ("027", 0o640)] {
        let out = d.path().join(format!("u{umask}.raw"));
        let mut child = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!("umask {umask}; exec \"$0\" \"$@\""))
            .arg(ten)
            .args(["enhance", "--raw", &spec, "-", "-o", out.to_str().unwrap(), "--method", "bicubic", "--quiet"])
            .env("TEN_TUNE", "off")
            .stdin(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        child.stdin.take().unwrap().write_all(&gray8_frames(2)).unwrap();
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let got = std::fs::metadata(&out).unwrap().permissions().mode() & 0o777;
        assert_eq!(got, mode, "umask {umask}: mode {got:o}, expected {mode:o}");
    }
    let dir = d.path().join("sig");
    std::fs::create_dir(&dir).unwrap();
    let out = dir.join("out.raw");
    let mut child = spawn(&["enhance", "--raw", &spec, "-", "-o", out.to_str().unwrap(), "--method", "bicubic", "--quiet"]);
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(&gray8_frames(1)).unwrap();
    // The stream is open (stdin stays open): wait for its temporary file, then stop it.
    let t = Instant::now();
    while std::fs::read_dir(&dir).unwrap().count() == 0 {
        assert!(t.elapsed() < Duration::from_secs(60), "no temporary file appeared");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    assert!(child.try_wait().unwrap().is_none(), "the stream was still running when signalled");
    assert!(std::process::Command::new("kill").arg("-TERM").arg(child.id().to_string()).status().unwrap().success());
    let status = child.wait().unwrap();
    drop(stdin);
    assert_eq!(status.code(), Some(143), "SIGTERM's exit status");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.file_name()).collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}
