//! Batch enhancement as a three-stage pipeline: loader threads read and decode, one compute thread
//! per device runs the network, saver threads assemble, encode and write.
//! Bounded queues between the stages (like `-j load:proc:save` in the ncnn tools) keep at most
//! `depth` frames waiting on each side, so memory stays bounded and the GPU is fed while the
//! previous frame is encoded and the next one decoded.
//!
//! Results come back in input order (several loaders and savers, see [`run`]). Every job ends as
//! done, skipped, failed or (after a stop request, `util::interrupt`) not started; a failure
//! never stops the batch and never leaves a partial output
//! (writes are atomic, see [`crate::util::atomic`]).

use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use crate::image::imageio::{self, Frame, LoadLimits, Range};
use crate::image::plane::Plane;
use crate::image::render::{compare, Colormap};
use crate::net::select::Strategy;

pub use crate::io::outputs::Job;

impl Job {
    fn stdin(&self) -> bool {
        self.input.as_os_str() == "-"
    }
    fn stdout(&self) -> bool {
        self.output.as_os_str() == "-"
    }
}

#[derive(Clone, Debug)]
pub struct Options {
    pub limits: LoadLimits,
    pub range: Range,
    pub overwrite: bool,
    pub skip_existing: bool,
    /// Also write `OUT_STEM.compare.png` (bicubic | TEN).
    pub compare: bool,
    /// Also write `OUT_STEM.<map>.png`.
    pub colormap: Option<Colormap>,
    /// Frames that may wait in each queue between two stages (>= 1).
    pub depth: usize,
    /// Loader (read and decode) and saver (encode and write) threads (>= 1 each).
    pub loaders: usize,
    pub savers: usize,
    /// PNG encoder effort for PNG outputs (standard output included).
    pub png: imageio::PngLevel,
}

/// Default loader and saver threads for `cores` CPU cores: the compute thread keeps one core,
/// and encoding a PNG costs about 7x its decoding, so savers get most of the rest. 2 cores:
/// 1:1; 8 cores: 1:6; 16 cores: 2:13.
pub fn default_jobs(cores: usize) -> (usize, usize) {
    let spare = cores.saturating_sub(1).max(1);
    let loaders = (spare / 6).clamp(1, 4);
    (loaders, spare.saturating_sub(loaders).clamp(1, 16))
}

/// Parses `--jobs LOAD:SAVE` (each 1..=64).
pub fn parse_jobs(s: &str) -> std::result::Result<(usize, usize), String> {
    let bad = || format!("{s:?} is not LOAD:SAVE with each in 1..=64, e.g. 2:4");
    let (l, sv) = s.split_once(':').ok_or_else(bad)?;
    let (l, sv): (usize, usize) = (l.trim().parse().map_err(|_| bad())?, sv.trim().parse().map_err(|_| bad())?);
    if (1..=64).contains(&l) && (1..=64).contains(&sv) {
        Ok((l, sv))
    } else {
        Err(bad())
    }
}

#[derive(Debug)]
pub enum Status {
    /// Written; output size, the seconds the network took on it, the compute device (its index
    /// in [`run_on`]'s enhancers) and the model the enhancer reports it ran ([`Enhanced`]).
    Done {
        width: usize,
        height: usize,
        compute_seconds: f64,
        device: usize,
        model: Option<&'static str>,
        /// The enhancer measured the frame noisy ([`Enhanced::measured_noisy`]).
        measured_noisy: bool,
        /// The noise the enhancer measured in the frame ([`Enhanced::noise`]).
        noise: Option<f64>,
        /// How the model served the frame's size ([`Enhanced::strategy`]).
        strategy: Option<Strategy>,
    },
    /// `--skip-existing` and the output was there.
    Skipped,
    Failed(Error),
    /// Not started: a stop was requested (`util::interrupt`, SIGTERM or SIGINT) before its turn.
    Interrupted,
}

/// What an enhancer returns: the upscaled luma plane and, where the enhancer chooses between
/// models per frame (`--model auto`), a label for the one it ran, reported per file; and whether
/// it measured the frame noisy, so that a caller counts only frames that were written.
#[derive(Debug)]
pub struct Enhanced {
    pub plane: Plane,
    pub model: Option<&'static str>,
    pub measured_noisy: bool,
    /// The noise sigma measured in the low-resolution frame (8-bit levels), where the enhancer
    /// measured it (`--model auto` decides by it).
    pub noise: Option<f64>,
    /// How the model served the frame's size (`Runner::strategy_of`), where the enhancer ran
    /// one.
    pub strategy: Option<Strategy>,
}

impl From<Plane> for Enhanced {
    fn from(plane: Plane) -> Self {
        Enhanced { plane, model: None, measured_noisy: false, noise: None, strategy: None }
    }
}

#[derive(Debug)]
pub struct Outcome {
    pub index: usize,
    pub job: Job,
    pub status: Status,
}

/// Where the time went: `compute` is the time the network stage was busy (upload, dispatches,
/// read-back), so `1 - compute / wall` is the share of the run the GPU queue sat idle.
#[derive(Clone, Debug, Default)]
pub struct Stats {
    pub done: usize,
    pub skipped: usize,
    pub failed: usize,
    /// Jobs never started because a stop was requested.
    pub interrupted: usize,
    pub wall: Duration,
    pub compute: Duration,
    pub load: Duration,
    pub save: Duration,
    /// Per compute device (in the order given to [`run_on`]): frames it enhanced and its busy
    /// time.
    pub devices: Vec<DeviceStats>,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct DeviceStats {
    pub frames: usize,
    pub compute: Duration,
}

impl Stats {
    pub fn frames_per_second(&self) -> f64 {
        self.done as f64 / self.wall.as_secs_f64().max(1e-9)
    }
    /// Share of the wall time the compute stage was not running (0 = always busy).
    pub fn gpu_idle_share(&self) -> f64 {
        (1.0 - self.compute.as_secs_f64() / self.wall.as_secs_f64().max(1e-9)).clamp(0.0, 1.0)
    }
}

/// A job on its way through the stages; `Err` jobs skip the later stages.
struct Item<T> {
    index: usize,
    job: Job,
    data: std::result::Result<T, Status>,
}

/// Checks done before any work, so a job that cannot be written costs no decode or compute.
fn precheck(job: &Job, o: &Options) -> std::result::Result<(), Status> {
    if job.stdout() {
        return Ok(());
    }
    let out = &job.output;
    if o.skip_existing && out.exists() {
        return Err(Status::Skipped);
    }
    let fail = |e| Err(Status::Failed(e));
    crate::util::atomic::refuse_existing(out, o.overwrite).map_err(Status::Failed)?;
    if !job.stdin() && out.canonicalize().ok().is_some_and(|c| job.input.canonicalize().ok() == Some(c)) {
        return fail(Error::Usage(format!("{}: output would overwrite the input", out.display())));
    }
    imageio::format_for(out).map(|_| ()).map_err(Status::Failed)
}

fn load(job: &Job, o: &Options) -> Result<Frame> {
    if job.stdin() {
        let mut buf = Vec::new();
        std::io::Read::read_to_end(&mut std::io::stdin(), &mut buf).map_err(|e| Error::io("<stdin>", e))?;
        imageio::load_bytes(&buf, Path::new("<stdin>"), o.limits, o.range)
    } else {
        imageio::load(&job.input, o.limits, o.range)
    }
}

fn save(job: &Job, o: &Options, frame: &Frame, luma: Plane) -> Result<()> {
    let out = &job.output;
    if !job.stdout() {
        let side = |suffix: &str| crate::io::outputs::side_output(out, suffix);
        let write =
            |path: PathBuf, img: image::RgbImage| imageio::save_png(&path, &image::DynamicImage::ImageRgb8(img), o.overwrite, o.png);
        if o.compare {
            let bic = frame.luma.resize(luma.w, luma.h);
            write(side("compare"), compare(&[("BICUBIC", &bic), ("TEN", &luma)], o.colormap.unwrap_or(Colormap::Gray)))?;
        }
        if let Some(m) = o.colormap {
            write(side(m.name()), m.render(&luma))?;
        }
    }
    let result = imageio::assemble(frame, luma);
    if job.stdout() {
        let png = imageio::encode_png(&result, o.png)?;
        let mut so = std::io::stdout().lock();
        std::io::Write::write_all(&mut so, &png).and_then(|_| std::io::Write::flush(&mut so)).map_err(|e| Error::io("<stdout>", e))
    } else {
        imageio::save(out, &result, o.overwrite, o.png)
    }
}

/// Runs every job through load -> `enhance` (an upscaler of the luma plane, e.g.
/// [`crate::Runner::enhance`]) -> save; `report` sees each outcome in input order, as soon as it
/// and every earlier one are final. One device: [`run_on`] with one enhancer.
pub fn run(
    enhance: impl FnMut(&Plane) -> Result<Plane> + Send,
    jobs: &[Job],
    o: &Options,
    report: impl FnMut(&Outcome) + Send,
) -> Result<Stats> {
    run_on(vec![enhance], jobs, o, report)
}

/// [`run`] with one compute thread per enhancer (one per device): each takes the next loaded
/// frame as it becomes free, so a faster device enhances more frames; the reporter puts the
/// outcomes back in input order. A failing enhancer fails its own frames only.
///
/// `o.loaders` loader threads and `o.savers` saver threads share the work round-robin: job i is
/// loaded by loader i % L and saved by saver i % S; compute threads take frames in input order
/// (one at a time, under a lock), so every queue stays bounded by `depth`.
///
/// A stage that panics (a bug in an enhancer, a reporter or here) stops the batch: no stage
/// starts another job, the frames already computed are still saved, and the result is an
/// [`Error::Internal`] naming the stage and its message. Nothing waits on a dead stage: each
/// queue's far end closes when its stage ends, panicking or not.
pub fn run_on<R: Into<Enhanced>, E: FnMut(&Plane) -> Result<R> + Send>(
    enhancers: Vec<E>,
    jobs: &[Job],
    o: &Options,
    report: impl FnMut(&Outcome) + Send,
) -> Result<Stats> {
    let t0 = Instant::now();
    let abort = Abort::default();
    let abort = &abort;
    let mut stats = std::thread::scope(|scope| {
        let (from_loaders, loaders) = spawn_loaders(scope, jobs, o, abort);
        let (otx, outcomes) = sync_channel::<(Outcome, Duration)>(o.depth.max(1) * o.savers.max(1));
        let (to_savers, savers) = spawn_savers(scope, o, &otx, abort);
        drop(otx);
        let reporter = scope.spawn(move || abort.guard("the reporter", || put_in_order(outcomes, jobs.len(), report)).unwrap_or_default());
        // The compute threads own the loaders' queues: when the last one ends, the loaders'
        // sends fail and they end too.
        let feed = std::sync::Arc::new(std::sync::Mutex::new(Feed { next: 0, queues: from_loaders }));
        let computes: Vec<_> = enhancers
            .into_iter()
            .enumerate()
            .map(|(device, enhance)| {
                let (feed, to_savers) = (feed.clone(), to_savers.clone());
                let stage = format!("the compute stage of device {device}");
                scope.spawn(move || {
                    abort.guard(&stage, || compute(device, enhance, &feed, &to_savers, jobs.len(), abort)).unwrap_or_default()
                })
            })
            .collect();
        drop(feed);
        drop(to_savers);
        let devices: Vec<DeviceStats> = computes.into_iter().map(joined).collect();
        let load = loaders.into_iter().map(joined).sum();
        savers.into_iter().for_each(joined);
        let mut st = joined(reporter);
        st.load = load;
        st.compute = devices.iter().map(|d| d.compute).sum();
        st.devices = devices;
        st
    });
    stats.wall = t0.elapsed();
    match abort.why() {
        Some(why) => Err(Error::Internal(format!(
            "batch stopped: {why}; {} outputs were written before it, the others were not (rerun with {} to finish)",
            stats.done,
            crate::error::Setting("Options.skip_existing")
        ))),
        None => Ok(stats),
    }
}

/// The first panic of any stage, and the flag the others stop at.
#[derive(Default)]
struct Abort {
    raised: std::sync::atomic::AtomicBool,
    why: std::sync::Mutex<Option<String>>,
}

impl Abort {
    /// Runs one stage's body; a panic raises the flag (keeping the first message) instead of
    /// unwinding into the scope, which would wait on the other stages.
    fn guard<T>(&self, stage: &str, body: impl FnOnce() -> T) -> Option<T> {
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(body)) {
            Ok(v) => Some(v),
            Err(p) => {
                let msg = p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "a panic without a message".into());
                if let Ok(mut w) = self.why.lock() {
                    w.get_or_insert(format!("{stage} panicked: {msg}"));
                }
                self.raised.store(true, std::sync::atomic::Ordering::SeqCst);
                None
            }
        }
    }
    fn raised(&self) -> bool {
        self.raised.load(std::sync::atomic::Ordering::SeqCst)
    }
    fn why(&self) -> Option<String> {
        self.why.lock().ok().and_then(|w| w.clone())
    }
}

/// A stage's result (its panics are caught by [`Abort::guard`], so a join does not fail).
fn joined<T: Default>(h: std::thread::ScopedJoinHandle<'_, T>) -> T {
    h.join().unwrap_or_default()
}

/// A frame through the network, on its way to a saver.
struct Computed {
    frame: Frame,
    luma: Plane,
    seconds: f64,
    device: usize,
    model: Option<&'static str>,
    measured_noisy: bool,
    noise: Option<f64>,
    strategy: Option<Strategy>,
}

/// The frames the loaders hand on, and where the compute threads take the next one.
struct Feed {
    /// The next index in input order.
    next: usize,
    /// One queue per loader; job i comes from queue i % L.
    queues: Vec<Receiver<Item<Frame>>>,
}

/// `o.loaders` threads; loader k reads jobs k, k + L, ... into its own queue, and returns its
/// busy time.
fn spawn_loaders<'s, 'e>(
    scope: &'s std::thread::Scope<'s, 'e>,
    jobs: &'e [Job],
    o: &'e Options,
    abort: &'e Abort,
) -> (Vec<Receiver<Item<Frame>>>, Vec<std::thread::ScopedJoinHandle<'s, Duration>>) {
    let nl = o.loaders.max(1);
    let mut queues = Vec::new();
    let mut loaders = Vec::new();
    for k in 0..nl {
        let (tx, rx): (SyncSender<Item<Frame>>, Receiver<Item<Frame>>) = sync_channel(o.depth.max(1));
        queues.push(rx);
        loaders.push(scope.spawn(move || {
            abort
                .guard(&format!("loader {k}"), || {
                    let mut busy = Duration::ZERO;
                    for (index, job) in jobs.iter().enumerate().skip(k).step_by(nl) {
                        if abort.raised() {
                            break;
                        }
                        let t = Instant::now();
                        // After a stop request no new input is read: the frames in flight finish.
                        let data = if crate::util::interrupt::requested().is_some() {
                            Err(Status::Interrupted)
                        } else {
                            precheck(job, o).and_then(|_| load(job, o).map_err(Status::Failed))
                        };
                        busy += t.elapsed();
                        if tx.send(Item { index, job: job.clone(), data }).is_err() {
                            break;
                        }
                    }
                    busy
                })
                .unwrap_or_default()
        }));
    }
    (queues, loaders)
}

/// `o.savers` threads; job i is saved by saver i % S, which sends its outcome (and the time
/// it took) to `outcomes`. Savers save what reaches them even after a stage panicked: those
/// frames were computed.
fn spawn_savers<'s, 'e>(
    scope: &'s std::thread::Scope<'s, 'e>,
    o: &'e Options,
    outcomes: &SyncSender<(Outcome, Duration)>,
    abort: &'e Abort,
) -> (Vec<SyncSender<Item<Computed>>>, Vec<std::thread::ScopedJoinHandle<'s, ()>>) {
    let mut queues = Vec::new();
    let mut savers = Vec::new();
    for k in 0..o.savers.max(1) {
        let (tx, rx): (SyncSender<Item<Computed>>, Receiver<Item<Computed>>) = sync_channel(o.depth.max(1));
        let otx = outcomes.clone();
        queues.push(tx);
        savers.push(scope.spawn(move || {
            abort.guard(&format!("saver {k}"), || {
                for it in rx {
                    let t = Instant::now();
                    let status = match it.data {
                        Ok(c) => {
                            let (width, height) = (c.luma.w, c.luma.h);
                            match save(&it.job, o, &c.frame, c.luma) {
                                Ok(()) => Status::Done {
                                    width,
                                    height,
                                    compute_seconds: c.seconds,
                                    device: c.device,
                                    model: c.model,
                                    measured_noisy: c.measured_noisy,
                                    noise: c.noise,
                                    strategy: c.strategy,
                                },
                                Err(e) => Status::Failed(e),
                            }
                        }
                        Err(st) => st,
                    };
                    if otx.send((Outcome { index: it.index, job: it.job, status }, t.elapsed())).is_err() {
                        break;
                    }
                }
            });
        }));
    }
    (queues, savers)
}

/// The reporter: puts the savers' outcomes back in input order (several compute threads may
/// finish out of order), hands each to `report` and counts them.
fn put_in_order(outcomes: Receiver<(Outcome, Duration)>, n: usize, mut report: impl FnMut(&Outcome)) -> Stats {
    let mut st = Stats::default();
    let mut waiting = std::collections::BTreeMap::new();
    let mut next = 0;
    for (out, busy) in outcomes {
        st.save += busy;
        waiting.insert(out.index, out);
        while let Some(out) = waiting.remove(&next) {
            tally(&mut st, &out);
            report(&out);
            next += 1;
        }
        if next == n {
            break;
        }
    }
    // After a stage stopped the batch, outcomes behind a missing one still count (and are
    // reported): their outputs were written.
    for out in waiting.into_values() {
        tally(&mut st, &out);
        report(&out);
    }
    st
}

/// Counts one outcome in `st`.
fn tally(st: &mut Stats, out: &Outcome) {
    match out.status {
        Status::Done { .. } => st.done += 1,
        Status::Skipped => st.skipped += 1,
        Status::Failed(_) => st.failed += 1,
        Status::Interrupted => st.interrupted += 1,
    }
}

/// One compute thread: the next frame in input order goes to whichever is free.
fn compute<R: Into<Enhanced>>(
    device: usize,
    mut enhance: impl FnMut(&Plane) -> Result<R>,
    feed: &std::sync::Mutex<Feed>,
    to_savers: &[SyncSender<Item<Computed>>],
    n: usize,
    abort: &Abort,
) -> DeviceStats {
    let mut dev = DeviceStats::default();
    while !abort.raised() {
        let it = {
            let Ok(mut g) = feed.lock() else { break };
            let i = g.next;
            if i >= n {
                break;
            }
            g.next += 1;
            let nl = g.queues.len();
            let Ok(it) = g.queues[i % nl].recv() else { break };
            it
        };
        let data = it.data.and_then(|frame| {
            let t = Instant::now();
            let r = enhance(&frame.luma);
            let dt = t.elapsed();
            dev.compute += dt;
            dev.frames += r.is_ok() as usize;
            r.map(|e| {
                let e = e.into();
                Computed {
                    frame,
                    luma: e.plane,
                    seconds: dt.as_secs_f64(),
                    device,
                    model: e.model,
                    measured_noisy: e.measured_noisy,
                    noise: e.noise,
                    strategy: e.strategy,
                }
            })
            .map_err(Status::Failed)
        });
        if to_savers[it.index % to_savers.len()].send(Item { index: it.index, job: it.job, data }).is_err() {
            break;
        }
    }
    dev
}
