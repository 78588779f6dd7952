//! `ten bench`: per-kernel timings of the forward pass beside an FMA-bound ceiling measured in the
//! same run, and the whole forward (upload, bicubic, four convs, read back). Median of --runs
//! after one warm-up; each timed item is its own submission, waited for.

use std::process::ExitCode;
use std::time::Instant;

use ten::engine::{Engine, Recorder};
use ten::kernels::bicubic::{bicubic, source_crop};
use ten::kernels::conv2d::{conv2d_variant, Variant};
use ten::kernels::fma_peak::fma_peak;
use ten::model::TEN;
use ten::net::conv::Algo;
use ten::net::select::Downscale;
use ten::network::{GpuNet, Workspace};
use ten::op::{BicubicShape, Conv2dShape, SgdStep};
use ten::tensor::Rect;
use ten::tune::Workload;
use ten::util::timing::median_seconds;
use ten::{AdapterChoice, Plane, Result, Weights};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output size WxH, each side 1..=16384 (the network runs at this size).
    #[arg(long, default_value = "640x512", value_parser = super::values::size)]
    size: (usize, usize),
    /// Upscaling factor, 2..=8.
    #[arg(long, default_value_t = 2, value_parser = super::values::scale())]
    scale: u32,
    /// Timed runs per item, 1..=1000 (the median is printed).
    #[arg(long, default_value_t = 5, value_parser = super::values::usize_in(1, 1000))]
    runs: usize,
    /// Adapter (substring of its name or index).
    #[arg(long)]
    adapter: Option<String>,
    /// Benchmark a training step instead (batch of 36x36 patches).
    #[arg(long)]
    train: bool,
    /// Training batch size for --train, 1..=1024.
    #[arg(long, default_value_t = 128, value_parser = super::values::usize_in(1, 1024))]
    batch: usize,
    /// Benchmark the batch pipeline instead: N synthetic gray PNG frames (input size = --size / s)
    /// through `ten enhance DIR -o DIR`'s load / compute / save threads, with the shipped model;
    /// 1..=100000.
    #[arg(long, value_name = "N", value_parser = super::values::usize_in(1, 100_000))]
    frames: Option<usize>,
    /// With --frames: loader and saver threads, LOAD:SAVE, each 1..=64 (default from the core
    /// count).
    #[arg(long, value_name = "LOAD:SAVE", value_parser = ten::batch::parse_jobs, requires = "frames")]
    jobs: Option<(usize, usize)>,
    /// With --frames: bit depth of the synthetic gray frames, 8 or 16.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u8).range(8..=16), requires = "frames")]
    bits: u8,
    /// With --frames: send the frames as one raw stream (`ten enhance --raw`: read, upscale,
    /// write to a sink) instead of as PNG files.
    #[arg(long, requires = "frames")]
    raw_stream: bool,
    /// With --frames (PNG files): the PNG encoder effort of the outputs.
    #[arg(long, value_enum, default_value_t = ten::imageio::PngLevel::Fast, requires = "frames")]
    png: ten::imageio::PngLevel,
    /// With --frames: what upscales (ten-x8: the self-ensemble, eight network passes a frame;
    /// bicubic: the host pipeline's ceiling, negligible compute).
    #[arg(long, value_enum, default_value_t = ten::runner::Method::Ten, requires = "frames")]
    method: ten::runner::Method,
    /// Time only these layers' kernels (c1, c2, c3, c4; repeat or comma-separate); the ceiling,
    /// bicubic and the whole forward are always timed.
    #[arg(long, value_delimiter = ',', value_name = "NAME", conflicts_with_all = ["train", "frames"],
          value_parser = ["c1", "c2", "c3", "c4"])]
    layer: Vec<String>,
    /// One JSON document instead of the table.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    tune: super::values::Tune,
    /// Convolution algorithm of the whole forward pass (and --frames): auto, direct or
    /// winograd, as `enhance --conv`; the per-layer rows time every algorithm whatever is asked.
    #[arg(long, value_enum, env = "TEN_CONV", default_value_t = ten::ConvChoice::Auto)]
    conv: ten::ConvChoice,
}

/// Rows of the bench table: printed as they come, or collected for --json.
struct Report {
    json: bool,
    rows: Vec<serde_json::Value>,
}

impl Report {
    fn line(&self, text: String) -> Result<()> {
        if !self.json {
            outln!("{text}")?;
        }
        Ok(())
    }
    /// name, ms, GFLOP, GFLOP/s, % of ceiling (the last three optional).
    fn row(&mut self, name: &str, secs: f64, flops: Option<f64>, ceiling: Option<f64>) -> Result<()> {
        let gf = flops.map(|f| f / 1e9);
        let rate = flops.map(|f| f / secs / 1e9);
        let pct = rate.zip(ceiling).map(|(r, c)| 100.0 * r / c);
        let f = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |v| format!("{v:.p$}"));
        self.line(format!("{:<34} {:>10.2} {:>10} {:>10} {:>10}", name, secs * 1e3, f(gf, 2), f(rate, 1), f(pct, 1)))?;
        self.rows.push(serde_json::json!({"name": name, "ms": secs * 1e3, "gflop": gf, "gflops": rate, "percent_of_ceiling": pct}));
        Ok(())
    }
}

impl Report {
    /// Ends the report: peak memory, then (with --json) the document with `extra` fields.
    fn finish(self, mut extra: serde_json::Value) -> Result<()> {
        let rss = peak_rss_mib();
        self.line(format!("peak resident memory: {}", rss.map_or("unknown".into(), |m| format!("{m:.0} MiB"))))?;
        if self.json {
            extra["rows"] = serde_json::Value::Array(self.rows);
            extra["peak_rss_mib"] = serde_json::json!(rss);
            outln!("{}", serde_json::to_string_pretty(&extra).unwrap_or_default())?;
        }
        Ok(())
    }
}

/// Peak resident memory of this process (Linux VmHWM), MiB.
fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = s.lines().find(|l| l.starts_with("VmHWM:"))?.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn median(engine: &Engine, runs: usize, mut f: impl FnMut(&mut Recorder) -> Result<()>) -> Result<f64> {
    engine.run("bench warm-up", &mut f)?;
    median_seconds(runs, || engine.run("bench", &mut f))
}

pub fn run(a: Args) -> Result<ExitCode> {
    let (w, h) = a.size;
    let s = a.scale as usize;
    if let Some(n) = a.frames {
        return bench_frames(&a, n, w.div_ceil(s), h.div_ceil(s));
    }
    let engine = Engine::new(&AdapterChoice { name: a.adapter.clone() }, ten::kernels::all())?;
    let mut rep = Report { json: a.json, rows: Vec::new() };
    errln!("ten: {}", engine.describe());
    let (lw, lh) = (w.div_ceil(s), h.div_ceil(s));
    let work = if a.train {
        Workload { frame: None, train: Some((a.batch, 36)) }
    } else {
        Workload { frame: Some((lw * s, lh * s)), train: None }
    };
    super::report_tune(Some(ten::tune::prepare(&engine, work, a.tune.mode, None)?), a.json);
    if a.train {
        return bench_train(&engine, &a, rep);
    }
    let weights = Weights::he_init(a.scale, 1);
    let net = GpuNet::new(&engine, &weights)?.with_conv(a.conv);
    let (w, h) = (lw * s, lh * s);
    let ws = Workspace::new(&engine, w.max(h))?;
    let lr = Plane::new(lw, lh, (0..lw * lh).map(|i| ((i * 7919) % 256) as f32 / 255.0).collect());
    engine.write(ws.lowres(), 0, &lr.data)?;
    let t = ws.tensors(w, h);
    rep.line(format!("output {w}x{h} (input {lw}x{lh}, x{s}), median of {} runs", a.runs))?;
    rep.line(format!("{:<34} {:>10} {:>10} {:>10} {:>10}", "kernel", "ms", "GFLOP", "GFLOP/s", "% ceiling"))?;
    let ceiling = bench_ceiling(&engine, a.runs, &mut rep)?;
    let shape = BicubicShape { crop: source_crop(Rect { x: 0, y: 0, w, h }, s, lw, lh), ..BicubicShape::whole(lw, lh, s) };
    let tb = median(&engine, a.runs, |rec| bicubic(rec, ws.lowres(), &shape, &t[0]))?;
    rep.row("bicubic", tb, None, None)?;
    [Downscale::Lanczos, Downscale::Area]
        .into_iter()
        .try_for_each(|d| bench_downscale(&engine, &a, &mut rep, d, &t[0].buffer, (w, h), s))?;
    let mut total = 0.0;
    let mut picks = serde_json::Map::new();
    for (i, l) in TEN.iter().enumerate() {
        let f = Conv2dShape::new(1, h, w, l.f).flops();
        total += f;
        if !a.layer.is_empty() && !a.layer.iter().any(|n| n == l.name) {
            continue;
        }
        // Every variant, the one `conv2d` picks marked with *, so before/after compare in one run.
        let lf = l.f;
        let picked = ten::net::conv::algo(&engine, a.conv, &Conv2dShape::new(1, h, w, lf));
        for v in Variant::candidates(&engine, lf.cout) {
            let tl = median(&engine, a.runs, |rec| conv2d_variant(rec, &t[i], &net.packed[i], lf.k, l.relu, &t[i + 1], v))?;
            let pick = if picked == Algo::Direct && Variant::choose(&engine, &Conv2dShape::new(1, h, w, lf)) == v { "*" } else { "" };
            let name = format!("conv2d {} {}->{} {}x{} {}{pick}", l.name, lf.cin, lf.cout, lf.k, lf.k, v.name());
            rep.row(&name, tl, Some(f), Some(ceiling))?;
        }
        // Winograd at each tile size, rated by the direct convolution's FLOPs (its own are fewer),
        // with the scratch the network runs it with; * marks what --conv picks.
        if ten::net::conv::winograd_kernels(lf.k) {
            let scratch = ten::network::winograd_scratch(&engine, ten::network::SCRATCH_TILES)?;
            for m in ten::kernels::winograd::TILES {
                let wf = net.winograd.get(i, m).ok_or_else(|| ten::Error::Internal(format!("no F({m}) filters for {}", l.name)))?;
                let bias = ten::model::slots()[i].offset + lf.weights();
                let tl = median(&engine, a.runs, |rec| {
                    ten::kernels::winograd::winograd(rec, &t[i], wf, &net.params, Some(bias), l.relu, &t[i + 1], &scratch)
                })?;
                let star = if picked == Algo::Winograd(m) { "*" } else { "" };
                let name = format!("winograd {} {}->{} {}x{} F({m},{}){star}", l.name, lf.cin, lf.cout, lf.k, lf.k, lf.k);
                rep.row(&name, tl, Some(f), Some(ceiling))?;
            }
        }
        picks.insert(l.name.to_string(), serde_json::json!(picked.name(lf.k)));
    }
    let region = Rect { x: 0, y: 0, w, h };
    ws.forward_region(&engine, &net, &lr, region)?;
    let tf = median_seconds(a.runs, || ws.forward_region(&engine, &net, &lr, region).map(|_| ()))?;
    rep.row("whole forward (+io)", tf, Some(total), Some(ceiling))?;
    rep.finish(
        serde_json::json!({"adapter": engine.describe(), "width": w, "height": h, "scale": s, "runs": a.runs, "ceiling_gflops": ceiling,
        "frames_per_second": 1.0 / tf, "subgroups": engine.subgroups(), "conv": a.conv.name(), "conv_per_layer": picks,
        "conv2d_variants": Variant::available(&engine).iter().map(|v| v.name()).collect::<Vec<_>>()}),
    )?;
    Ok(ExitCode::SUCCESS)
}

/// The adapter's FMA ceiling (`fma_peak`), GFLOP/s, timed and reported as the table's first row.
fn bench_ceiling(engine: &Engine, runs: usize, rep: &mut Report) -> Result<f64> {
    let out = engine.storage("fma", 512 * 256 * 4)?;
    let mut peak_flops = 0.0;
    let peak_t = median(engine, runs, |rec| {
        peak_flops = fma_peak(rec, 512, 2048, &out)?;
        Ok(())
    })?;
    let ceiling = peak_flops / peak_t / 1e9;
    rep.row("fma_peak (ceiling)", peak_t, Some(peak_flops), Some(ceiling))?;
    Ok(ceiling)
}

/// The downscale `down` that serves x(s - 0.5) from the x s model's `w` x `h` output
/// (`Strategy::Native`): the kernel alone on `src` (any buffer of at least w x h floats), then as
/// the runner runs it (upload, kernel, read back).
fn bench_downscale(
    engine: &Engine,
    a: &Args,
    rep: &mut Report,
    down: Downscale,
    src: &wgpu::Buffer,
    (w, h): (usize, usize),
    s: usize,
) -> Result<()> {
    let shrink = |side: usize| (side as f64 * (s as f64 - 0.5) / s as f64).round() as usize;
    let (ow, oh) = (shrink(w), shrink(h));
    let lobes = ten::kernels::lanczos::LOBES;
    let out = engine.storage("downscale output", (ow * oh * 4) as u64)?;
    let tk = median(engine, a.runs, |rec| match down {
        Downscale::Lanczos => ten::kernels::lanczos::lanczos(rec, src, (w, h), &out, (ow, oh), lobes),
        Downscale::Area => ten::kernels::area::area(rec, src, (w, h), &out, (ow, oh)),
    })?;
    let name = format!("{} {w}x{h} -> {ow}x{oh}", down.name());
    rep.row(&name, tk, None, None)?;
    let hr = Plane::new(w, h, vec![0.5; w * h]);
    let run = || match down {
        Downscale::Lanczos => ten::network::downscale_lanczos(engine, &hr, (ow, oh), lobes),
        Downscale::Area => ten::network::downscale_area(engine, &hr, (ow, oh)),
    };
    run()?;
    let tio = median_seconds(a.runs, || run().map(|_| ()))?;
    rep.row(&format!("{name} (+io)"), tio, None, None)
}

fn bench_train(engine: &Engine, a: &Args, mut rep: Report) -> Result<ExitCode> {
    use ten::train::step::{Loss, Opt, Trainer};
    let (n, p) = (a.batch, 36usize);
    let w = Weights::he_init(a.scale, 1);
    let tr = Trainer::with_conv(engine, &w.params, n, p, a.conv)?;
    let x: Vec<f32> = (0..n * p * p).map(|i| ((i * 7919) % 256) as f32 / 255.0).collect();
    let g: Vec<f32> = x.iter().map(|v| (v * 0.9 + 0.05).min(1.0)).collect();
    let opt = Opt::Sgd(SgdStep { lr: 1e-4, momentum: 0.9, wd: 5e-4 });
    tr.step(engine, &x, &g, Loss::Mean, opt)?;
    let stages = tr.profile(engine, &x, &g, Loss::Mean, opt, a.runs)?;
    // Host counters of the last timed step (the first after `profile` may rebuild bind groups
    // that aged out of the cache while the stages ran one by one).
    let (mut dispatches, mut groups) = (0, 0);
    let whole = median_seconds(a.runs, || {
        let before = engine.counters();
        tr.step(engine, &x, &g, Loss::Mean, opt)?;
        let after = engine.counters();
        (dispatches, groups) = (after.dispatches - before.dispatches, after.bind_groups - before.bind_groups);
        Ok::<(), ten::Error>(())
    })?;
    rep.line(format!("training step: batch {n} x 1 x {p} x {p}, median of {} runs", a.runs))?;
    rep.line(format!("{:<34} {:>10} {:>10} {:>10} {:>10}", "stage", "ms", "GFLOP", "GFLOP/s", ""))?;
    let mut fl = 0.0;
    for s in &stages {
        fl += s.flops;
        rep.row(&s.name, s.seconds, (s.flops > 0.0).then_some(s.flops), None)?;
    }
    let fwd: f64 = stages[1..5].iter().map(|s| s.seconds).sum();
    rep.row("whole step (one submission)", whole, Some(fl), None)?;
    rep.line(format!("patches/s: {:.1}; step / forward time: {:.2}", n as f64 / whole, whole / fwd))?;
    rep.line(format!("host: {dispatches} dispatches, {groups} bind groups created in the last step (the rest cached)"))?;
    rep.finish(serde_json::json!({"adapter": engine.describe(), "batch": n, "patch": p, "runs": a.runs,
        "patches_per_second": n as f64 / whole, "step_over_forward": whole / fwd,
        "dispatches_per_step": dispatches, "bind_groups_per_step": groups}))?;
    Ok(ExitCode::SUCCESS)
}

/// Frames per second of the whole batch path (decode, upload, network, read back, encode,
/// atomic write) on `n` synthetic frames, and where the time went.
fn bench_frames(a: &Args, n: usize, lw: usize, lh: usize) -> Result<ExitCode> {
    use ten::batch::{self, Options};
    use ten::Error;
    let runners = frame_runners(a, lw, lh)?;
    let runner = runners.first().ok_or_else(|| Error::Internal("no runner".into()))?;
    if ![8, 16].contains(&a.bits) {
        return Err(Error::Usage(format!("--bits {}: expected 8 or 16", a.bits)));
    }
    let value = |i: usize, x: u32, y: u32| ((x as f32 * 0.11 + i as f32).sin() * (y as f32 * 0.07).cos() * 0.4 + 0.5).clamp(0.0, 1.0);
    if a.raw_stream {
        return bench_stream(a, runner, n, lw, lh, &value);
    }
    let dir = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
    let jobs = synthetic_frames(a, dir.path(), n, lw, lh, &value)?;
    let threads = a.jobs.unwrap_or_else(|| ten::batch::default_jobs(std::thread::available_parallelism().map_or(2, |n| n.get())));
    let opts = Options {
        limits: Default::default(),
        range: ten::imageio::Range::Auto,
        overwrite: true,
        skip_existing: false,
        compare: false,
        colormap: None,
        depth: 2,
        loaders: threads.0,
        savers: threads.1,
        png: a.png,
    };
    // Warm-up on the first frame of each device (pipeline caches, tile workspace), then the
    // timed batch.
    let method = a.method;
    for r in &runners {
        batch::run(|p| r.upscale(p, method), &jobs[..1], &opts, |_| {})?;
    }
    let mut failures = Vec::new();
    let st = batch::run_on(runners.iter().map(|r| move |p: &ten::Plane| r.upscale(p, method)).collect(), &jobs, &opts, |o| {
        if let batch::Status::Failed(e) = &o.status {
            failures.push(e.to_string());
        }
    })?;
    if let Some(e) = failures.first() {
        return Err(Error::Usage(format!("bench frame failed: {e}")));
    }
    frames_report(a, &st, &jobs, &runners, threads, (lw, lh))
}

/// The runners of `bench --frames`, one per adapter of `--adapter` (`0,1`, `all`; the raw
/// stream uses the first), tuned for the frames' size. Models as `enhance --model auto` picks
/// them (`ten::net::select`: each frame's noise picks the model), an untrained model at a scale
/// with none shipped.
fn frame_runners(a: &Args, lw: usize, lh: usize) -> Result<Vec<ten::Runner>> {
    use ten::net::select::{select, ModelChoice, Models, Need};
    use ten::{Device, Error};
    let need = Need::Factor(ten::Factor::int(a.scale as usize));
    let models = match select(None, need, &ModelChoice::Auto) {
        Ok(m) => m,
        Err(Error::Usage(_)) => Models {
            main: Weights::he_init(a.scale, 1),
            noisy: None,
            main_name: "he-init".into(),
            noisy_name: None,
            strategy: Default::default(),
            noisy_strategy: Default::default(),
        },
        Err(e) => return Err(e),
    };
    let runners = super::runners(Device::Gpu, &a.adapter, &models, ten::runner::DEFAULT_BUDGET_MIB << 20, false)?;
    let runners: Vec<ten::Runner> = runners.into_iter().map(|r| r.with_conv(a.conv)).collect();
    if a.method.uses_network() {
        for r in &runners {
            super::report_tune(r.tune(a.tune.mode, lw * a.scale as usize, lh * a.scale as usize)?, a.json);
        }
    }
    Ok(runners)
}

/// `n` synthetic `--bits` PNG frames in `dir` and their jobs (outputs in `dir/out`).
fn synthetic_frames(
    a: &Args,
    dir: &std::path::Path,
    n: usize,
    lw: usize,
    lh: usize,
    value: &dyn Fn(usize, u32, u32) -> f32,
) -> Result<Vec<ten::batch::Job>> {
    use ten::Error;
    let out = dir.join("out");
    std::fs::create_dir(&out).map_err(|e| Error::io(&out, e))?;
    let mut jobs = Vec::new();
    for i in 0..n.max(1) {
        let f = dir.join(format!("f{i:04}.png"));
        let saved = if a.bits == 16 {
            image::ImageBuffer::<image::Luma<u16>, _>::from_fn(lw as u32, lh as u32, |x, y| {
                image::Luma([(value(i, x, y) * 65535.0) as u16])
            })
            .save(&f)
        } else {
            image::GrayImage::from_fn(lw as u32, lh as u32, |x, y| image::Luma([(value(i, x, y) * 255.0) as u8])).save(&f)
        };
        saved.map_err(|e| Error::image(&f, e.to_string()))?;
        jobs.push(ten::batch::Job { input: f, output: out.join(format!("f{i:04}.png")) });
    }
    Ok(jobs)
}

/// The table and JSON of `bench --frames`: per-frame stage times, rates, output size, devices.
fn frames_report(
    a: &Args,
    st: &ten::batch::Stats,
    jobs: &[ten::batch::Job],
    runners: &[ten::Runner],
    threads: (usize, usize),
    (lw, lh): (usize, usize),
) -> Result<ExitCode> {
    let runner = runners.first().ok_or_else(|| ten::Error::Internal("no runner".into()))?;
    let mut rep = Report { json: a.json, rows: Vec::new() };
    let k = jobs.len() as f64;
    let (ow, oh) = runner.out_size(lw, lh);
    let fl = TEN.iter().map(|l| Conv2dShape::new(1, oh, ow, l.f).flops()).sum::<f64>();
    // Bicubic alone: no network FLOPs to rate; the self-ensemble runs the network eight times.
    let fl = match a.method {
        ten::runner::Method::Ten => Some(fl),
        ten::runner::Method::TenX8 => Some(fl * f64::from(ten::dihedral::COUNT)),
        ten::runner::Method::Bicubic => None,
    };
    rep.line(format!(
        "batch of {} {}-bit PNG frames {lw}x{lh} -> x{}, {:?} (loaders:savers {}:{}, {} compute thread{})",
        jobs.len(),
        a.bits,
        a.scale,
        a.method,
        threads.0,
        threads.1,
        runners.len(),
        if runners.len() == 1 { "" } else { "s, one per device" }
    ))?;
    rep.line(format!("{:<34} {:>10} {:>10} {:>10} {:>10}", "per frame", "ms", "GFLOP", "GFLOP/s", ""))?;
    rep.row("load (read + decode), busy", st.load.as_secs_f64() / k, None, None)?;
    rep.row("compute (upload, network, read)", st.compute.as_secs_f64() / k, fl, None)?;
    rep.row("save (encode + atomic write), busy", st.save.as_secs_f64() / k, None, None)?;
    rep.row("wall (pipelined)", st.wall.as_secs_f64() / k, fl, None)?;
    let serial = (st.load + st.compute + st.save).as_secs_f64() / k;
    let bytes: u64 = jobs.iter().filter_map(|j| std::fs::metadata(&j.output).ok()).map(|m| m.len()).sum();
    rep.line(format!(
        "output: {:.0} bytes per frame (--png {:?}; synthetic frames, see docs/performance.md for photos)",
        bytes as f64 / k,
        a.png
    ))?;
    rep.line(format!(
        "frames/s: {:.2} pipelined (stages one after another would give {:.2}); GPU queue idle {:.1}% of the run",
        st.frames_per_second(),
        1.0 / serial,
        100.0 * st.gpu_idle_share()
    ))?;
    let wall = st.wall.as_secs_f64().max(1e-9);
    if runners.len() > 1 {
        for (i, (r, d)) in runners.iter().zip(&st.devices).enumerate() {
            rep.line(format!(
                "device {i}: {} frames, {:.2} frames/s, compute busy {:.1} s ({})",
                d.frames,
                d.frames as f64 / wall,
                d.compute.as_secs_f64(),
                r.describe()
            ))?;
        }
    }
    let devices: Vec<serde_json::Value> = runners
        .iter()
        .zip(&st.devices)
        .map(|(r, d)| serde_json::json!({"device": r.describe(), "frames": d.frames, "frames_per_second": d.frames as f64 / wall}))
        .collect();
    rep.finish(
        serde_json::json!({"adapter": runner.describe(), "devices": devices, "frames": jobs.len(), "input_width": lw, "input_height": lh,
        "bits": a.bits, "method": format!("{:?}", a.method).to_lowercase(), "loaders": threads.0, "savers": threads.1,
        "scale": a.scale, "frames_per_second": st.frames_per_second(), "serial_frames_per_second": 1.0 / serial,
        "gpu_idle_share": st.gpu_idle_share(), "png": format!("{:?}", a.png).to_lowercase(), "output_bytes_per_frame": bytes as f64 / k}),
    )?;
    Ok(ExitCode::SUCCESS)
}

/// `--frames N --raw-stream`: N synthetic frames as one in-memory raw stream through
/// `ten::stream` (read and map, upscale, quantise and write to a sink): the stream path's rate.
fn bench_stream(
    a: &Args,
    runner: &ten::Runner,
    n: usize,
    lw: usize,
    lh: usize,
    value: &dyn Fn(usize, u32, u32) -> f32,
) -> Result<ExitCode> {
    use ten::stream::{PixFmt, RawSpec, StreamOptions, StreamRange};
    let fmt = if a.bits == 16 { PixFmt::Gray16le } else { PixFmt::Gray8 };
    let mut bytes = Vec::with_capacity(n * lw * lh * fmt.bytes());
    for i in 0..n.max(1) {
        for y in 0..lh as u32 {
            for x in 0..lw as u32 {
                match fmt {
                    PixFmt::Gray8 => bytes.push((value(i, x, y) * 255.0) as u8),
                    PixFmt::Gray16le => bytes.extend_from_slice(&((value(i, x, y) * 65535.0) as u16).to_le_bytes()),
                }
            }
        }
    }
    let o = StreamOptions { spec: RawSpec { w: lw, h: lh, fmt }, range: StreamRange::Running, out: runner.out_size(lw, lh), depth: 2 };
    let first = bytes[..lw * lh * fmt.bytes()].to_vec();
    // Warm-up on one frame, then the timed stream.
    ten::stream::run("bench", std::io::Cursor::new(first), std::io::sink(), o, |p| runner.upscale(p, a.method))?;
    let mut compute = std::time::Duration::ZERO;
    let t0 = Instant::now();
    let st = ten::stream::run("bench", std::io::Cursor::new(bytes), std::io::sink(), o, |p| {
        let t = Instant::now();
        let r = runner.upscale(p, a.method);
        compute += t.elapsed();
        r
    })?;
    let wall = t0.elapsed().as_secs_f64();
    let k = st.frames.max(1) as f64;
    let mut rep = Report { json: a.json, rows: Vec::new() };
    rep.line(format!(
        "raw stream of {} {}-bit frames {lw}x{lh} -> x{}, {:?} (read, compute, write on three threads)",
        st.frames, a.bits, a.scale, a.method
    ))?;
    rep.line(format!("{:<34} {:>10} {:>10} {:>10} {:>10}", "per frame", "ms", "GFLOP", "GFLOP/s", ""))?;
    rep.row("compute (upload, kernels, read)", compute.as_secs_f64() / k, None, None)?;
    rep.row("wall (pipelined)", wall / k, None, None)?;
    rep.line(format!("frames/s: {:.2}; compute busy {:.1}% of the run", k / wall, 100.0 * compute.as_secs_f64() / wall))?;
    rep.finish(serde_json::json!({"adapter": runner.describe(), "frames": st.frames, "input_width": lw, "input_height": lh,
        "bits": a.bits, "method": format!("{:?}", a.method).to_lowercase(), "raw_stream": true, "frames_per_second": k / wall}))?;
    Ok(ExitCode::SUCCESS)
}
