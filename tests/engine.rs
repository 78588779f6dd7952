//! The engine's own contracts (src/engine/mod.rs): a recording that fails is never submitted;
//! only a lost device is sticky (one stray validation error does not poison the engine, and an
//! out-of-range write is its own call's error); and its locks, taken by readers, recordings and
//! tuning on several threads at once, never wait in a circle.
//!
//! Each test builds an engine of its own: the errors provoked here must not reach other tests.

mod common;

use ten::engine::{Choice, Engine, ShapeKey, Tuned};
use ten::network::{enhance, GpuNet, Workspace};
use ten::{Plane, Weights};

fn engine() -> Engine {
    Engine::new(&Default::default(), ten::kernels::all()).expect("GPU tests need an adapter (CI installs lavapipe)")
}

#[test]
fn a_failed_recording_is_not_submitted() {
    let e = engine();
    let src = e.upload("src", &[1.0, 2.0, 3.0, 4.0]).unwrap();
    let dst = e.upload("dst", &[9.0; 4]).unwrap();
    let r: ten::Result<()> = e.run("failing", |rec| {
        rec.copy(&src, 0, &dst, 0, 16);
        Err(ten::Error::Internal("simulated failure after recording a copy".into()))
    });
    assert!(r.unwrap_err().to_string().contains("simulated failure"));
    assert_eq!(e.read(&dst, 0, 4).unwrap(), vec![9.0; 4], "the failed recording's copy ran: it was submitted");
    // The next recording runs, and its params arena is not confused by the discarded one.
    e.run("copy", |rec| {
        rec.copy(&src, 0, &dst, 0, 16);
        Ok(())
    })
    .unwrap();
    assert_eq!(e.read(&dst, 0, 4).unwrap(), vec![1.0, 2.0, 3.0, 4.0]);
}

/// A frame through a he-init x2 network on `e`.
fn enhance_once(e: &Engine) -> ten::Result<Plane> {
    let net = GpuNet::new(e, &Weights::he_init(2, 3))?;
    let ws = Workspace::new(e, 64)?;
    let lr = Plane::new(13, 9, (0..13 * 9).map(|i| (i % 13) as f32 / 13.0).collect());
    enhance(e, &net, &ws, &lr)
}

#[test]
fn one_validation_error_does_not_poison_the_engine() {
    let e = engine();
    let before = enhance_once(&e).unwrap();
    // A validation error outside any of the engine's scopes: a buffer that may not be both
    // mapped for reading and used as storage, made through the raw device.
    let _bad = e.device().create_buffer(&wgpu::BufferDescriptor {
        label: Some("invalid on purpose"),
        size: 64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let after = enhance_once(&e).expect("a correct enhance after a stray validation error");
    assert_eq!(after, before, "the same frame after the error");
    let stray = e.take_uncaptured();
    assert_eq!(stray.len(), 1, "the stray error is kept for the caller: {stray:?}");
    assert!(e.take_uncaptured().is_empty(), "taken once");
    // An out-of-range write is its own call's error, and the next call works.
    let small = e.storage("small", 16).unwrap();
    let err = e.write(&small, 0, &[0.0; 64]).unwrap_err();
    assert!(matches!(err, ten::Error::Gpu { .. }), "{err}");
    assert!(e.take_uncaptured().is_empty(), "the write's error was captured by its own scope");
    e.write(&small, 0, &[5.0; 4]).unwrap();
    assert_eq!(e.read(&small, 0, 4).unwrap(), vec![5.0; 4]);
    assert_eq!(enhance_once(&e).unwrap(), before);
}

/// Read-backs, recordings that ask for tuned picks, and tuning replacing the picks, on four
/// threads for a while: every one finishes (the engine's lock order, src/engine/mod.rs).
#[test]
fn readers_recordings_and_tuning_never_deadlock() {
    let e: &'static Engine = Box::leak(Box::new(engine()));
    let done = common::within(120, "readers, recordings and set_choices side by side", move || {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let buf = e.upload("probe", &[1.0; 64]).unwrap();
        let net = GpuNet::new(e, &Weights::he_init(2, 5)).unwrap().with_conv(ten::ConvChoice::Direct);
        let lr = Plane::new(11, 7, vec![0.5; 77]);
        std::thread::scope(|s| {
            let st = stop.clone();
            let writer = s.spawn(move || {
                let mut n = 0u64;
                while !st.load(std::sync::atomic::Ordering::SeqCst) {
                    let pick = if n.is_multiple_of(2) { "direct" } else { "no-such-variant" };
                    e.set_choices(vec![Choice {
                        kernel: Tuned::Conv,
                        shape: ShapeKey { n: 1, cin: 64, cout: 32, k: 5 },
                        size: 1 << 20,
                        pick: pick.into(),
                    }]);
                    n += 1;
                    std::thread::yield_now();
                }
                n
            });
            let reader = s.spawn(|| (0..200).map(|_| e.read(&buf, 0, 64).unwrap().len()).sum::<usize>());
            let (net, lr) = (&net, &lr);
            let frames: Vec<_> = (0..2)
                .map(|_| {
                    s.spawn(move || {
                        let ws = Workspace::new(e, 48).unwrap();
                        (0..10).map(|_| enhance(e, net, &ws, lr).unwrap().w).sum::<usize>()
                    })
                })
                .collect();
            let sum: usize = frames.into_iter().map(|h| h.join().unwrap()).sum();
            let read = reader.join().unwrap();
            stop.store(true, std::sync::atomic::Ordering::SeqCst);
            let writes = writer.join().unwrap();
            (sum, read, writes)
        })
    });
    assert_eq!(done.0, 2 * 10 * 22);
    assert_eq!(done.1, 200 * 64);
    assert!(done.2 > 0);
}
