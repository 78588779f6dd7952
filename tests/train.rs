//! Training on the GPU kernels: one full step equals the CPU reference step; a short run on small
//! images lowers the loss and beats bicubic on held-out images; a stopped and resumed run
//! reproduces the uninterrupted one bit for bit.

mod common;

use std::path::Path;

use common::{assert_close, engine, rand_vec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ten::degrade::Degrade;
use ten::model::{param_count, Weights};
use ten::op::{AdamStep, SgdStep};
use ten::train::data::Sampling;
use ten::train::step::{Loss, Opt, Trainer};
use ten::train::{self, reference, Config, OptKind, Schedule};

#[test]
fn gpu_training_step_matches_cpu_reference_step() {
    let e = engine();
    let (n, p) = (3usize, 13usize);
    let w = Weights::he_init(2, 21);
    let x = rand_vec(22, n * p * p, 0.0, 1.0);
    let g = rand_vec(23, n * p * p, 0.0, 1.0);
    let adam = Opt::Adam(AdamStep { lr: 1e-3, beta1: 0.9, beta2: 0.999, eps: 1e-8, wd: 0.0, t: 1 });
    // Every loss, over every pixel and inside a 3-px margin (a 7x7 interior of the 13-px patch).
    let cases = [
        (Loss::Caffe, 0, Opt::Sgd(SgdStep { lr: 1e-3, momentum: 0.9, wd: 5e-4 })),
        (Loss::Mean, 0, adam),
        (Loss::Mean, 3, adam),
        (Loss::L1, 0, adam),
        (Loss::L1, 3, Opt::Sgd(SgdStep { lr: 1e-3, momentum: 0.9, wd: 0.0 })),
    ];
    // Every loss case by the direct kernels; then one case by each other --conv choice (Winograd
    // on the forward layers and input gradients: 13-px patches, tiles overhanging every edge).
    let convs = cases
        .iter()
        .map(|&c| (c, ten::ConvChoice::Direct))
        .chain([ten::ConvChoice::Winograd, ten::ConvChoice::Auto].map(|v| (cases[1], v)));
    for ((loss, margin, opt), conv) in convs {
        let tr = Trainer::with_conv(e, &w.params, n, p, conv).unwrap().with_margin(margin);
        let gl = tr.step(e, &x, &g, loss, opt).unwrap();
        let (mut m, mut v) = (vec![0.0; param_count()], vec![0.0; param_count()]);
        let (cl, cg, cw) = reference::step(&w.params, &mut m, &mut v, reference::Batch { input: &x, gt: &g, n, p, margin }, loss, opt);
        assert!((gl - cl).abs() <= 1e-5 * cl, "{loss:?} margin {margin} {conv:?}: loss GPU {gl} vs CPU {cl}");
        let gg = tr.read_grad(e).unwrap();
        let gmax = cg.iter().fold(0.0f32, |a, b| a.max(b.abs()));
        // Gradients are sums over 507 pixels through four f32 layers: 1e-4 of the largest
        // gradient absolute plus 1e-3 relative.
        assert_close(&format!("{loss:?} margin {margin} {conv:?} gradient"), &cg, &gg, 1e-4 * gmax, 1e-3);
        // Adam's first step moves each weight by ~lr whatever the gradient size, so near-zero
        // gradients may differ in sign between f32 paths: compare to 1e-5 absolute.
        assert_close(&format!("{loss:?} margin {margin} {conv:?} updated params"), &cw, &tr.read_params(e).unwrap(), 2e-5, 1e-5);
    }
}

/// Procedural gray images with edges, stripes, discs and gradients: content bicubic blurs.
fn write_images(dir: &Path, count: usize, seed: u64, size: usize) {
    std::fs::create_dir_all(dir).unwrap();
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    for i in 0..count {
        let mut img = vec![0.5f32; size * size];
        for _ in 0..6 {
            let kind = r.random_range(0..3);
            let (cx, cy) = (r.random_range(0.0..size as f32), r.random_range(0.0..size as f32));
            let rad = r.random_range(6.0..size as f32 / 2.0);
            let val = r.random_range(0.0..1.0f32);
            let freq = r.random_range(0.2..0.9f32);
            for y in 0..size {
                for x in 0..size {
                    let (dx, dy) = (x as f32 - cx, y as f32 - cy);
                    let inside = match kind {
                        0 => dx.abs() < rad && dy.abs() < rad * 0.6,
                        1 => dx * dx + dy * dy < rad * rad,
                        _ => dx.abs() < rad && (x as f32 * freq).sin() > 0.0,
                    };
                    if inside {
                        img[y * size + x] = val;
                    }
                }
            }
        }
        let buf =
            image::GrayImage::from_fn(size as u32, size as u32, |x, y| image::Luma([(img[y as usize * size + x as usize] * 255.0) as u8]));
        buf.save(dir.join(format!("img{i:02}.png"))).unwrap();
    }
}

fn config(root: &Path, out: &str, epochs: u64, max_steps: Option<u64>, resume: bool) -> Config {
    Config {
        scale: 2,
        factors: None,
        data: root.join("train"),
        val: root.join("val"),
        out: root.join(out),
        preset: "test".into(),
        opt: OptKind::Adam,
        lr: 1e-3,
        schedule: Schedule::Cosine { floor: 0.1, warmup: 10 },
        momentum: 0.9,
        wd: 0.0,
        epochs,
        batch: 16,
        patch: 24,
        sampling: Sampling::Random { per_epoch: 16 * 25, augment: true },
        degrade: Degrade::Bicubic,
        mix: None,
        mix_noise_auto: false,
        init_shipped: false,
        validate_first: false,
        loss: Loss::Mean,
        loss_margin: 0,
        seed: 3,
        checkpoint_every: 0,
        val_crop: 0,
        init: None,
        identity_init: true,
        max_steps,
        resume,
        command: "test".into(),
        conv: ten::ConvChoice::Auto,
    }
}

fn log_lines(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("log.jsonl")).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn short_training_run_lowers_loss_and_beats_bicubic() {
    let root = tempfile::tempdir().unwrap();
    write_images(&root.path().join("train"), 6, 1, 96);
    write_images(&root.path().join("val"), 2, 2, 96);
    let cfg = config(root.path(), "run", 8, None, false);
    let p = train::run(engine(), &cfg).unwrap();
    assert_eq!(p.step, 200);
    let log = log_lines(&cfg.out);
    assert_eq!(log.len(), 8);
    let first = log[0]["train_loss"].as_f64().unwrap();
    let last = log[7]["train_loss"].as_f64().unwrap();
    assert!(last < 0.8 * first, "train loss {first} -> {last}");
    let gain = log[7]["val_gain_db"].as_f64().unwrap();
    assert!(gain > 0.3, "validation gain over bicubic after 200 steps: {gain} dB");
    assert!(train::best_path(&cfg.out).exists());
    // Each line records the run's one algorithm per layer (the defaults here: C2 by F(4,5)).
    for l in &log {
        assert_eq!(l["conv"]["c1"]["forward"], "direct", "{l}");
        assert_eq!(l["conv"]["c2"]["forward"], "winograd F(4,5)", "{l}");
        assert!(l["conv"]["c1"].get("input_gradient").is_none() && l["conv"]["c4"]["input_gradient"].is_string(), "{l}");
    }
}

/// The trainer decides each layer's algorithm once, from the tuned picks of the shapes its steps
/// run: the forward layer's and the input gradient's (the transposed filter: 32 -> 64 for C2),
/// which may differ; every step runs those, and the step still equals the CPU reference.
#[test]
fn the_trainer_decides_each_layers_algorithm_once_from_the_tuned_picks() {
    use ten::engine::{Choice, Engine, Tuned};
    use ten::net::conv::Algo;
    use ten::op::Conv2dShape;
    // An engine of its own: the picks installed here must not reach the other tests.
    let e = Engine::new(&Default::default(), ten::kernels::all()).unwrap();
    let (n, p) = (2usize, 17usize);
    let c2 = ten::model::TEN[1].f;
    let pick = |f, pick: &str| Choice {
        kernel: Tuned::Conv,
        shape: ten::kernels::conv2d::tune_key(&Conv2dShape::new(n, p, p, f)),
        size: (p * p) as u64,
        pick: pick.into(),
    };
    e.set_choices(vec![pick(c2, "direct"), pick(c2.transposed(), "winograd F(2,5)")]);
    let w = Weights::he_init(2, 31);
    let tr = Trainer::with_conv(&e, &w.params, n, p, ten::ConvChoice::Auto).unwrap();
    let a = tr.algorithms();
    assert_eq!((a[1].layer, a[1].forward, a[1].input_gradient), ("c2", Algo::Direct, Some(Algo::Winograd(2))), "{a:?}");
    assert_eq!(a[0].input_gradient, None);
    // The picks change after the trainer was made: its steps keep the algorithms it decided.
    e.set_choices(vec![pick(c2, "winograd F(4,5)"), pick(c2.transposed(), "direct")]);
    assert_eq!(tr.algorithms(), a);
    let x = rand_vec(32, n * p * p, 0.0, 1.0);
    let g = rand_vec(33, n * p * p, 0.0, 1.0);
    let opt = Opt::Sgd(SgdStep { lr: 1e-3, momentum: 0.9, wd: 5e-4 });
    let gl = tr.step(&e, &x, &g, Loss::Mean, opt).unwrap();
    let (mut m, mut v) = (vec![0.0; param_count()], vec![0.0; param_count()]);
    let (cl, cg, _) = reference::step(&w.params, &mut m, &mut v, reference::Batch { input: &x, gt: &g, n, p, margin: 0 }, Loss::Mean, opt);
    assert!((gl - cl).abs() <= 1e-5 * cl, "loss GPU {gl} vs CPU {cl}");
    let gmax = cg.iter().fold(0.0f32, |a, b| a.max(b.abs()));
    assert_close("gradient with C2's input gradient by F(2,5)", &cg, &tr.read_grad(&e).unwrap(), 1e-4 * gmax, 1e-3);
    assert_eq!(tr.algorithms_json()["c2"]["input_gradient"], "winograd F(2,5)");
}

/// Training by Winograd is training: the same seeded run by the direct kernels and by Winograd
/// ends at the same validation gain, to rounding.
#[test]
fn a_training_run_by_winograd_validates_as_the_direct_run() {
    let root = tempfile::tempdir().unwrap();
    write_images(&root.path().join("train"), 6, 1, 96);
    write_images(&root.path().join("val"), 2, 2, 96);
    let gains: Vec<f64> = [ten::ConvChoice::Direct, ten::ConvChoice::Winograd]
        .iter()
        .map(|&conv| {
            let cfg = Config { conv, ..config(root.path(), &format!("{conv:?}"), 4, None, false) };
            train::run(engine(), &cfg).unwrap();
            log_lines(&cfg.out)[3]["val_gain_db"].as_f64().unwrap()
        })
        .collect();
    eprintln!("validation gain after 100 steps: direct {:.4} dB, winograd {:.4} dB", gains[0], gains[1]);
    assert!(gains[0] > 0.1, "the direct run did not learn: {gains:?}");
    assert!((gains[0] - gains[1]).abs() < 0.05, "direct {:.4} dB vs winograd {:.4} dB", gains[0], gains[1]);
}

/// Runs `cfg` and returns where it stopped and its `Resumed` event's recipe change (`None`
/// when it did not resume).
fn run_resuming(cfg: &Config) -> (train::Progress, Option<Option<String>>) {
    let mut change = None;
    let p = train::run_with(engine(), cfg, &mut |e| {
        if let train::Event::Resumed { recipe_change, .. } = e {
            change = Some(recipe_change);
        }
    })
    .unwrap();
    (p, change)
}

#[test]
fn recipe_change_names_each_changed_word_after_its_key() {
    let was = "preset fast lr 0.0005 epochs 15 loss L1 seed 1";
    assert_eq!(train::recipe_change(was, was), None);
    let now = "preset fast lr 0.0005 epochs 8 loss Mean seed 1";
    assert_eq!(train::recipe_change(was, now).as_deref(), Some("epochs 15 -> 8; loss L1 -> Mean"));
    let longer = "preset fast lr 0.0005 epochs 15 loss L1 margin 7 seed 1";
    assert_eq!(train::recipe_change(was, longer), Some(format!("{was} -> {longer}")));
}

#[test]
fn resumed_run_with_another_loss_reports_it() {
    let root = tempfile::tempdir().unwrap();
    write_images(&root.path().join("train"), 3, 4, 64);
    write_images(&root.path().join("val"), 1, 5, 64);
    train::run(engine(), &config(root.path(), "run", 2, Some(10), false)).unwrap();
    let rest = Config { loss: Loss::L1, ..config(root.path(), "run", 2, Some(20), true) };
    let (_, change) = run_resuming(&rest);
    assert_eq!(change, Some(Some("loss Mean -> L1".to_string())));
}

#[test]
fn resumed_run_reproduces_the_uninterrupted_run() {
    let root = tempfile::tempdir().unwrap();
    write_images(&root.path().join("train"), 3, 4, 64);
    write_images(&root.path().join("val"), 1, 5, 64);
    // 25 steps per epoch; stop mid-epoch 1 at step 37, resume to step 60.
    let whole = config(root.path(), "whole", 3, Some(60), false);
    train::run(engine(), &whole).unwrap();
    let part = config(root.path(), "part", 3, Some(37), false);
    train::run(engine(), &part).unwrap();
    let rest = config(root.path(), "part", 3, Some(60), true);
    let (p, change) = run_resuming(&rest);
    assert_eq!(p.step, 60);
    assert_eq!(change, Some(None), "a resume with the checkpoint's own recipe reports no change");
    let a = std::fs::read(train::last_path(&whole.out)).unwrap();
    let b = std::fs::read(train::last_path(&rest.out)).unwrap();
    let (wa, ea) = Weights::from_bytes(&a, Path::new("whole")).unwrap();
    let (wb, eb) = Weights::from_bytes(&b, Path::new("part")).unwrap();
    assert!(wa.params == wb.params, "resumed weights differ from the uninterrupted run");
    assert!(ea == eb, "resumed optimizer state differs");
}

/// The loss and lr of each preset: every preset trains on the mean squared error; `fast` at its
/// ablation's best lr (2e-3), `paper` at the paper's, `adapt` at the rate that beat 5e-5 on LWIR
/// frames (5e-4, 20 epochs).
#[test]
fn presets_train_with_their_losses_and_rates() {
    use ten::train::Preset;
    let c = |p| Config::preset(p, 2, "d".into(), "v".into(), "o".into());
    let (fast, paper, adapt) = (c(Preset::Fast), c(Preset::Paper), c(Preset::Adapt));
    assert_eq!((fast.loss, paper.loss, adapt.loss), (Loss::Mean, Loss::Mean, Loss::Mean));
    assert_eq!((fast.lr, paper.lr, adapt.lr), (2e-3, 1e-3, 5e-4));
    assert_eq!((fast.epochs, paper.epochs, adapt.epochs), (40, 100, 20));
}

#[test]
fn paper_preset_is_the_papers_recipe() {
    use ten::train::Preset;
    let c = Config::preset(Preset::Paper, 2, "d".into(), "v".into(), "o".into());
    assert_eq!((c.opt, c.momentum, c.wd, c.batch, c.epochs, c.patch), (OptKind::Sgd, 0.9, 5e-4, 128, 100, 36));
    assert_eq!(c.sampling, Sampling::Grid { stride: 6 });
    assert_eq!((c.loss, c.degrade, c.identity_init), (Loss::Mean, Degrade::Gaussian, false));
    // lr 1e-3, divided by 10 every 30 epochs until epoch 60.
    for (epoch, lr) in [(0, 1e-3), (29, 1e-3), (30, 1e-4), (59, 1e-4), (60, 1e-5), (99, 1e-5)] {
        let got = c.lr_at(0, epoch, 1);
        assert!((got - lr).abs() <= 1e-9 + 1e-5 * lr, "epoch {epoch}: lr {got}, expected {lr}");
    }
}

/// `--preset adapt`: the run starts from the shipped model (its epoch-0 validation is the shipped
/// model's own, computed here independently) and its best checkpoint is never below that.
#[test]
fn adapt_starts_from_the_shipped_model_and_never_ends_below_it() {
    let e = engine();
    let d = tempfile::tempdir().unwrap();
    let (data, val) = (d.path().join("data"), d.path().join("val"));
    write_images(&data, 3, 21, 48);
    write_images(&val, 2, 22, 48);
    let mut c = Config::preset(train::Preset::Adapt, 2, data, val.clone(), d.path().join("run"));
    c.epochs = 2;
    c.sampling = Sampling::Random { per_epoch: 64, augment: true };
    c.batch = 16;
    assert!(c.mix.is_some() && c.mix_noise_auto && c.init_shipped && c.validate_first);
    train::run(e, &c).unwrap();
    let log = std::fs::read_to_string(d.path().join("run").join("log.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = log.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 3, "epoch 0, 1, 2: {log}");
    assert_eq!(lines[0]["epoch"].as_u64(), Some(0));

    let shipped = Weights::shipped(2).unwrap().unwrap();
    let mix = ten::train::data::Mix { variants: 2, ..Default::default() };
    let pairs = ten::train::data::load_pairs(
        &val,
        &ten::train::data::Scales::One(ten::image::factor::Factor::int(2)),
        Degrade::Bicubic,
        c.val_crop,
        0,
        Some((mix, c.seed)),
    )
    .unwrap()
    .pairs;
    let ws = ten::network::Workspace::new(e, 80).unwrap();
    let (pb, pm) = train::validate(e, &shipped, &pairs, &ws).unwrap();
    let got = (lines[0]["val_psnr_bicubic"].as_f64().unwrap(), lines[0]["val_psnr_model"].as_f64().unwrap());
    assert!((got.0 - pb).abs() < 1e-9 && (got.1 - pm).abs() < 1e-9, "epoch 0 {got:?} vs the shipped model {:?}", (pb, pm));

    let best = Weights::load(&d.path().join("run").join("best.safetensors")).unwrap();
    let recipe = &best.meta["recipe"];
    assert!(recipe.contains("noise: ") && !recipe.contains("auto"), "the checkpoint's recipe names the measured noise level: {recipe}");
    assert!(c.recipe().contains("noise: auto"), "before the run: {}", c.recipe());
    let best_gain: f64 = best.meta["best_val_gain_db"].parse().unwrap();
    let max_gain = lines.iter().map(|l| l["val_gain_db"].as_f64().unwrap()).fold(f64::NEG_INFINITY, f64::max);
    assert!(best_gain >= pm - pb - 1e-4, "best {best_gain} below the starting model's {}", pm - pb);
    assert!((best_gain - max_gain).abs() < 1e-4, "best {best_gain} is the best epoch {max_gain}");
}

/// Energy sampling draws patches where the ground truth has detail: on an image whose left half
/// is flat and right half textured, most patches lie in the textured half (uniform sampling: about
/// half), the same seed gives the same positions, and a flat image is still sampled.
#[test]
fn energy_sampling_prefers_detail_and_is_seeded() {
    use ten::train::data::{epoch_positions, Pair};
    use ten::Plane;
    let (w, h, patch) = (120usize, 60usize, 20usize);
    let gt = Plane::new(w, h, (0..w * h).map(|i| if i % w < w / 2 { 0.5 } else { ((i * 7919) % 97) as f32 / 97.0 }).collect());
    let pair = |gt: Plane| Pair { name: "p".into(), factor: ten::Factor::int(2), low: gt.clone(), input: gt.clone(), gt };
    let pairs = [pair(gt)];
    let textured = |pos: &[(usize, usize, usize)]| pos.iter().filter(|(_, x, _)| x + patch > w / 2 + 2).count() as f64 / pos.len() as f64;
    let energy = Sampling::Energy { per_epoch: 400, augment: false };
    let uniform = Sampling::Random { per_epoch: 400, augment: false };
    let e = epoch_positions(&pairs, patch, energy, 5, 0);
    let u = epoch_positions(&pairs, patch, uniform, 5, 0);
    assert!(textured(&e) > 0.9, "energy sampling: {:.2} of the patches touch the texture", textured(&e));
    assert!(textured(&u) < 0.75, "uniform sampling: {:.2} of the patches touch the texture", textured(&u));
    assert_eq!(e, epoch_positions(&pairs, patch, energy, 5, 0), "same seed and epoch, same positions");
    assert_ne!(e, epoch_positions(&pairs, patch, energy, 5, 1), "another epoch, other positions");
    for (_, x, y) in &e {
        assert!(x + patch <= w && y + patch <= h);
    }
    let flat = [pair(Plane::new(w, h, vec![0.3; w * h]))];
    assert_eq!(epoch_positions(&flat, patch, energy, 5, 0).len(), 400);
}
