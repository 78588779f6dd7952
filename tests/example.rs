//! `examples/enhance_folder.rs`, the library used as an integrator would, run on a tiny folder:
//! two 16-bit frames and one file that is not an image. The frames come out 16-bit at twice
//! the size and equal `ten enhance` on the same inputs, byte for byte; the bad file is reported
//! by name and fails the run (exit 1) without stopping the others. `cargo test` builds the
//! examples before it runs the tests, so the binary is there.

mod common;

use std::path::PathBuf;

use common::cli::{s, stderr, ten};

fn example() -> PathBuf {
    // target/<profile>/deps/example-<hash> -> target/<profile>/examples/enhance_folder
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().and_then(|d| d.parent()).unwrap().join("examples");
    let p = dir.join(format!("enhance_folder{}", std::env::consts::EXE_SUFFIX));
    assert!(p.is_file(), "{} is not built: `cargo test` builds the examples, `cargo test --test example` alone does not (run `cargo build --release --examples` first)", p.display());
    p
}

#[test]
fn enhance_folder_example_enhances_16_bit_frames_and_reports_a_bad_file() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in");
    std::fs::create_dir(&input).unwrap();
    for (i, name) in ["a.png", "b.png"].iter().enumerate() {
        let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(23, 17, |x, y| {
            image::Luma([(9000 + 40 * x + 70 * y + 500 * i as u32) as u16])
        });
        img.save(input.join(name)).unwrap();
    }
    std::fs::write(input.join("c.png"), b"not a png").unwrap();
    let out = d.path().join("out");
    let o = std::process::Command::new(example()).arg(&input).arg(&out).arg("2").env("TEN_TUNE", "off").output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "one bad file fails the run: {err}");
    assert!(err.contains("c.png") && err.contains("2 done, 1 failed"), "{err}");
    let cli = d.path().join("cli");
    std::fs::create_dir(&cli).unwrap();
    for name in ["a.png", "b.png"] {
        let got = image::open(out.join(name)).unwrap();
        assert_eq!((got.width(), got.height()), (46, 34), "{name}");
        assert!(matches!(got, image::DynamicImage::ImageLuma16(_)), "{name} comes back 16-bit");
        let want = cli.join(name);
        let c = ten(&["enhance", s(&input.join(name)), "-o", s(&want), "--scale", "2", "--quiet"]);
        assert!(c.status.success(), "{}", stderr(&c));
        assert_eq!(std::fs::read(out.join(name)).unwrap(), std::fs::read(&want).unwrap(), "{name}: example and `ten enhance` differ");
    }
    assert!(!out.join("c.png").exists(), "no output for the bad file");
}
