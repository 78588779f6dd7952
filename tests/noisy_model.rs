//! The model for noisy frames beside the main one (`Runner::with_noisy`, `--model auto`): a
//! frame goes to it exactly when its measured noise reaches the threshold, on the GPU and the
//! CPU reference, for `ten` and `ten-x8` alike; and the `--model` choices the CLI refuses.

mod common;

use common::cli::{gray_png, s, stderr, ten};
use ten::degrade::{add_noise, noise_sigma};
use ten::runner::{Device, Method, Runner, NOISY_FROM};
use ten::{AdapterChoice, Plane, Weights};

/// A smooth ramp (measures 0 levels of noise) and the same ramp with sigma 3 levels.
fn frames() -> (Plane, Plane) {
    let (w, h) = (23, 17);
    let ramp = Plane::new(w, h, (0..w * h).map(|i| 0.2 + 0.5 * (i % w) as f32 / w as f32 + 0.2 * (i / w) as f32 / h as f32).collect());
    let noisy = add_noise(&ramp, 3.0, 11);
    (ramp, noisy)
}

fn runner(device: Device, w: Weights) -> Runner {
    Runner::new(device, &AdapterChoice::default(), w, 64 << 20).unwrap()
}

#[test]
fn noisy_model_takes_exactly_the_frames_that_measure_noisy() {
    let (clean, noisy) = frames();
    assert!(noise_sigma(&clean) < NOISY_FROM && noise_sigma(&noisy) >= NOISY_FROM, "{} {}", noise_sigma(&clean), noise_sigma(&noisy));
    let (main, other) = (Weights::he_init(2, 1), Weights::he_init(2, 2));
    for device in [Device::Cpu, Device::Gpu] {
        let both = runner(device, main.clone()).with_noisy(other.clone(), NOISY_FROM).unwrap();
        let (only_main, only_other) = (runner(device, main.clone()), runner(device, other.clone()));
        assert!(!both.picks_noisy(&clean) && both.picks_noisy(&noisy), "{device:?}");
        assert!(!only_main.picks_noisy(&noisy), "{device:?}: a runner without a second model never picks one");
        // The CPU reference is slow; its self-ensemble is the same code path as the GPU's.
        let methods: &[Method] = if device == Device::Cpu { &[Method::Ten] } else { &[Method::Ten, Method::TenX8] };
        for &method in methods {
            let want = [only_main.upscale(&clean, method).unwrap(), only_other.upscale(&noisy, method).unwrap()];
            let got = [both.upscale(&clean, method).unwrap(), both.upscale(&noisy, method).unwrap()];
            assert_eq!(got[0], want[0], "{device:?} {method:?}: the clean frame goes to the main model");
            assert_eq!(got[1], want[1], "{device:?} {method:?}: the noisy frame goes to the model for noisy frames");
            assert_ne!(got[1], only_main.upscale(&noisy, method).unwrap(), "{device:?} {method:?}: the two models differ");
        }
    }
    // A threshold above the frame's noise keeps it on the main model.
    let high = runner(Device::Cpu, main.clone()).with_noisy(other, 50.0).unwrap();
    assert!(!high.picks_noisy(&noisy));
    let err = runner(Device::Cpu, main).with_noisy(Weights::he_init(3, 1), NOISY_FROM).err().expect("x3 beside x2 is refused");
    assert!(err.to_string().contains("x3") && err.to_string().contains("x2"), "{err}");
}

#[test]
fn model_choices_the_cli_refuses_name_the_flag() {
    let d = tempfile::tempdir().unwrap();
    let img = d.path().join("a.png");
    gray_png(&img, 40, 30);
    let w = common::cli::weights(d.path(), 2);
    let out = d.path().join("out.png");
    let o = ten(&["enhance", s(&img), "-o", s(&out), "--weights", s(&w), "--model", "noisy", "--device", "cpu"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--model noisy") && stderr(&o).contains("--weights"), "{}", stderr(&o));
    assert!(!out.exists(), "a refused run writes nothing");
    // No model for noisy frames serves x4.5 (the multi-scale one ends at x4, none is shipped for x4).
    assert!(ten::net::select::noisy_name(ten::net::select::Need::Factor("4.5".parse().unwrap())).is_none());
    let o = ten(&["eval", "--data", s(d.path()), "--scale", "4.5", "--model", "noisy", "--device", "cpu", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("x4.5") && stderr(&o).contains("--model clean"), "{}", stderr(&o));
}

/// `eval --json` reports each image's measured input noise and which model took it; with
/// `--model clean` none is taken by the model for noisy frames, with `--model auto` exactly
/// those measuring at least `NOISY_FROM` (where one is shipped for the scale).
#[test]
fn eval_reports_the_measured_noise_and_the_model_per_image() {
    let d = tempfile::tempdir().unwrap();
    image::GrayImage::from_fn(64, 48, |x, y| image::Luma([(40 + x * 2 + y) as u8])).save(d.path().join("ramp.png")).unwrap();
    let run = |model: &str, noise: &str, method: &str| {
        let o = ten(&[
            "eval",
            "--data",
            s(d.path()),
            "--device",
            "cpu",
            "--json",
            "--quiet",
            "--model",
            model,
            "--noise",
            noise,
            "--method",
            method,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    for (model, noise, method) in
        [("clean", "0", "ten"), ("clean", "3", "ten"), ("auto", "0", "ten"), ("auto", "3", "ten"), ("auto", "3", "ten-x8")]
    {
        let v = run(model, noise, method);
        let img = &v["images"][0];
        let measured = img["input_noise_levels"].as_f64().unwrap();
        let expect_noisy = model == "auto" && Weights::shipped_noisy(2).is_some() && measured >= NOISY_FROM;
        assert_eq!(img["noisy_model"].as_bool(), Some(expect_noisy), "{model} {method} noise {noise}: measured {measured}");
        assert_eq!(v["noisy_model_images"].as_u64(), Some(expect_noisy as u64));
        assert_eq!(v["model"].as_str(), Some(model));
        if noise == "3" {
            assert!((2.0..4.0).contains(&measured), "noise 3 measures {measured}");
        } else {
            assert!(measured < 0.5, "a clean ramp measures {measured}");
        }
    }
}

/// A raw stream decides once: with `--model auto` its first frame's noise picks the model for
/// every frame, so a clean frame after a noisy one still goes to the model for noisy frames (and
/// the other way round), and the choice is reported.
#[test]
fn a_stream_keeps_the_model_its_first_frame_picked() {
    let d = tempfile::tempdir().unwrap();
    let (clean, noisy) = frames();
    let bytes = |p: &Plane| p.data.iter().map(|&v| (v * 255.0).round().clamp(0.0, 255.0) as u8).collect::<Vec<u8>>();
    let spec = format!("{}x{}:gray8", clean.w, clean.h);
    let frame = clean.w * clean.h * 4;
    let run = |name: &str, frames: &[&Plane], model: &str| {
        let (inp, out) = (d.path().join(format!("{name}.raw")), d.path().join(format!("{name}.out")));
        std::fs::write(&inp, frames.iter().flat_map(|p| bytes(p)).collect::<Vec<u8>>()).unwrap();
        let o = ten(&["enhance", "--raw", &spec, s(&inp), "-o", s(&out), "--device", "cpu", "--model", model]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        (std::fs::read(&out).unwrap(), stderr(&o))
    };
    let (noisy_first, err) = run("nc", &[&noisy, &clean], "auto");
    assert!(err.contains("model: the model for noisy frames for every frame"), "{err}");
    let (clean_first, err) = run("cn", &[&clean, &noisy], "auto");
    assert!(err.contains("model: the photo-trained model for every frame"), "{err}");
    let (clean_by_noisy, _) = run("c-noisy", &[&clean], "noisy");
    let (noisy_by_clean, _) = run("n-clean", &[&noisy], "clean");
    let (clean_by_clean, _) = run("c-clean", &[&clean], "clean");
    assert_eq!(noisy_first.len(), 2 * frame);
    assert_eq!(&noisy_first[frame..], &clean_by_noisy[..], "the clean second frame went to the model the noisy first frame picked");
    assert_eq!(&clean_first[frame..], &noisy_by_clean[..], "the noisy second frame went to the model the clean first frame picked");
    assert_ne!(clean_by_noisy, clean_by_clean, "the two models differ on the clean frame");
}

/// A folder with `--model auto`: each frame goes to the model its own noise picks, and the
/// batch says how many the model for noisy frames took (text and JSON); each output equals the
/// same frame through the model it should have had.
#[test]
fn a_batch_picks_per_frame_and_counts_the_noisy_ones() {
    let d = tempfile::tempdir().unwrap();
    let (clean, noisy) = frames();
    let (inp, out) = (d.path().join("in"), d.path().join("out"));
    std::fs::create_dir_all(&inp).unwrap();
    let save = |p: &Plane, name: &str| {
        let px = p.data.iter().map(|&v| (v * 255.0).round().clamp(0.0, 255.0) as u8).collect();
        image::GrayImage::from_raw(p.w as u32, p.h as u32, px).unwrap().save(inp.join(name)).unwrap();
    };
    save(&clean, "a.png");
    save(&noisy, "b.png");
    save(&noisy, "c.png");
    let o = ten(&["enhance", s(&inp), "-o", s(&out), "--device", "cpu", "--scale", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("model: the model for noisy frames took 2 of 3 frames"), "{}", stderr(&o));
    for (name, model) in [("a.png", "clean"), ("b.png", "noisy")] {
        let one = d.path().join(format!("{model}-{name}"));
        let o = ten(&["enhance", s(&inp.join(name)), "-o", s(&one), "--device", "cpu", "--scale", "2", "--model", model]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(std::fs::read(out.join(name)).unwrap(), std::fs::read(&one).unwrap(), "{name} went to the {model} model");
    }
    let o = ten(&["enhance", s(&inp), "-o", s(&d.path().join("json")), "--device", "cpu", "--scale", "2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["summary"]["noisy_model_frames"].as_u64(), Some(2), "{v}");
    let models: Vec<(String, String)> = v["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| (f["input"].as_str().unwrap().rsplit('/').next().unwrap().to_string(), f["model"].as_str().unwrap_or("-").to_string()))
        .collect();
    let want: Vec<(String, String)> =
        [("a.png", "clean"), ("b.png", "noisy"), ("c.png", "noisy")].map(|(a, b)| (a.into(), b.into())).into();
    assert_eq!(models, want, "each file's record names the model it went to: {v}");
    let o = ten(&["enhance", s(&inp), "-o", s(&d.path().join("forced")), "--device", "cpu", "--scale", "2", "--json", "--model", "clean"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["files"].as_array().unwrap().iter().all(|f| f.get("model").is_none()), "no choice, no per-file model: {v}");
}

/// `--model auto` at a factor with no model for noisy frames (x4.5: the multi-scale model for
/// noisy frames ends at x4; x4 itself has none): the frames that measure noisy go to the
/// photo-trained model, and the run warns, naming how many (batch, JSON) or that the first frame
/// did (stream); clean frames, `--model clean` and `--method bicubic` draw no warning.
#[test]
fn noisy_frames_without_a_model_for_them_are_warned_about() {
    let scale = "4.5";
    assert!(ten::net::select::noisy_name(ten::net::select::Need::Factor(scale.parse().unwrap())).is_none());
    let sc = scale.to_string();
    let d = tempfile::tempdir().unwrap();
    let (clean, noisy) = frames();
    let bytes = |p: &Plane| p.data.iter().map(|&v| (v * 255.0).round().clamp(0.0, 255.0) as u8).collect::<Vec<u8>>();
    let inp = d.path().join("in");
    std::fs::create_dir_all(&inp).unwrap();
    let save = |p: &Plane, name: &str| image::GrayImage::from_raw(p.w as u32, p.h as u32, bytes(p)).unwrap().save(inp.join(name)).unwrap();
    save(&clean, "a.png");
    save(&noisy, "b.png");
    let enhance = |out: &str, extra: &[&str]| {
        let out = d.path().join(out);
        let o = ten(&[&["enhance", s(&inp), "-o", s(&out), "--device", "cpu", "--scale", &sc][..], extra].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        o
    };
    let o = enhance("auto", &[]);
    let want = format!(
        "warning: 1 of 2 frames measure noisy (noise sigma >= {NOISY_FROM} levels) and no model for noisy frames is shipped for x{scale}"
    );
    assert!(stderr(&o).contains(&want), "{}", stderr(&o));
    let o = enhance("json", &["--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["summary"]["noisy_frames_without_model"].as_u64(), Some(1), "{v}");
    for (out, extra) in [("clean", &["--model", "clean"][..]), ("bicubic", &["--method", "bicubic"][..])] {
        let o = enhance(out, extra);
        assert!(!stderr(&o).contains("warning"), "{out}: {}", stderr(&o));
    }
    std::fs::remove_file(inp.join("b.png")).unwrap();
    let o = enhance("clean-only", &[]);
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    // A stream decides on its first frame.
    let spec = format!("{}x{}:gray8", clean.w, clean.h);
    for (name, first, warned) in [("nc", &noisy, true), ("cn", &clean, false)] {
        let other = if warned { &clean } else { &noisy };
        let (raw, out) = (d.path().join(format!("{name}.raw")), d.path().join(format!("{name}.out")));
        std::fs::write(&raw, [bytes(first), bytes(other)].concat()).unwrap();
        let o = ten(&["enhance", "--raw", &spec, s(&raw), "-o", s(&out), "--device", "cpu", "--scale", &sc]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert_eq!(stderr(&o).contains("warning: the first frame measures noisy"), warned, "{name}: {}", stderr(&o));
    }
}

/// The summary counts written frames only: a noisy frame that went through the model for noisy
/// frames but could not be written (its folder does not exist) is not counted ("took 1 of 0"
/// before), and two written ones are "2 of 2".
#[test]
fn the_noisy_model_summary_counts_only_written_frames() {
    let d = tempfile::tempdir().unwrap();
    let (_, noisy) = frames();
    let img = image::GrayImage::from_fn(noisy.w as u32, noisy.h as u32, |x, y| {
        image::Luma([(noisy.data[y as usize * noisy.w + x as usize] * 255.0).round().clamp(0.0, 255.0) as u8])
    });
    let (a, b) = (d.path().join("a.png"), d.path().join("b.png"));
    img.save(&a).unwrap();
    img.save(&b).unwrap();
    let out = d.path().join("out");
    std::fs::create_dir(&out).unwrap();
    // Into a folder that does not exist: the write fails after the network ran.
    let o = ten(&["enhance", s(&a), "-o", s(&out.join("missing").join("a.png")), "--device", "cpu"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(!stderr(&o).contains("took 1 of 0"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("model for noisy frames took"), "no frame was written: {}", stderr(&o));
    if Weights::shipped_noisy(2).is_some() {
        let o = ten(&["enhance", s(&a), s(&b), "-o", s(&out), "--device", "cpu"]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("took 2 of 2 frames"), "{}", stderr(&o));
    }
}

/// The runner's builders commute: `with_noisy` called after `with_conv` or `paper_exact` keeps
/// their settings for the model for noisy frames, so every order of the three gives the same
/// bytes for a frame of either model.
#[test]
fn runner_builders_commute() {
    use ten::ConvChoice;
    let (clean, noisy) = frames();
    let (main, other) = (Weights::he_init(2, 1), Weights::he_init(2, 2));
    #[derive(Clone, Copy, Debug)]
    enum B {
        Noisy,
        Direct,
        Exact,
    }
    let build = |order: &[B]| {
        let mut r = runner(Device::Gpu, main.clone());
        for b in order {
            r = match b {
                B::Noisy => r.with_noisy(other.clone(), NOISY_FROM).unwrap(),
                B::Direct => r.with_conv(ConvChoice::Direct),
                B::Exact => r.paper_exact().unwrap(),
            };
        }
        [r.upscale_by(&clean, Method::Ten, false).unwrap(), r.upscale_by(&noisy, Method::Ten, true).unwrap()]
    };
    let reference = build(&[B::Direct, B::Exact, B::Noisy]);
    // The settings did take: neither direct nor exact is the default's output for the noisy model.
    let plain = build(&[B::Noisy]);
    assert_ne!(plain[1], reference[1], "paper-exact direct differs from the defaults");
    let orders = [
        [B::Direct, B::Noisy, B::Exact],
        [B::Noisy, B::Direct, B::Exact],
        [B::Noisy, B::Exact, B::Direct],
        [B::Exact, B::Noisy, B::Direct],
        [B::Exact, B::Direct, B::Noisy],
    ];
    for order in orders {
        assert_eq!(build(&order), reference, "order {order:?} differs from {:?}", [B::Direct, B::Exact, B::Noisy]);
    }
    // Pairs: with_noisy after with_conv alone keeps direct (the default runs C2 by Winograd).
    let direct = build(&[B::Noisy, B::Direct]);
    assert_eq!(build(&[B::Direct, B::Noisy]), direct, "with_conv then with_noisy");
    let exact = build(&[B::Noisy, B::Exact]);
    assert_eq!(build(&[B::Exact, B::Noisy]), exact, "paper_exact then with_noisy");
}
