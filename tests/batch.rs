//! The batch pipeline (`ten::batch`): load, compute and save on three threads give the same files
//! as doing each image alone, outcomes come back in input order, a bad file fails alone, and a
//! rerun with skip_existing does nothing.

mod common;

use std::path::{Path, PathBuf};

use ten::batch::{self, Job, Options, Status};
use ten::imageio::{self, LoadLimits, Range};
use ten::network::{enhance, GpuNet, Workspace};
use ten::Weights;

fn write_inputs(dir: &Path) -> Vec<PathBuf> {
    let g = image::GrayImage::from_fn(41, 29, |x, y| image::Luma([((x * 7 + y * 3) % 256) as u8]));
    let rgb = image::RgbImage::from_fn(17, 13, |x, y| image::Rgb([(x * 15) as u8, (y * 19) as u8, ((x + y) * 5) as u8]));
    let g16 = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(23, 31, |x, y| image::Luma([(20000 + x * 40 + y * 90) as u16]));
    let files = [dir.join("a.png"), dir.join("b.png"), dir.join("c.png"), dir.join("d.tif"), dir.join("e.png")];
    g.save(&files[0]).unwrap();
    std::fs::write(&files[1], "not an image").unwrap();
    rgb.save(&files[2]).unwrap();
    g16.save(&files[3]).unwrap();
    image::GrayImage::from_fn(9, 70, |x, y| image::Luma([(x * y % 256) as u8])).save(&files[4]).unwrap();
    files.to_vec()
}

fn opts(depth: usize, skip_existing: bool) -> Options {
    Options {
        limits: LoadLimits::default(),
        range: Range::Auto,
        overwrite: false,
        skip_existing,
        compare: false,
        colormap: None,
        depth,
        loaders: 1,
        savers: 1,
        png: Default::default(),
    }
}

#[test]
fn batch_pipeline_equals_one_image_at_a_time_and_keeps_order() {
    let e = common::engine();
    let weights = Weights::he_init(2, 11);
    let net = GpuNet::new(e, &weights).unwrap();
    // A small workspace so the 41x29 and 9x70 frames are tiled too.
    let ws = Workspace::new(e, 32).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let inputs = write_inputs(dir.path());
    // Several loaders and savers (round-robin) must keep the order and the bytes too.
    for (depth, nl, ns) in [(1, 1, 1), (3, 1, 1), (1, 3, 2), (2, 2, 3)] {
        let o_run = Options { loaders: nl, savers: ns, ..opts(depth, false) };
        let o_skip = Options { loaders: nl, savers: ns, ..opts(depth, true) };
        let depth = format!("{depth} jobs {nl}:{ns}");
        let out = dir.path().join(format!("out{}", depth.replace([' ', ':'], "_")));
        std::fs::create_dir(&out).unwrap();
        let jobs: Vec<Job> = inputs.iter().map(|f| Job { input: f.clone(), output: out.join(f.file_name().unwrap()) }).collect();
        let mut seen = Vec::new();
        let stats = batch::run(
            |p| enhance(e, &net, &ws, p),
            &jobs,
            &o_run,
            |o| {
                seen.push((o.index, matches!(o.status, Status::Done { .. }), format!("{:?}", o.status)));
            },
        )
        .unwrap();
        let order: Vec<usize> = seen.iter().map(|s| s.0).collect();
        assert_eq!(order, vec![0, 1, 2, 3, 4], "depth {depth}: outcomes out of order");
        let ok: Vec<bool> = seen.iter().map(|s| s.1).collect();
        assert_eq!(ok, vec![true, false, true, true, true], "depth {depth}: {seen:?}");
        assert!(seen[1].2.contains("b.png"), "the failure names the file: {}", seen[1].2);
        assert_eq!((stats.done, stats.failed, stats.skipped), (4, 1, 0));
        assert!(stats.compute > std::time::Duration::ZERO && stats.compute <= stats.wall);
        let idle = stats.gpu_idle_share();
        assert!((0.0..=1.0).contains(&idle), "idle share {idle}");
        assert!(!out.join("b.png").exists(), "no output for the bad file");
        // Each output is byte-identical to enhancing that image alone.
        for (i, f) in inputs.iter().enumerate() {
            if i == 1 {
                continue;
            }
            let frame = imageio::load(f, LoadLimits::default(), Range::Auto).unwrap();
            let luma = enhance(e, &net, &ws, &frame.luma).unwrap();
            let alone = dir.path().join(format!("alone{}_{}", depth.replace([' ', ':'], "_"), f.file_name().unwrap().to_string_lossy()));
            imageio::save(&alone, &imageio::assemble(&frame, luma), false, Default::default()).unwrap();
            let (a, b) = (std::fs::read(&alone).unwrap(), std::fs::read(&jobs[i].output).unwrap());
            assert!(a == b, "depth {depth}: {} differs from the one-image result", jobs[i].output.display());
        }
        // Rerun with skip_existing: every written file is skipped, the bad one fails again.
        let mut statuses = Vec::new();
        let again = batch::run(
            |p| enhance(e, &net, &ws, p),
            &jobs,
            &o_skip,
            |o| {
                statuses.push(matches!(o.status, Status::Skipped));
            },
        )
        .unwrap();
        assert_eq!(statuses, vec![true, false, true, true, true]);
        assert_eq!((again.done, again.failed, again.skipped), (0, 1, 4));
    }
}

#[test]
fn batch_compute_failure_fails_that_image_only() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = write_inputs(dir.path());
    let jobs: Vec<Job> = inputs
        .iter()
        .map(|f| Job { input: f.clone(), output: dir.path().join(format!("x_{}", f.file_name().unwrap().to_string_lossy())) })
        .collect();
    // A compute stage that fails on the third decoded frame (the 16-bit one), as a GPU fault would.
    let mut n = 0;
    let mut failed = Vec::new();
    let stats = batch::run(
        |p| {
            n += 1;
            if n == 3 {
                Err(ten::Error::Gpu { what: "conv2d".into(), message: "simulated device fault".into() })
            } else {
                Ok(p.upscale(2))
            }
        },
        &jobs,
        &opts(2, false),
        |o| {
            if let Status::Failed(e) = &o.status {
                failed.push((o.index, e.to_string()));
            }
        },
    )
    .unwrap();
    assert_eq!((stats.done, stats.failed), (3, 2));
    assert_eq!(failed.iter().map(|f| f.0).collect::<Vec<_>>(), vec![1, 3]);
    assert!(failed[1].1.contains("simulated device fault"), "{failed:?}");
    assert!(!jobs[3].output.exists(), "no image written for the failed dispatch");
    assert!(jobs[4].output.exists(), "the batch went on after the fault");
}

#[test]
fn default_jobs_and_jobs_parsing() {
    assert_eq!(batch::default_jobs(1), (1, 1));
    assert_eq!(batch::default_jobs(2), (1, 1));
    assert_eq!(batch::default_jobs(8), (1, 6));
    assert_eq!(batch::default_jobs(16), (2, 13));
    assert_eq!(batch::parse_jobs("2:4"), Ok((2, 4)));
    for bad in ["0:1", "1:0", "2", "65:1", "a:b", ""] {
        assert!(batch::parse_jobs(bad).is_err(), "{bad:?}");
    }
}

/// One device's compute stage, as `batch::run_on` takes it.
type Enhancer = Box<dyn FnMut(&ten::Plane) -> ten::Result<ten::Plane> + Send>;

#[test]
fn several_devices_keep_the_order_and_a_failing_one_fails_its_frames_only() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = write_inputs(dir.path());
    let inputs: Vec<PathBuf> = (0..4).flat_map(|_| inputs.clone()).collect();
    let run = |name: &str, healthy: bool| {
        let out = dir.path().join(name);
        std::fs::create_dir(&out).unwrap();
        let jobs: Vec<Job> =
            inputs.iter().enumerate().map(|(i, f)| Job { input: f.clone(), output: out.join(format!("{i:02}.png")) }).collect();
        let mut order = Vec::new();
        // Device 0 upscales; device 1 upscales too, or fails every frame it takes (a lost GPU).
        // Each takes 30 ms a frame, far longer than a load, so that while one works the other
        // takes the next frame: both are used (asserted below), as real GPUs would be.
        let fault = || ten::Error::Gpu { what: "conv2d".into(), message: "simulated device fault".into() };
        let slow = || std::thread::sleep(std::time::Duration::from_millis(30));
        let enhancers: Vec<Enhancer> = vec![
            Box::new(move |p: &ten::Plane| {
                slow();
                Ok(p.upscale(2))
            }),
            Box::new(move |p: &ten::Plane| {
                slow();
                if healthy {
                    Ok(p.upscale(2))
                } else {
                    Err(fault())
                }
            }),
        ];
        let stats = batch::run_on(enhancers, &jobs, &Options { loaders: 2, savers: 2, ..opts(2, false) }, |o| {
            order.push((o.index, matches!(o.status, Status::Done { .. })));
            if let Status::Done { device, model, .. } = o.status {
                assert!(device < 2 && (healthy || device == 0), "frame {} done on device {device} (healthy: {healthy})", o.index);
                assert_eq!(model, None, "enhancers returning a plane report no model");
            }
        })
        .unwrap();
        (jobs, order, stats)
    };
    let (jobs, order, stats) = run("two", true);
    assert_eq!(order.iter().map(|o| o.0).collect::<Vec<_>>(), (0..jobs.len()).collect::<Vec<_>>(), "outcomes in input order");
    assert_eq!((stats.done, stats.failed), (16, 4), "the 4 copies of the bad file fail, the rest are done");
    assert_eq!(stats.devices.len(), 2);
    assert_eq!(stats.devices.iter().map(|d| d.frames).sum::<usize>(), 16);
    assert!(stats.devices.iter().all(|d| d.frames > 0), "both devices computed frames: {:?}", stats.devices);
    let (fjobs, forder, fstats) = run("one_faulty", false);
    assert_eq!(forder.iter().map(|o| o.0).collect::<Vec<_>>(), (0..fjobs.len()).collect::<Vec<_>>());
    assert_eq!(fstats.done + fstats.failed, 20);
    // The faulty device took frames and failed them: more fail than the 4 bad files.
    assert!(fstats.failed > 4, "the faulty device never took a frame: {} failed", fstats.failed);
    assert_eq!(fstats.done, fstats.devices[0].frames, "only device 0's frames are done");
    assert_eq!(fstats.devices[1].frames, 0);
    for ((j, o), (fj, fo)) in jobs.iter().zip(&order).zip(fjobs.iter().zip(&forder)) {
        if fo.1 {
            assert!(o.1);
            assert_eq!(std::fs::read(&j.output).unwrap(), std::fs::read(&fj.output).unwrap(), "{}", fj.output.display());
        } else {
            assert!(!fj.output.exists(), "a failed frame leaves no file: {}", fj.output.display());
        }
    }
}

/// Panics in each stage the caller can reach (the enhancer, on device 0 or 1, and the reporter)
/// end the batch with an error naming the stage, quickly; the outputs written before it are
/// whole, and no temporary file is left.
#[test]
fn a_panicking_stage_ends_the_batch_with_an_error_instead_of_hanging() {
    for (case, loaders, savers) in [("enhancer", 1, 1), ("enhancer", 2, 3), ("second device", 2, 2), ("reporter", 1, 2)] {
        let dir = tempfile::tempdir().unwrap();
        let names: Vec<String> = (0..12).map(|i| format!("f{i:02}.png")).collect();
        let src = common::cli::gray_pngs(dir.path(), "in", &names.iter().map(|n| (n.as_str(), 19, 11)).collect::<Vec<_>>());
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        let jobs: Vec<Job> = names.iter().map(|n| Job { input: src.join(n), output: out.join(n) }).collect();
        let o = Options { loaders, savers, ..opts(2, false) };
        let t0 = std::time::Instant::now();
        let r = common::within(20, case, move || {
            let mut n = 0;
            let bomb = move |p: &ten::Plane| -> ten::Result<ten::Plane> {
                n += 1;
                if case == "enhancer" && n == 4 {
                    panic!("simulated bug in the enhancer");
                }
                Ok(p.upscale(2))
            };
            let r = match case {
                "second device" => {
                    let enhancers: Vec<Enhancer> = vec![
                        Box::new(|p: &ten::Plane| {
                            std::thread::sleep(std::time::Duration::from_millis(20));
                            Ok(p.upscale(2))
                        }),
                        Box::new(|_: &ten::Plane| -> ten::Result<ten::Plane> { panic!("simulated bug on device 1") }),
                    ];
                    batch::run_on(enhancers, &jobs, &o, |_| {})
                }
                "reporter" => {
                    let mut seen = 0;
                    batch::run(bomb, &jobs, &o, move |_| {
                        seen += 1;
                        assert!(seen < 3, "simulated bug in the reporter");
                    })
                }
                _ => batch::run(bomb, &jobs, &o, |_| {}),
            };
            (r.map(|s| s.done).map_err(|e| e.to_string()), jobs)
        });
        let (r, jobs) = r;
        let secs = t0.elapsed().as_secs_f64();
        let e = r.expect_err(&format!("{case} ({loaders}:{savers}): a panicking stage must fail the batch"));
        assert!(e.contains("panicked") && e.contains("simulated bug"), "{case}: the error names the panic: {e}");
        assert!(secs < 5.0, "{case}: the batch took {secs:.1} s to stop");
        // Whatever was written is a whole image of the right size; no temporary file is left.
        let mut written = 0;
        for j in &jobs {
            if j.output.exists() {
                let img = image::open(&j.output).unwrap_or_else(|e| panic!("{case}: {} is not whole: {e}", j.output.display()));
                assert_eq!((img.width(), img.height()), (38, 22), "{case}: {}", j.output.display());
                written += 1;
            }
        }
        assert!(written < jobs.len(), "{case}: the batch stopped early ({written} written)");
        let left: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect();
        assert!(left.is_empty(), "{case}: temporary files left: {left:?}");
    }
}
