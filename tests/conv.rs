//! `--conv`: Winograd and the direct kernels give the same enhanced frames on the shipped models
//! (at least 99.9 % of 8-bit pixels identical, none more than one level apart), through tiles
//! too; every choice runs; `auto` follows the tuning cache and falls back to its default.

mod common;

use ten::engine::{Choice, Engine, Tuned};
use ten::net::conv::{algo, default_algo, Algo, ConvChoice};
use ten::network::{enhance_to, GpuNet, Workspace};
use ten::op::{Conv2dShape, Filter};
use ten::{Plane, Weights};

/// A 96 x 80 crop of the test photograph: texture, edges and flat sky.
fn input() -> Plane {
    let p = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/camera_256.png"));
    let f = ten::imageio::load(p, Default::default(), ten::imageio::Range::Full).unwrap();
    f.luma.crop(70, 40, 96, 80)
}

fn levels(p: &Plane) -> Vec<i32> {
    p.data.iter().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as i32).collect()
}

fn run(e: &Engine, w: &Weights, choice: ConvChoice, region: usize, lr: &Plane) -> Plane {
    let net = GpuNet::new(e, w).unwrap().with_conv(choice);
    let ws = Workspace::new(e, region).unwrap();
    let s = w.scale as usize;
    enhance_to(e, &net, &ws, lr, (lr.w * s, lr.h * s)).unwrap()
}

#[test]
fn winograd_matches_direct_within_one_level_on_every_shipped_model() {
    let e = common::engine();
    let lr = input();
    for name in Weights::shipped_names() {
        let w = Weights::shipped_named(&name).unwrap().unwrap();
        let direct = run(e, &w, ConvChoice::Direct, 400, &lr);
        for choice in [ConvChoice::Winograd, ConvChoice::Auto] {
            let wino = run(e, &w, choice, 400, &lr);
            let (a, b) = (levels(&direct), levels(&wino));
            let same = a.iter().zip(&b).filter(|(x, y)| x == y).count();
            let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).max().unwrap_or(0);
            let float = direct.data.iter().zip(&wino.data).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
            let share = same as f64 / a.len() as f64;
            eprintln!("{name} {choice:?}: {:.4} % of 8-bit pixels identical, worst {worst} level(s), float {float:.2e}", 100.0 * share);
            assert!(share >= 0.999, "{name} {choice:?}: only {:.3} % of {} pixels identical to direct", 100.0 * share, a.len());
            assert!(worst <= 1, "{name} {choice:?}: a pixel {worst} levels from direct");
            // The Winograd path really ran: its rounding differs from the direct kernels'.
            assert!(float > 0.0, "{name} {choice:?}: bit-identical to direct, so Winograd did not run");
        }
    }
}

#[test]
fn winograd_through_tiles_matches_the_whole_image() {
    let e = common::engine();
    let lr = input();
    let w = Weights::shipped(2).unwrap().unwrap();
    let whole = run(e, &w, ConvChoice::Winograd, 400, &lr);
    // 41-px regions: tiles whose Winograd grid starts at every offset and overhangs their edges.
    let tiled = run(e, &w, ConvChoice::Winograd, 41, &lr);
    let (i, d) =
        whole
            .data
            .iter()
            .zip(&tiled.data)
            .map(|(x, y)| (x - y).abs())
            .enumerate()
            .fold((0, 0.0f32), |b, (i, d)| if d > b.1 { (i, d) } else { b });
    assert!(d < 1e-4, "tiled vs whole at pixel {i} ({}, {}): {} vs {}, diff {d:e}", i % whole.w, i / whole.w, whole.data[i], tiled.data[i]);
}

#[test]
fn each_choice_picks_its_algorithm_and_auto_follows_the_tuning_cache() {
    // An engine of its own: the tuning choices are the engine's, and other tests share theirs.
    let e = Engine::new(&Default::default(), ten::kernels::all()).unwrap();
    let c2 = Conv2dShape::new(1, 64, 64, Filter::new(64, 32, 5));
    let c1 = Conv2dShape::new(1, 64, 64, Filter::new(1, 64, 7));
    let c4 = Conv2dShape::new(1, 64, 64, Filter::new(32, 1, 3));
    e.set_choices(Vec::new());
    assert_eq!(algo(&e, ConvChoice::Direct, &c2), Algo::Direct);
    assert_eq!(algo(&e, ConvChoice::Winograd, &c2), Algo::Winograd(4));
    assert_eq!(algo(&e, ConvChoice::Winograd, &c4), Algo::Winograd(4));
    assert_eq!(algo(&e, ConvChoice::Winograd, &c1), Algo::Direct, "no 7x7 Winograd kernels");
    assert_eq!(algo(&e, ConvChoice::Auto, &c2), default_algo(c2.f));
    assert_eq!(algo(&e, ConvChoice::Auto, &c4), Algo::Direct);
    for (pick, want) in [("direct", Algo::Direct), ("winograd F(2,5)", Algo::Winograd(2)), ("no such", default_algo(c2.f))] {
        let key = ten::kernels::conv2d::tune_key(&c2);
        e.set_choices(vec![Choice { kernel: Tuned::Conv, shape: key, size: 64 * 64, pick: pick.into() }]);
        assert_eq!(algo(&e, ConvChoice::Auto, &c2), want, "cached pick {pick:?}");
        // What --conv names wins over the cache.
        assert_eq!(algo(&e, ConvChoice::Direct, &c2), Algo::Direct);
    }
    // Auto with `direct` cached for every layer runs exactly the direct pass.
    let lr = input().crop(0, 0, 40, 30);
    let w = Weights::shipped(2).unwrap().unwrap();
    let layers = ten::model::TEN;
    let (ow, oh) = (lr.w * 2, lr.h * 2);
    let cached: Vec<Choice> = layers
        .iter()
        .map(|l| Choice {
            kernel: Tuned::Conv,
            shape: ten::kernels::conv2d::tune_key(&Conv2dShape::new(1, oh, ow, l.f)),
            size: (ow * oh) as u64,
            pick: "direct".into(),
        })
        .collect();
    e.set_choices(cached);
    let auto = run(&e, &w, ConvChoice::Auto, 200, &lr);
    let direct = run(&e, &w, ConvChoice::Direct, 200, &lr);
    assert!(auto.data == direct.data, "auto with direct cached differs from direct");
    e.set_choices(Vec::new());
    let auto = run(&e, &w, ConvChoice::Auto, 200, &lr);
    assert!(auto.data != direct.data, "auto without a cache should run C2 by Winograd");
}

#[test]
fn algorithm_names_round_trip() {
    for k in [3, 5, 7] {
        for a in Algo::candidates(k) {
            assert_eq!(Algo::from_name(&a.name(k), k), Some(a), "k {k}: {}", a.name(k));
        }
    }
    assert_eq!(Algo::candidates(7), vec![Algo::Direct]);
    assert_eq!(Algo::from_name("winograd F(4,5)", 3), None, "a 5x5 name for a 3x3 layer");
}
