//! The shipped models (compiled into the binary) load, carry their provenance, and beat bicubic
//! on an image none of them was trained or selected on (tests/data/camera_256.png, from the
//! test-natural set), on the GPU and on the CPU reference.

mod common;

use ten::degrade::{degrade, Degrade};
use ten::metrics::psnr;
use ten::network::{enhance, enhance_cpu, GpuNet, Workspace};
use ten::Weights;

/// Stated margin: every shipped model beats bicubic by at least this on the test image.
const MARGIN_DB: f64 = 0.5;

fn camera() -> ten::Plane {
    let f = ten::imageio::load(
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/camera_256.png")),
        Default::default(),
        ten::imageio::Range::Full,
    )
    .unwrap();
    f.luma
}

#[test]
fn shipped_models_exist_and_carry_provenance() {
    for s in [2u32, 3, 4] {
        let w = Weights::shipped(s).unwrap_or_else(|| panic!("no shipped x{s} model")).unwrap();
        assert_eq!(w.scale, s);
        for k in ["recipe", "command", "data_manifest", "commit", "step", "val_psnr_bicubic", "val_psnr_model"] {
            assert!(w.meta.contains_key(k), "x{s}: metadata lacks {k}");
        }
    }
}

#[test]
fn shipped_models_beat_bicubic_on_gpu_and_cpu() {
    let hr = camera();
    for s in [2u32, 3, 4] {
        let (gt, low) = degrade(&hr, s as usize, Degrade::Bicubic);
        let pb = psnr(&low.upscale(s as usize), &gt, s as usize);
        let w = Weights::shipped(s).unwrap().unwrap();
        let e = common::engine();
        let net = GpuNet::new(e, &w).unwrap();
        let ws = Workspace::new(e, 300, s as usize).unwrap();
        let outs = [("GPU", enhance(e, &net, &ws, &low).unwrap()), ("CPU reference", enhance_cpu(&w, &low))];
        for (dev, out) in outs {
            let pt = psnr(&out, &gt, s as usize);
            eprintln!("x{s} {dev}: bicubic {pb:.2} dB, TEN {pt:.2} dB");
            assert!(pt - pb >= MARGIN_DB, "x{s} on {dev}: TEN {pt:.2} dB vs bicubic {pb:.2} dB, less than +{MARGIN_DB} dB");
        }
    }
}
