//! `ten enhance` as a user runs it: single files, 16-bit, colour, directories, shards, pipes,
//! CPU vs GPU, bad inputs with one-line errors and no output.

mod common;

use std::path::Path;

use common::cli::*;

#[test]
fn enhance_turns_320x256_gray_into_640x512() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("in.png");
    gray_png(&input, 320, 256);
    let out = d.path().join("out.png");
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--scale", "2", "--weights", s(&w)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (640, 512));
    assert!(matches!(img, image::DynamicImage::ImageLuma8(_)));
}

#[test]
fn sixteen_bit_stays_sixteen_bit_and_colour_stays_colour() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 3);
    let g16 = d.path().join("g16.png");
    image::ImageBuffer::<image::Luma<u16>, _>::from_fn(21, 13, |x, y| image::Luma([7000 + (x * 31 + y * 17) as u16])).save(&g16).unwrap();
    let rgb = d.path().join("rgb.jpg");
    image::RgbImage::from_fn(17, 9, |x, y| image::Rgb([(x * 9) as u8, (y * 20) as u8, 128])).save(&rgb).unwrap();
    let outdir = d.path().join("out");
    let o = ten(&["enhance", s(&g16), s(&rgb), "-o", s(&outdir), "--scale", "3", "--weights", s(&w)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let a = image::open(outdir.join("g16.png")).unwrap();
    assert!(matches!(a, image::DynamicImage::ImageLuma16(_)), "16-bit gray in, {:?} out", a.color());
    assert_eq!((a.width(), a.height()), (63, 39));
    let b = image::open(outdir.join("rgb.jpg")).unwrap();
    assert_eq!((b.width(), b.height(), b.color().has_color()), (51, 27, true));
}

#[test]
fn every_png_level_writes_the_same_pixels_and_best_is_no_larger_than_fast() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in16.png");
    // A noisy 16-bit ramp: compresses differently at each level, unlike a flat frame.
    image::ImageBuffer::<image::Luma<u16>, _>::from_fn(40, 30, |x, y| {
        image::Luma([9000 + (x * 37 + y * 11) as u16 + ((x * 7919 + y * 104_729) % 97) as u16])
    })
    .save(&input)
    .unwrap();
    let mut outs = Vec::new();
    for level in ["fast", "balanced", "best"] {
        let out = d.path().join(format!("{level}.png"));
        let o = ten(&["enhance", s(&input), "-o", s(&out), "--method", "bicubic", "--png", level]);
        assert!(o.status.success(), "--png {level}: {}", stderr(&o));
        let img = image::open(&out).unwrap().into_luma16();
        outs.push((level, std::fs::metadata(&out).unwrap().len(), img));
    }
    for (level, _, img) in &outs[1..] {
        assert!(img == &outs[0].2, "--png {level} decodes to other pixels than --png fast");
    }
    assert!(outs[2].1 <= outs[0].1, "--png best wrote {} bytes, fast {}", outs[2].1, outs[0].1);
}

#[test]
fn cpu_reference_and_gpu_give_the_same_image() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("in.png");
    gray_png(&input, 19, 11);
    let (a, b) = (d.path().join("gpu.png"), d.path().join("cpu.png"));
    for (out, dev) in [(&a, "gpu"), (&b, "cpu")] {
        let o = ten(&["enhance", s(&input), "-o", s(out), "--weights", s(&w), "--device", dev]);
        assert!(o.status.success(), "{dev}: {}", stderr(&o));
    }
    let (ia, ib) = (image::open(&a).unwrap().to_luma8(), image::open(&b).unwrap().to_luma8());
    // Float differences of ~1e-5 may flip an 8-bit rounding: at most 1 level.
    let worst = ia.pixels().zip(ib.pixels()).map(|(p, q)| (p.0[0] as i32 - q.0[0] as i32).abs()).max().unwrap();
    assert!(worst <= 1, "GPU and CPU outputs differ by {worst} levels");
}

#[test]
fn missing_or_mismatched_weights_are_clear_errors_without_output() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in.png");
    gray_png(&input, 8, 8);
    let out = d.path().join("out.png");
    // Every factor has a default (x5: the x4 model, then bicubic); a model for noisy frames
    // ends at x4.
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--scale", "5", "--model", "noisy"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no model for noisy frames is shipped for x5"), "{}", stderr(&o));
    let w3 = weights(d.path(), 3);
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--scale", "2", "--weights", s(&w3)]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("model is for x3, but --scale is 2"), "{}", stderr(&o));
    let junk = d.path().join("junk.safetensors");
    std::fs::write(&junk, b"definitely not weights").unwrap();
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&junk)]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("junk.safetensors"), "{}", stderr(&o));
    assert!(!out.exists(), "an output was written despite the error");
}

#[test]
fn a_batch_goes_on_past_bad_files_and_reports_them() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let indir = gray_pngs(d.path(), "in", &[("a.png", 12, 10)]);
    std::fs::write(indir.join("b.png"), b"this is text, not a PNG").unwrap();
    std::fs::write(indir.join("c.png"), b"").unwrap();
    gray_png(&indir.join("d.png"), 9, 9);
    let outdir = d.path().join("out");
    let o = ten(&["enhance", s(&indir), "-o", s(&outdir), "--weights", s(&w)]);
    assert!(!o.status.success(), "a failed file must fail the run");
    let e = stderr(&o);
    assert!(e.contains("summary: 2 done, 2 failed"), "{e}");
    assert!(e.contains("b.png") && e.contains("c.png"), "{e}");
    assert!(outdir.join("a.png").exists() && outdir.join("d.png").exists());
    assert!(!outdir.join("b.png").exists() && !outdir.join("c.png").exists());
    let leftovers: Vec<_> = std::fs::read_dir(&outdir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".ten-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left behind");
}

#[test]
fn existing_outputs_are_kept_unless_overwrite() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("in.png");
    gray_png(&input, 8, 6);
    let out = d.path().join("out.png");
    std::fs::write(&out, b"precious").unwrap();
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&w)]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--overwrite"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&w), "--overwrite"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(image::open(&out).unwrap().width(), 16);
}

#[test]
fn output_in_a_missing_directory_fails_cleanly() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("in.png");
    gray_png(&input, 8, 6);
    let out = d.path().join("nope").join("out.png");
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&w)]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
}

#[test]
fn output_in_a_read_only_directory_fails_cleanly_and_the_batch_goes_on() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("in.png");
    gray_png(&input, 8, 6);
    let ro = d.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    let before: Vec<_> = std::fs::read_dir(&ro).unwrap().collect();
    {
        let _guard = ReadOnly::new(&ro);
        let out = ro.join("out.png");
        let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&w)]);
        assert!(!o.status.success());
        let err = stderr(&o);
        let why = err.to_lowercase();
        assert!(err.contains(s(&out)) && (why.contains("not permitted") || why.contains("permission denied")), "{err}");
        assert_eq!(err.trim().lines().count(), 2, "one line of device info, one error line: {err}");
        // A directory batch into it: every file fails, reported, non-zero exit.
        let srcs = dir_of_images(d.path(), 2);
        let o = ten(&["enhance", s(&srcs), "-o", s(&ro), "--weights", s(&w)]);
        assert!(!o.status.success());
        assert!(stderr(&o).contains("summary: 0 done, 2 failed"), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read_dir(&ro).unwrap().count(), before.len(), "nothing (not even a temp file) was left in the directory");
}

#[test]
fn a_memory_budget_too_small_for_one_tile_is_an_error_not_a_crawl() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("in.png");
    gray_png(&input, 50, 40);
    let out = d.path().join("out.png");
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&w), "--memory-budget", "1"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("memory budget of 1 MiB cannot hold a 47x47-pixel tile") && stderr(&o).contains("needs 2 MiB"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    // The smallest budget that holds one tile works, tiled, and gives the untiled bytes.
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&w), "--memory-budget", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let whole = d.path().join("whole.png");
    assert!(ten(&["enhance", s(&input), "-o", s(&whole), "--weights", s(&w)]).status.success());
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&whole).unwrap());
}

#[test]
fn no_adapter_names_the_fix_and_auto_falls_back_to_cpu() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("in.png");
    gray_png(&input, 6, 5);
    let out = d.path().join("out.png");
    let run = |dev: &str| {
        common::cli::bin()
            .env("VK_ICD_FILENAMES", "/nonexistent.json")
            .args(["enhance", s(&input), "-o", s(&out), "--weights", s(&w), "--device", dev])
            .output()
            .unwrap()
    };
    let o = run("gpu");
    assert!(!o.status.success());
    assert!(stderr(&o).contains("apt-get install mesa-vulkan-drivers") && stderr(&o).contains("--device cpu"), "{}", stderr(&o));
    assert!(!out.exists());
    let o = run("auto");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("using the CPU reference"), "{}", stderr(&o));
    assert_eq!(image::open(&out).unwrap().width(), 12);
}

#[test]
fn shards_partition_the_inputs_and_skip_existing_resumes() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let indir = dir_of_images(d.path(), 7);
    let outdir = d.path().join("out");
    let mut seen = Vec::new();
    for i in 0..3 {
        let o = ten(&["enhance", s(&indir), "-o", s(&outdir), "--weights", s(&w), "--shard", &format!("{i}/3"), "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for f in v["files"].as_array().unwrap() {
            assert_eq!(f["status"], "ok");
            seen.push(f["input"].as_str().unwrap().to_string());
        }
        assert_eq!(v["summary"]["done"].as_u64().unwrap() as usize, v["files"].as_array().unwrap().len());
    }
    seen.sort();
    let mut all: Vec<String> = (0..7).map(|i| s(&indir.join(format!("f{i:02}.png"))).to_string()).collect();
    all.sort();
    assert_eq!(seen, all, "the 3 shards must cover every input exactly once");
    // A re-run with one output missing does only that one.
    std::fs::remove_file(outdir.join("f03.png")).unwrap();
    let o = ten(&["enhance", s(&indir), "-o", s(&outdir), "--weights", s(&w), "--skip-existing", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((v["summary"]["done"].as_u64(), v["summary"]["skipped"].as_u64()), (Some(1), Some(6)));
    assert!(outdir.join("f03.png").exists());
    let o = ten(&["enhance", s(&indir), "-o", s(&outdir), "--weights", s(&w), "--shard", "3/3"]);
    assert!(!o.status.success() && stderr(&o).contains("INDEX/COUNT"), "{}", stderr(&o));
}

#[test]
fn stdin_to_stdout_in_a_pipe() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("in.png");
    gray_png(&input, 10, 7);
    let mut child = common::cli::bin()
        .args(["enhance", "-", "-o", "-", "--weights", s(&w)])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::io::Write::write_all(child.stdin.as_mut().unwrap(), &std::fs::read(&input).unwrap()).unwrap();
    drop(child.stdin.take());
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::load_from_memory(&o.stdout).unwrap();
    assert_eq!((img.width(), img.height()), (20, 14));
}

#[test]
fn same_input_same_weights_same_bytes() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("in.png");
    gray_png(&input, 33, 21);
    let (a, b) = (d.path().join("a.png"), d.path().join("b.png"));
    for out in [&a, &b] {
        let o = ten(&["enhance", s(&input), "-o", s(out), "--weights", s(&w)]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(), "two runs gave different bytes");
}

#[test]
fn compare_and_colormap_pictures_have_the_right_size() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("in.png");
    gray_png(&input, 40, 30);
    let out = d.path().join("out.png");
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&w), "--compare", "--colormap", "ironbow"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c = image::open(d.path().join("out.compare.png")).unwrap();
    assert_eq!((c.width(), c.height()), (2 * 80 + 2, 60));
    let m = image::open(d.path().join("out.ironbow.png")).unwrap();
    assert_eq!((m.width(), m.height(), m.color().has_color()), (80, 60, true));
    assert!(matches!(image::open(&out).unwrap(), image::DynamicImage::ImageLuma8(_)), "the gray result stays the primary output");
}

#[test]
fn rgba_keeps_its_alpha_upscaled() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("rgba.png");
    let src = image::RgbaImage::from_fn(10, 8, |x, y| image::Rgba([(x * 25) as u8, (y * 30) as u8, 90, (x * 28) as u8]));
    src.save(&input).unwrap();
    let out = d.path().join("out.png");
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&w)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&out).unwrap();
    let rgba = match img {
        image::DynamicImage::ImageRgba8(b) => b,
        other => panic!("RGBA in, {:?} out", other.color()),
    };
    assert_eq!(rgba.dimensions(), (20, 16));
    // Alpha is the bicubic upscale of the input's alpha (a ramp in x): compare with cpu::bicubic.
    let a: Vec<f32> = src.pixels().map(|p| p.0[3] as f32 / 255.0).collect();
    let up = ten::cpu::bicubic(&a, 1, 10, 8, 2);
    for (i, p) in rgba.pixels().enumerate() {
        let e = (up[i].clamp(0.0, 1.0) * 255.0).round() as i32;
        assert!((p.0[3] as i32 - e).abs() <= 1, "alpha at {i}: expected {e}, got {}", p.0[3]);
    }
}

#[test]
fn tiny_huge_palette_and_16_bit_rgb_inputs() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let run = |input: &Path, out: &Path, extra: &[&str]| {
        let mut args = vec!["enhance", s(input), "-o", s(out), "--weights", s(&w)];
        args.extend_from_slice(extra);
        ten(&args)
    };
    // 1x1 and 2x2: enhanced like any other image.
    for n in [1u32, 2] {
        let p = d.path().join(format!("t{n}.png"));
        gray_png(&p, n, n);
        let out = d.path().join(format!("t{n}_out.png"));
        let o = run(&p, &out, &[]);
        assert!(o.status.success(), "{n}x{n}: {}", stderr(&o));
        assert_eq!(image::open(&out).unwrap().width(), 2 * n);
    }
    // A header claiming 60000x60000: refused by the pixel limit before any decoding.
    let p = d.path().join("bomb.png");
    gray_png(&p, 8, 8);
    let mut b = std::fs::read(&p).unwrap();
    b[16..20].copy_from_slice(&60000u32.to_be_bytes());
    b[20..24].copy_from_slice(&60000u32.to_be_bytes());
    let crc = crc32(&b[12..29]);
    b[29..33].copy_from_slice(&crc.to_be_bytes());
    std::fs::write(&p, &b).unwrap();
    let out = d.path().join("bomb_out.png");
    let o = run(&p, &out, &[]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("bomb.png") && e.contains("60000x60000") && e.contains("--max-pixels"), "{e}");
    assert!(!out.exists());
    // The limit is configurable.
    let small = d.path().join("small.png");
    gray_png(&small, 30, 30);
    let o = run(&small, &d.path().join("small_out.png"), &["--max-pixels", "100"]);
    assert!(!o.status.success() && stderr(&o).contains("over the limit of 100"), "{}", stderr(&o));
    // Palette PNG: decoded to RGB, enhanced as colour.
    let pal = d.path().join("pal.png");
    {
        let f = std::fs::File::create(&pal).unwrap();
        let mut enc = png::Encoder::new(std::io::BufWriter::new(f), 6, 4);
        enc.set_color(png::ColorType::Indexed);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_palette(vec![0, 0, 0, 255, 0, 0, 0, 255, 0, 255, 255, 255]);
        let mut wr = enc.write_header().unwrap();
        wr.write_image_data(&(0..24).map(|i| (i % 4) as u8).collect::<Vec<_>>()).unwrap();
    }
    let out = d.path().join("pal_out.png");
    let o = run(&pal, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let im = image::open(&out).unwrap();
    assert_eq!((im.width(), im.height(), im.color().has_color()), (12, 8, true));
    // 16-bit RGB stays 16-bit RGB.
    let rgb16 = d.path().join("rgb16.png");
    image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(7, 5, |x, y| image::Rgb([x as u16 * 9000, y as u16 * 12000, 30000]))
        .save(&rgb16)
        .unwrap();
    let out = d.path().join("rgb16_out.png");
    let o = run(&rgb16, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(matches!(image::open(&out).unwrap(), image::DynamicImage::ImageRgb16(_)));
    // Unsupported format.
    let bmp = d.path().join("x.bmp");
    std::fs::write(&bmp, b"BM\x00\x00\x00\x00").unwrap();
    let o = run(&bmp, &d.path().join("x_out.png"), &[]);
    assert!(!o.status.success() && stderr(&o).contains("x.bmp"), "{}", stderr(&o));
}

#[test]
fn subgroup_and_fallback_kernels_enhance_alike() {
    // The shipped x2 model through the default kernels (SG where the adapter has subgroups) and
    // through TEN_NO_SUBGROUPS=1 (C8/C4 and the packed/uniform weight-gradient kernels): the
    // same image within one 8-bit step (f32 sums in another order can round either way). The
    // adapter line says which kernels ran: lavapipe has subgroups, so there the two runs differ.
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("a.png"), d.path().join("b.png"));
    let src = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/camera_256.png");
    let run = |out: &Path, no_sg: &str| {
        let o = common::cli::bin().args(["enhance", src, "-o", s(out), "--scale", "2"]).env("TEN_NO_SUBGROUPS", no_sg).output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    let (ea, eb) = (run(&a, "0"), run(&b, "1"));
    assert!(eb.contains("no subgroup kernels"), "TEN_NO_SUBGROUPS=1 ran subgroup kernels: {eb}");
    if ea.contains("llvmpipe") {
        assert!(ea.contains(", subgroup kernels)"), "lavapipe without its subgroup kernels: {ea}");
    }
    let (ia, ib) = (image::open(&a).unwrap().into_luma8(), image::open(&b).unwrap().into_luma8());
    assert_eq!(ia.dimensions(), (512, 512));
    let worst = ia.pixels().zip(ib.pixels()).map(|(p, q)| (p[0] as i32 - q[0] as i32).abs()).max().unwrap();
    assert!(worst <= 1, "SG and fallback outputs differ by {worst} steps");
    let differing = ia.pixels().zip(ib.pixels()).filter(|(p, q)| p != q).count();
    assert!(differing * 100 < 512 * 512, "{differing} pixels differ");
}

#[test]
fn two_devices_on_one_adapter_give_the_bytes_of_one() {
    let d = tempfile::tempdir().unwrap();
    let indir = dir_of_images(d.path(), 5);
    let w = weights(d.path(), 2);
    let one = d.path().join("one");
    let two = d.path().join("two");
    let a = ten(&["enhance", s(&indir), "-o", s(&one), "--weights", s(&w), "--quiet"]);
    assert!(a.status.success(), "{}", stderr(&a));
    let b = ten(&["enhance", s(&indir), "-o", s(&two), "--weights", s(&w), "--adapter", "0,0", "--json"]);
    assert!(b.status.success(), "{}", stderr(&b));
    let doc: serde_json::Value = serde_json::from_slice(&b.stdout).unwrap();
    let devices = doc["summary"]["devices"].as_array().unwrap();
    assert_eq!(devices.len(), 2);
    assert_eq!(devices.iter().map(|d| d["frames"].as_u64().unwrap()).sum::<u64>(), 5);
    let names: Vec<_> = doc["files"].as_array().unwrap().iter().map(|f| f["input"].as_str().unwrap().to_string()).collect();
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(names, sorted, "--json lists the files in input order");
    for f in std::fs::read_dir(&one).unwrap() {
        let f = f.unwrap().path();
        let other = two.join(f.file_name().unwrap());
        assert_eq!(std::fs::read(&f).unwrap(), std::fs::read(&other).unwrap(), "{}", other.display());
    }
}

/// `--method ten-x8` through the command line: the image of the library's self-ensemble
/// (`ten::dihedral::ensemble` of the CPU reference), not the single pass.
#[test]
fn method_ten_x8_writes_the_self_ensemble() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let input = d.path().join("in.png");
    gray_png(&input, 15, 10);
    let (x8, one) = (d.path().join("x8.png"), d.path().join("one.png"));
    for (out, m) in [(&x8, "ten-x8"), (&one, "ten")] {
        let o = ten(&["enhance", s(&input), "-o", s(out), "--weights", s(&w), "--method", m]);
        assert!(o.status.success(), "--method {m}: {}", stderr(&o));
    }
    let weights = ten::Weights::load(&w).unwrap();
    let lr = ten::imageio::load(&input, Default::default(), ten::imageio::Range::Full).unwrap().luma;
    let expected = ten::dihedral::ensemble::<()>(&lr, |v| Ok(ten::network::enhance_cpu(&weights, v))).unwrap();
    let got = image::open(&x8).unwrap().into_luma8();
    assert_eq!((got.width(), got.height()), (30, 20));
    for (i, (e, g)) in expected.data.iter().zip(got.as_raw()).enumerate() {
        let e = (e.clamp(0.0, 1.0) * 255.0).round();
        assert!((e - f32::from(*g)).abs() <= 1.0, "pixel {i}: expected {e}, wrote {g}");
    }
    let single = image::open(&one).unwrap().into_luma8();
    assert_ne!(got.as_raw(), single.as_raw(), "ten-x8 wrote the single pass's image");
}

/// Any factor or output size: `--scale 2.5` and `8/3` round each side, `--size` is exact (its own
/// x and y factors), `--width` and `--height` keep the aspect; a multi-scale model serves them
/// all, a per-scale model only its own factor (a clear error, nothing written).
#[test]
fn any_factor_or_output_size_gives_the_size_asked_for() {
    let d = tempfile::tempdir().unwrap();
    let multi = d.path().join("multi.safetensors");
    let o = ten(&["init-weights", "--scale", "1.5..4", "--seed", "3", "-o", s(&multi)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let input = d.path().join("in.png");
    gray_png(&input, 30, 20);
    for (i, (flags, want)) in [
        (&["--scale", "2.5"][..], (75u32, 50u32)),
        (&["--scale", "8/3"][..], (80, 53)),
        (&["--size", "97x41"][..], (97, 41)),
        (&["--width", "64"][..], (64, 43)),
        (&["--height", "70"][..], (105, 70)),
    ]
    .into_iter()
    .enumerate()
    {
        let out = d.path().join(format!("out{i}.png"));
        let o = ten(&[&["enhance", s(&input), "-o", s(&out), "--weights", s(&multi), "--device", "cpu"][..], flags].concat());
        assert!(o.status.success(), "{flags:?}: {}", stderr(&o));
        let img = image::open(&out).unwrap();
        assert_eq!((img.width(), img.height()), want, "{flags:?}");
    }
    // A per-scale model at another factor, a size past x8, two geometry flags: refused.
    let w2 = weights(d.path(), 2);
    let out = d.path().join("refused.png");
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&w2), "--scale", "3.5"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("model is for x2, but --scale is 3.5"), "{}", stderr(&o));
    // ... while a factor between 2 and 3 takes it (the shipped models' fallback, net::select).
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&w2), "--scale", "2.5", "--device", "cpu"]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_file(&out).unwrap();
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--weights", s(&multi), "--size", "300x20", "--device", "cpu"]);
    assert!(!o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("30x20 to 300x20"), "{}", stderr(&o));
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--scale", "3", "--width", "90"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists(), "a refused run writes nothing");
}

/// `eval --scale 2,2.5` scores each factor and sums them up; `--json` gives one document per
/// factor.
#[test]
fn eval_reports_a_list_of_factors() {
    let d = tempfile::tempdir().unwrap();
    let data = gray_pngs(d.path(), "data", &[("a.png", 40, 30)]);
    let multi = d.path().join("multi.safetensors");
    assert!(ten(&["init-weights", "--scale", "1.5..4", "-o", s(&multi)]).status.success());
    let o = ten(&["eval", "--data", s(&data), "--scale", "2,2.5", "--weights", s(&multi), "--device", "cpu", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("x2 on") && text.contains("x2.5 on") && text.contains("summary on"), "{text}");
    let o = ten(&["eval", "--data", s(&data), "--scale", "2,2.5", "--weights", s(&multi), "--device", "cpu", "--quiet", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let f = v["factors"].as_array().unwrap();
    assert_eq!((f[0]["scale"].as_u64(), f[1]["scale"].as_f64()), (Some(2), Some(2.5)), "{v}");
}

/// A raw stream with `--size`: the shipped model is chosen by the factor the frame size gives
/// (the stream's frames have no header to read), and every frame comes out at that size.
#[test]
fn a_raw_stream_takes_an_output_size() {
    let d = tempfile::tempdir().unwrap();
    let (raw, out) = (d.path().join("in.raw"), d.path().join("out.raw"));
    std::fs::write(&raw, (0..2 * 8 * 6).map(|i| (i * 5 % 256) as u8).collect::<Vec<u8>>()).unwrap();
    let o = ten(&["enhance", "--raw", "8x6:gray8", s(&raw), "-o", s(&out), "--size", "20x15", "--device", "cpu", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&out).unwrap().len(), 2 * 20 * 15);
}

/// `--method bicubic` by a factor maps pixels by the exact factor, as OpenCV's
/// `resize(src, None, fx=f, fy=f)` does (tests/data/make_bicubic_golden.py wrote its outputs):
/// at 1.5, 2.5, 8/3 and 3.5, wide and tall 8-bit frames, at least 99.9 % of pixels identical
/// and none more than one level apart. (Mapped by the sizes instead, OpenCV's own x8/3 of the
/// 96x62 frame agrees on 63.5 % of pixels.) A factor below 2 needs no model for bicubic.
#[test]
fn bicubic_by_a_factor_matches_opencv_fx() {
    let d = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bicubic_fx");
    for name in ["wide", "tall"] {
        for (f, label) in [("1.5", "1.5"), ("2.5", "2.5"), ("8/3", "8-3"), ("3.5", "3.5")] {
            let out = d.path().join(format!("{name}_{label}.png"));
            let o = ten(&["enhance", s(&data.join(format!("{name}.png"))), "-o", s(&out), "--scale", f, "--method", "bicubic", "-q"]);
            assert!(o.status.success(), "{name} x{f}: {}", stderr(&o));
            let got = image::open(&out).unwrap().into_luma8();
            let want = image::open(data.join(format!("{name}_x{label}.png"))).unwrap().into_luma8();
            assert_eq!(got.dimensions(), want.dimensions(), "{name} x{f}");
            let n = got.len();
            let same = got.iter().zip(want.iter()).filter(|(a, b)| a == b).count();
            let worst = got.iter().zip(want.iter()).map(|(&a, &b)| (a as i32 - b as i32).abs()).max().unwrap();
            assert!(same as f64 >= 0.999 * n as f64 && worst <= 1, "{name} x{f}: {same} of {n} identical, worst {worst} levels");
        }
    }
}

/// The CLI tests' environment is sealed: a variable that changes what ten does never reaches
/// the child from the test's own environment (`tests/common/cli.rs`).
#[test]
fn the_test_binary_environment_is_sealed() {
    let c = bin();
    let removed: Vec<String> = c.get_envs().filter(|(_, v)| v.is_none()).map(|(k, _)| k.to_string_lossy().into_owned()).collect();
    for k in ["TEN_CONV", "TEN_SHADER_DIR", "TEN_NO_SUBGROUPS", "WGPU_ADAPTER_NAME", "WGPU_BACKEND", "JOB_COMPLETION_INDEX"] {
        assert!(removed.iter().any(|r| r == k), "{k} reaches the child: {removed:?}");
    }
    let tune: Vec<_> = c.get_envs().filter(|(k, _)| *k == "TEN_TUNE").collect();
    assert_eq!(tune.len(), 1);
}

/// 16-bit frames by value, against an expectation computed here: the frame's min..max
/// stretched to 0..1, `cpu::bicubic`, and back (`lo + b * (hi - lo)`, clamped, rounded). A frame
/// spanning 10,000 counts must keep more than 256 levels (an 8-bit detour would not), within
/// one count of the expectation; a flat 16-bit frame stays exactly its value.
#[test]
fn sixteen_bit_values_survive_by_value_and_a_flat_frame_stays_flat() {
    let d = tempfile::tempdir().unwrap();
    let (w, h) = (37u32, 23u32);
    let counts: Vec<u16> = (0..w * h).map(|i| 3000 + ((i % w) * 10000 / (w - 1)) as u16 + ((i / w) * 7 % 13) as u16).collect();
    let input = d.path().join("ramp.png");
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, counts.clone()).unwrap().save(&input).unwrap();
    let out = d.path().join("ramp_x2.png");
    let o = ten(&["enhance", s(&input), "-o", s(&out), "--scale", "2", "--method", "bicubic", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let got = image::open(&out).unwrap().into_luma16().into_raw();
    let v: Vec<f32> = counts.iter().map(|&c| c as f32 / 65535.0).collect();
    let (lo, hi) = (v.iter().cloned().fold(f32::INFINITY, f32::min), v.iter().cloned().fold(f32::NEG_INFINITY, f32::max));
    let stretched: Vec<f32> = v.iter().map(|x| (x - lo) / (hi - lo)).collect();
    let b = ten::cpu::bicubic(&stretched, 1, w as usize, h as usize, 2);
    let want: Vec<u16> = b.iter().map(|x| ((lo + x * (hi - lo)).clamp(0.0, 1.0) * 65535.0).round() as u16).collect();
    assert_eq!(got.len(), want.len());
    if let Some(i) = (0..got.len()).find(|&i| (got[i] as i32 - want[i] as i32).abs() > 1) {
        panic!("16-bit x2 bicubic: first mismatch at {i}: expected {}, actual {} (lo {lo}, hi {hi})", want[i], got[i]);
    }
    let levels: std::collections::BTreeSet<u16> = got.iter().cloned().collect();
    assert!(levels.len() > 256, "only {} distinct 16-bit levels in the output", levels.len());
    let flat = d.path().join("flat.png");
    image::ImageBuffer::<image::Luma<u16>, _>::from_pixel(19, 11, image::Luma([5000u16])).save(&flat).unwrap();
    for method in ["bicubic", "ten"] {
        let out = d.path().join(format!("flat_{method}.png"));
        let o = ten(&["enhance", s(&flat), "-o", s(&out), "--scale", "2", "--method", method, "-q"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let px = image::open(&out).unwrap().into_luma16().into_raw();
        assert!(px.iter().all(|&p| p == 5000), "{method}: a flat 5000-count frame came out {:?}..", &px[..4]);
    }
}

/// Colour by value, against OpenCV alone (tests/data/make_colour_golden.py: YCrCb, each plane
/// INTER_CUBIC x2, back to RGB): with `--method bicubic` every channel within one level (98 % of
/// them identical when measured), so a swapped or mis-scaled chroma plane cannot pass.
#[test]
fn colour_recombines_as_opencvs_ycrcb_round_trip() {
    let d = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let out = d.path().join("c.png");
    let o = ten(&["enhance", s(&data.join("colour_in.png")), "-o", s(&out), "--scale", "2", "--method", "bicubic", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let got = image::open(&out).unwrap().into_rgb8();
    let want = image::open(data.join("colour_x2_opencv.png")).unwrap().into_rgb8();
    assert_eq!(got.dimensions(), want.dimensions());
    let n = got.len();
    let same = got.iter().zip(want.iter()).filter(|(a, b)| a == b).count();
    if let Some((i, (a, b))) = got.iter().zip(want.iter()).enumerate().find(|(_, (a, b))| (**a as i32 - **b as i32).abs() > 1) {
        panic!("colour x2: first mismatch at byte {i} (pixel {}, channel {}): expected {b}, actual {a}", i / 3, i % 3);
    }
    assert!(same as f64 >= 0.95 * n as f64, "colour x2: only {same} of {n} channel values identical");
}

/// `--scale 1.5` (once refused: below x2 every model run at the factor loses to bicubic) runs
/// the shipped x2 model and downscales its output: by default within one count of the Lanczos-2
/// downscale of `--scale 2`'s own output, with `--downscale area` of its area downscale (16-bit
/// frames spanning 7000-12760 counts, so that the network's overshoot is kept, not clipped, in
/// all), and `--json` says which model and strategy ran.
#[test]
fn a_factor_below_two_runs_the_x2_model_then_the_downscale() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in.png");
    image::ImageBuffer::<image::Luma<u16>, _>::from_fn(41, 30, |x, y| image::Luma([7000 + ((x * 37 + y * 101) % 97) as u16 * 60]))
        .save(&input)
        .unwrap();
    let x2 = d.path().join("x2.png");
    let o = ten(&["enhance", s(&input), "-o", s(&x2), "--scale", "2", "--model", "clean"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let b = image::open(&x2).unwrap().to_luma16();
    let hr: Vec<f32> = b.as_raw().iter().map(|&v| v as f32).collect();
    for (flag, name) in [(None, "lanczos-2"), (Some("area"), "area")] {
        let x15 = d.path().join(format!("x15-{name}.png"));
        let mut args = vec!["enhance", s(&input), "-o", s(&x15), "--scale", "1.5", "--json", "--model", "clean"];
        args.extend(flag.map(|f| ["--downscale", f]).into_iter().flatten());
        let o = ten(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let want = format!("native x2 + {name}");
        assert_eq!((doc["files"][0]["strategy"].as_str(), doc["summary"]["strategy"].as_str()), (Some(&*want), Some(&*want)), "{doc}");
        let a = image::open(&x15).unwrap().to_luma16();
        assert_eq!((a.width(), a.height(), b.width(), b.height()), (62, 45, 82, 60));
        let expected = match flag {
            None => ten::cpu::lanczos(&hr, (82, 60), (62, 45), ten::kernels::lanczos::LOBES),
            Some(_) => ten::cpu::area(&hr, (82, 60), (62, 45)),
        };
        for (i, (&e, &v)) in expected.iter().zip(a.as_raw()).enumerate() {
            // Each side rounds to whole counts once: half a count each.
            assert!((e - v as f32).abs() <= 1.0 + 1e-2, "pixel {i}: expected {e:.2} ({name} of the x2 output), actual {v}");
        }
    }
    // --model auto: each file also says the noise it measured and the model it went to, which
    // (x2's own for noisy frames too) runs at x2 before the area downscale.
    let o = ten(&["enhance", s(&input), "-o", s(&d.path().join("auto.png")), "--scale", "1.5", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let f = &doc["files"][0];
    let sigma = f["noise_sigma_levels"].as_f64().unwrap_or(-1.0);
    let expected = if sigma >= ten::runner::NOISY_FROM { "noisy" } else { "clean" };
    assert!(sigma >= 0.0, "{doc}");
    assert_eq!((f["model"].as_str().unwrap_or(""), f["strategy"].as_str().unwrap_or("")), (expected, "native x2 + lanczos-2"), "{doc}");
}

/// `--size` over frames of different sizes: the model's factor is chosen by the first frame
/// (40x30 to 76x50: x1.9 and x1.67, so the x2 model, then the Lanczos downscale), and each file's
/// record says how its own size was served (20x12 to 76x50 is past x2 on both sides: x2, then
/// bicubic); the summary keeps the run's rule.
#[test]
fn each_file_reports_how_its_own_size_was_served() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("in");
    std::fs::create_dir(&dir).unwrap();
    gray_png(&dir.join("a.png"), 40, 30);
    gray_png(&dir.join("b.png"), 20, 12);
    let out = d.path().join("out");
    let o = ten(&["enhance", s(&dir), "-o", s(&out), "--size", "76x50", "--json", "--model", "clean"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let files = doc["files"].as_array().unwrap();
    let by: Vec<(&str, &str)> = files.iter().map(|f| (f["input"].as_str().unwrap_or(""), f["strategy"].as_str().unwrap_or(""))).collect();
    assert_eq!(by.len(), 2, "{doc}");
    assert!(by[0].0.ends_with("a.png") && by[1].0.ends_with("b.png"), "{doc}");
    assert_eq!((by[0].1, by[1].1), ("native x2 + lanczos-2", "native x2 + bicubic"), "{doc}");
    assert_eq!(doc["summary"]["strategy"], "native x2 + lanczos-2", "{doc}");
    assert!(doc["summary"]["noisy_strategy"].is_null(), "--model clean has no model for noisy frames: {doc}");
    for f in ["a.png", "b.png"] {
        assert_eq!(image::image_dimensions(out.join(f)).unwrap(), (76, 50), "{f}");
    }
}

/// `-q` on success prints nothing at all: no adapter line, no tuning line, no summary.
#[test]
fn quiet_prints_nothing_on_success() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in.png");
    gray_png(&input, 12, 9);
    let o = ten(&["enhance", s(&input), "-o", s(&d.path().join("out.png")), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!((stderr(&o).as_str(), o.stdout.len()), ("", 0), "-q printed something");
}

/// An adapter named on the command line that is not there is a usage error naming it (exit 2,
/// nothing written), never a silent fall back to the CPU reference (which `--device auto` keeps
/// for a machine with no adapter at all); alone, in a list, by name; `--adapter all` runs on
/// every adapter `ten devices` lists.
#[test]
fn a_missing_adapter_is_an_error_and_all_is_every_adapter() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in.png");
    gray_png(&input, 24, 16);
    for bad in ["7", "0,7", "no-such-gpu"] {
        let out = d.path().join(format!("out-{}.png", bad.replace(',', "_")));
        let o = ten(&["enhance", s(&input), "-o", s(&out), "--adapter", bad]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "--adapter {bad}: {err}");
        assert!(err.contains("no adapter") && err.contains("--adapter") && !err.contains("CPU reference"), "--adapter {bad}: {err}");
        assert!(!out.exists(), "--adapter {bad} wrote {}", out.display());
    }
    let listed = String::from_utf8_lossy(&ten(&["devices"]).stdout).lines().filter(|l| !l.trim().is_empty()).count();
    let dir = gray_pngs(d.path(), "many", &[("a.png", 24, 16), ("b.png", 24, 16)]);
    let o = ten(&["enhance", s(&dir), "-o", s(&d.path().join("all")), "--adapter", "all", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["summary"]["devices"].as_array().map(Vec::len), Some(listed), "one device per listed adapter: {doc}");
    assert!(doc["summary"]["devices"][0]["device"].as_str().is_some_and(|d| !d.contains("CPU reference")), "{doc}");
}

/// `--paper-exact` reaches the network through the binary: on the CPU reference its output is
/// `enhance_cpu_exact_to` of the shipped x2 model rounded to 8 bits, the default's is
/// `enhance_cpu_to`'s, and the two differ (the border and the flat-input correction).
#[test]
fn paper_exact_and_the_default_are_their_library_functions_through_the_binary() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in.png");
    gray_png(&input, 21, 14);
    let lr = ten::imageio::load(&input, Default::default(), ten::imageio::Range::Full).unwrap().luma;
    let w = ten::Weights::shipped(2).unwrap().unwrap();
    let to8 = |p: &ten::Plane| p.data.iter().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8).collect::<Vec<u8>>();
    let mut got = Vec::new();
    for (flag, want) in [
        (None, to8(&ten::network::enhance_cpu_to(&w, &lr, (42, 28)))),
        (Some("--paper-exact"), to8(&ten::network::enhance_cpu_exact_to(&w, &lr, (42, 28)))),
    ] {
        let out = d.path().join(format!("{}.png", flag.unwrap_or("default")));
        let mut args = vec!["enhance", s(&input), "-o", s(&out), "--device", "cpu", "--model", "x2", "--quiet"];
        args.extend(flag);
        let o = ten(&args);
        assert!(o.status.success(), "{flag:?}: {}", stderr(&o));
        let img = image::open(&out).unwrap().into_luma8();
        assert_eq!(img.dimensions(), (42, 28));
        if let Some((i, (a, b))) = img.as_raw().iter().zip(&want).enumerate().find(|(_, (a, b))| (**a as i32 - **b as i32).abs() > 1) {
            panic!("{flag:?}: first mismatch at pixel {i}: expected {b}, actual {a}");
        }
        got.push(img.into_raw());
    }
    assert_ne!(got[0], got[1], "--paper-exact changed nothing");
}
