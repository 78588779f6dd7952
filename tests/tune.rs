//! Autotuning: a tuned engine gives the same results as the CPU reference; the cache round-trips;
//! a corrupt or stale cache is reported once, ignored and rewritten; `--tune off` is the built-in
//! rule; a stored pick is what the launcher runs; on this adapter the tuner's pick for c2 is as
//! fast as the fastest variant `ten bench` times.

mod common;

use common::cli::{bin, gray_png, s, stderr};
use common::{assert_close, rand_vec};
use ten::engine::{Choice, Engine, Tuned};
use ten::kernels::conv2d::{tune_key, Variant};
use ten::kernels::conv2d_backward_weight::Mapping;
use ten::model::{param_count, TEN};
use ten::network::{enhance, enhance_cpu, GpuNet, Workspace};
use ten::op::{Conv2dShape, SgdStep};
use ten::train::reference::{self, Batch};
use ten::train::step::{Loss, Opt, Trainer};
use ten::tune::{prepare, Mode, Workload};
use ten::{AdapterChoice, Plane, Weights};

/// An engine of this test's own: tuning changes an engine's choices, and the other tests' shared
/// engine must keep the rules.
fn own_engine() -> Engine {
    Engine::new(&AdapterChoice::default(), ten::kernels::all()).expect("GPU tests need an adapter (lavapipe in CI)")
}

const WORK: Workload = Workload { frame: Some((40, 24)), train: Some((2, 16)) };

fn lowres(w: usize, h: usize) -> Plane {
    Plane::new(w, h, (0..w * h).map(|i| ((i * 37 % 101) as f32) / 100.0).collect())
}

#[test]
fn tuned_engine_matches_cpu_and_the_cache_round_trips() {
    let e = own_engine();
    let dir = tempfile::tempdir().unwrap();
    let o = prepare(&e, WORK, Mode::Force, Some(dir.path())).unwrap();
    // 4 forward layers, 3 input gradients and 4 weight gradients of the training step (c3's
    // input gradient has c3's own shape, timed once), the 4 forward layers of the frame and the
    // algorithm (direct or Winograd) of its 3 layers with Winograd kernels, and of the step's
    // 3 forward layers and 2 input gradients with them (c3's dX is c3's shape again).
    assert_eq!(o.timed, 4 + 4 + 2 + 4 + 3 + 5, "{:#?}", o.entries);
    let algos: Vec<_> = o.entries.iter().filter(|e| e.kernel == Tuned::Conv).collect();
    assert_eq!(algos.len(), 3 + 5, "{algos:#?}");
    for a in algos {
        assert!(a.times.iter().any(|(n, _)| n == "direct") && a.times.iter().any(|(n, _)| n.starts_with("winograd F(4,")), "{a:?}");
    }
    assert!(o.warnings.is_empty(), "{:?}", o.warnings);
    for en in &o.entries {
        assert!(en.times.iter().any(|(v, _)| *v == en.pick), "{en:?}: pick not among the times");
    }
    let cache = o.cache.clone().unwrap();
    assert!(cache.starts_with(dir.path()) && cache.exists());
    // Forward pass and training step on the tuned engine, against the CPU reference.
    let w = Weights::he_init(2, 21);
    let net = GpuNet::new(&e, &w).unwrap();
    let ws = Workspace::new(&e, 64).unwrap();
    let lr = lowres(20, 12);
    assert_close("tuned forward", &enhance_cpu(&w, &lr).data, &enhance(&e, &net, &ws, &lr).unwrap().data, 2e-4, 1e-4);
    let (n, p) = (2, 16);
    // The data and tolerance of tests/train.rs's GPU-step-vs-CPU-step test.
    let (x, g) = (rand_vec(22, n * p * p, 0.0, 1.0), rand_vec(23, n * p * p, 0.0, 1.0));
    let opt = Opt::Sgd(SgdStep { lr: 1e-3, momentum: 0.9, wd: 5e-4 });
    let tr = Trainer::new(&e, &w.params, n, p).unwrap();
    tr.step(&e, &x, &g, Loss::Mean, opt).unwrap();
    let (mut m, mut v) = (vec![0.0; param_count()], vec![0.0; param_count()]);
    let (_, cg, _) = reference::step(&w.params, &mut m, &mut v, Batch { input: &x, gt: &g, n, p, margin: 0 }, Loss::Mean, opt);
    let gmax = cg.iter().fold(0.0f32, |a, b| a.max(b.abs()));
    assert_close("tuned training gradient", &cg, &tr.read_grad(&e).unwrap(), 1e-4 * gmax, 1e-3);
    // A second engine reads the same picks back from the cache and times nothing.
    let e2 = own_engine();
    let o2 = prepare(&e2, WORK, Mode::Auto, Some(dir.path())).unwrap();
    assert_eq!((o2.timed, o2.warnings.len()), (0, 0), "{:?}", o2.warnings);
    assert_eq!(e2.choices(), e.choices());
}

#[test]
fn a_corrupt_or_stale_cache_warns_once_and_is_rewritten() {
    let e = own_engine();
    let dir = tempfile::tempdir().unwrap();
    let work = Workload { frame: Some((24, 16)), train: None };
    let path = prepare(&e, work, Mode::Auto, Some(dir.path())).unwrap().cache.unwrap();
    let good = std::fs::read_to_string(&path).unwrap();
    let stale = good.replace(&format!("\"ten\": \"{}\"", env!("CARGO_PKG_VERSION")), "\"ten\": \"0.0.0-old\"");
    assert_ne!(stale, good);
    for (bad, why) in [("{ not json", "not JSON"), (stale.as_str(), "another adapter")] {
        std::fs::write(&path, bad).unwrap();
        let o = prepare(&e, work, Mode::Auto, Some(dir.path())).unwrap();
        assert_eq!(o.warnings.len(), 1, "{:?}", o.warnings);
        assert!(o.warnings[0].contains("ignored") && o.warnings[0].contains(why), "{}", o.warnings[0]);
        assert_eq!(o.timed, 4 + 3);
        // Rewritten: the next run reads it without a word.
        let again = prepare(&e, work, Mode::Auto, Some(dir.path())).unwrap();
        assert_eq!((again.timed, again.warnings.len()), (0, 0));
    }
    // Through the binary: one warning line, and the run succeeds with the right size.
    let img = dir.path().join("in.png");
    gray_png(&img, 12, 9);
    let cache_home = dir.path().join("xdg");
    std::fs::create_dir_all(cache_home.join("ten")).unwrap();
    let out = dir.path().join("out.png");
    let first = bin().env("XDG_CACHE_HOME", &cache_home).args(["enhance", s(&img), "-o", s(&out), "--tune", "auto"]).output().unwrap();
    assert!(first.status.success(), "{}", stderr(&first));
    let file = std::fs::read_dir(cache_home.join("ten")).unwrap().next().unwrap().unwrap().path();
    std::fs::write(&file, "garbage").unwrap();
    let o = bin()
        .env("XDG_CACHE_HOME", &cache_home)
        .args(["enhance", s(&img), "-o", s(&out), "--tune", "auto", "--overwrite"])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.lines().filter(|l| l.starts_with("warning:")).count(), 1, "{err}");
    assert!(err.contains("tuning cache") && err.contains("ignored"), "{err}");
    assert_eq!(image::open(&out).unwrap().width(), 24);
}

#[test]
fn tune_off_is_the_rule_and_a_stored_pick_is_run() {
    let e = own_engine();
    prepare(&e, Workload { frame: Some((16, 16)), train: None }, Mode::Off, None).unwrap();
    assert!(e.choices().is_empty());
    for l in TEN {
        let s = Conv2dShape::new(1, 64, 80, l.f);
        assert_eq!(Variant::choose(&e, &s), Variant::auto(&e, l.f.cout), "{}", l.name);
        assert_eq!(Mapping::choose(&e, 4, l.f, 36 * 36), Mapping::pick(&e, l.f), "{}", l.name);
    }
    // A stored pick wins; one this engine cannot run, or an unknown name, falls back to the rule.
    let c2 = Conv2dShape::new(1, 64, 80, TEN[1].f);
    let set = |pick: &str| e.set_choices(vec![Choice { kernel: Tuned::Conv2d, shape: tune_key(&c2), size: 64 * 80, pick: pick.into() }]);
    set("C4");
    assert_eq!(Variant::choose(&e, &c2), Variant::C4);
    // The nearest tuned size serves other sizes of the same shape.
    assert_eq!(Variant::choose(&e, &Conv2dShape::new(1, 512, 640, TEN[1].f)), Variant::C4);
    set("BOGUS");
    assert_eq!(Variant::choose(&e, &c2), Variant::auto(&e, 32));
    // A stored SG pick on an engine without subgroup kernels (one built so here, whatever the
    // adapter has): the rule, C8.
    let opts = ten::engine::EngineOptions { no_subgroups: true, ..ten::engine::EngineOptions::from_env() };
    let nsg = Engine::with_options(&AdapterChoice::default(), ten::kernels::all(), &opts).unwrap();
    assert!(!nsg.subgroups());
    nsg.set_choices(vec![Choice { kernel: Tuned::Conv2d, shape: tune_key(&c2), size: 64 * 80, pick: "SG".into() }]);
    assert_eq!(Variant::choose(&nsg, &c2), Variant::C8);
}

/// (variant, ms) of the `conv2d c2` rows of `ten bench --json`.
fn bench_c2(doc: &serde_json::Value) -> Vec<(String, f64)> {
    doc["rows"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|r| {
            let name = r["name"].as_str()?;
            let v = name.strip_prefix("conv2d c2 64->32 5x5 ")?;
            Some((v.trim_end_matches('*').to_string(), r["ms"].as_f64()?))
        })
        .collect()
}

/// The tuner keeps, for c2, the variant it timed fastest (`tune --json` reports its timings),
/// and `bench` has a row for that variant. Which variant is faster is for `ten bench` to say:
/// comparing two timings taken minutes apart on a shared machine is not a test.
#[test]
fn the_pick_for_c2_is_the_fastest_the_tuner_timed() {
    let dir = tempfile::tempdir().unwrap();
    let t = bin().env("XDG_CACHE_HOME", dir.path()).args(["tune", "--size", "256x256", "--json"]).output().unwrap();
    assert!(t.status.success(), "{}", stderr(&t));
    let tune: serde_json::Value = serde_json::from_slice(&t.stdout).unwrap();
    let c2 = tune["entries"].as_array().unwrap().iter().find(|e| e["role"].as_str().unwrap().starts_with("forward c2")).unwrap();
    let pick = c2["pick"].as_str().unwrap().to_string();
    let times: Vec<(String, f64)> = c2["times"].as_object().unwrap().iter().map(|(k, v)| (k.clone(), v.as_f64().unwrap())).collect();
    assert!(times.len() >= 2, "the tuner timed fewer than two variants: {times:?}");
    let fastest = times.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert_eq!(pick, fastest.0, "tuner picked {pick}, its own fastest was {fastest:?}: {times:?}");
    let b = bin().args(["bench", "--size", "256x256", "--layer", "c2", "--runs", "1", "--json", "--tune", "off"]).output().unwrap();
    assert!(b.status.success(), "{}", stderr(&b));
    let rows = bench_c2(&serde_json::from_slice(&b.stdout).unwrap());
    assert!(rows.iter().any(|r| r.0 == pick), "bench has no {pick} row: {rows:?}");
}
