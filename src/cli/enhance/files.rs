//! `ten enhance` over image files: which files (inputs, folders, `--shard`), where each goes,
//! the batch pipeline (`ten::batch`), and the report: a line per file (or `--json`), a summary,
//! the `--manifest` lines.

use std::path::PathBuf;
use std::process::ExitCode;

use ten::batch::{self, Job, Outcome, Stats, Status};
use ten::imageio::{self, LoadLimits, Range};
use ten::io::outputs::{self, Layout, Sides};
use ten::io::shard::Shard;
use ten::net::select::Models;
use ten::stream::StreamRange;
use ten::{Error, Result, Runner};

use super::{collect_inputs, unserved_warning, Args};

/// The batch: `weights` over the files of `a`; `unserved`: frames that measure noisy have no
/// model for noisy frames (the run warns).
pub(super) fn run(a: &Args, weights: Models, unserved: bool) -> Result<ExitCode> {
    let target = a.geometry.target();
    let mut plan = Plan::new(a)?;
    // One runner per adapter of --adapter (`0,1`, `all`): frames go to whichever is free.
    let runners = crate::cli::runners(a.device, &a.adapter, &weights, a.memory_budget << 20, a.quiet)?
        .into_iter()
        .map(|r| crate::cli::finish_runner(r, target, a.paper_exact, a.conv, a.downscale))
        .collect::<Result<Vec<_>>>()?;
    if a.method.uses_network() {
        // Tuned for the first input's size (the nearest tuned size serves the others).
        let (w, h) = plan
            .files
            .iter()
            .find_map(|f| image::image_dimensions(f).ok())
            .map_or((640, 512), |(w, h)| target.out_size(w as usize, h as usize));
        for r in &runners {
            crate::cli::report_tune(r.tune(a.tune.mode, w, h)?, a.quiet);
        }
    }
    let jobs = std::mem::take(&mut plan.jobs);
    let method = a.method;
    // With --model auto each frame's measured noise picks its model: each file's record names
    // it, and the summary says how many of the written frames went to the model for noisy
    // frames (or, at a scale without one, how many measured noisy).
    let auto = method.uses_network() && runners.first().is_some_and(|r| r.has_noisy());
    let compute = runners
        .iter()
        .map(|r| {
            move |p: &ten::Plane| {
                // Measured once: what the choice goes by and the report says (a few ms against
                // the network's time).
                let sigma = (auto || unserved).then(|| ten::degrade::noise_sigma(p));
                let noisy = auto && sigma.zip(r.noisy_from()).is_some_and(|(s, from)| s >= from);
                let plane = r.upscale_by(p, method, noisy)?;
                let strategy = method
                    .uses_network()
                    .then(|| r.target().checked_resize(p.w, p.h).ok().map(|out| r.strategy_of((p.w, p.h), out, noisy)))
                    .flatten();
                let measured_noisy = unserved && sigma.is_some_and(|s| s >= ten::runner::NOISY_FROM);
                let model = auto.then_some(if noisy { "noisy" } else { "clean" });
                Ok(batch::Enhanced { plane, model, measured_noisy, noise: sigma, strategy })
            }
        })
        .collect();
    let mut report = Report::new(a, plan.manifest.take(), &weights, &runners, jobs.len());
    let stats = batch::run_on(compute, &jobs, &options(a, plan.range), |o| report.record(o))?;
    report.finish(a, &stats, &runners, auto, plan.share.as_ref())
}

/// Which files a batch reads and how its output is named, checked before any work.
struct Plan {
    files: Vec<PathBuf>,
    /// Each file and its output, planned (collisions refused) before any work.
    jobs: Vec<Job>,
    share: Option<Share>,
    range: Range,
    manifest: Option<ten::io::manifest::Manifest>,
}

impl Plan {
    fn new(a: &Args) -> Result<Plan> {
        let range = match a.range {
            StreamRange::Full => Range::Full,
            StreamRange::Running => Range::Auto,
            StreamRange::Fixed { .. } => return Err(Error::Usage("--range fixed:LO:HI applies to --raw streams only".into())),
        };
        let stdin = a.inputs.len() == 1 && a.inputs[0].as_os_str() == "-";
        let keyed = if stdin { vec![(a.inputs[0].clone(), a.inputs[0].clone())] } else { collect_inputs(&a.inputs)? };
        let of = keyed.len();
        let shard = a.shard.as_deref().map(|spec| Shard::parse(spec, |k| std::env::var(k).ok())).transpose()?;
        let takes: Vec<bool> = keyed.iter().map(|(_, rel)| shard.is_none_or(|s| s.takes(rel))).collect();
        let all: Vec<PathBuf> = keyed.into_iter().map(|(f, _)| f).collect();
        let files: Vec<PathBuf> = all.iter().zip(&takes).filter(|(_, &t)| t).map(|(f, _)| f.clone()).collect();
        let share = shard.map(|shard| Share { shard, inputs: files.len(), of });
        let to_stdout = a.output.as_os_str() == "-";
        if a.manifest.is_some() && (stdin || to_stdout) {
            return Err(Error::Usage("--manifest records files: not with - (standard input or output)".into()));
        }
        let single = stdin || (files.len() == 1 && a.inputs.len() == 1 && !a.inputs[0].is_dir() && !a.output.is_dir());
        if single && !to_stdout {
            // A one-file run names its output: an extension ten cannot write is a usage error,
            // found before any work.
            imageio::format_for(&a.output).map_err(|e| Error::Usage(format!("-o {e}")))?;
        }
        if to_stdout && (!single || a.json) {
            return Err(Error::Usage("-o - (standard output) takes exactly one input and no --json".into()));
        }
        let jobs = if single {
            files.iter().map(|f| Job { input: f.clone(), output: a.output.clone() }).collect()
        } else {
            let layout = if a.keep_tree { Layout::KeepTree } else { Layout::Flat };
            let sides = Sides { compare: a.compare, colormap: a.colormap.map(|m| m.name()) };
            // Planned over every input, not only this shard's: each task of a job array refuses
            // the same collisions, so none writes over another's output.
            let planned = outputs::plan(&all, &a.output, layout, sides)?;
            let jobs: Vec<Job> = planned.into_iter().zip(&takes).filter(|(_, &t)| t).map(|(j, _)| j).collect();
            std::fs::create_dir_all(&a.output).map_err(|e| Error::io(&a.output, e))?;
            for dir in jobs.iter().filter_map(|j| j.output.parent()).collect::<std::collections::BTreeSet<_>>() {
                std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
            }
            jobs
        };
        let manifest = a.manifest.as_deref().map(ten::io::manifest::Manifest::open).transpose()?;
        Ok(Plan { files, jobs, share, range, manifest })
    }
}

/// The pipeline's options from the arguments.
fn options(a: &Args, range: Range) -> batch::Options {
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    let threads = a.jobs.unwrap_or_else(|| batch::default_jobs(cores));
    batch::Options {
        limits: LoadLimits { max_pixels: a.max_pixels },
        range,
        overwrite: a.overwrite,
        skip_existing: a.skip_existing,
        compare: a.compare,
        colormap: a.colormap,
        depth: a.queue as usize,
        loaders: threads.0,
        savers: threads.1,
        png: a.png,
    }
}

/// `--shard`: the shard, its share of the inputs and how many there were.
struct Share {
    shard: Shard,
    inputs: usize,
    of: usize,
}

/// The names and hashes of the models a run may use, for its manifest lines.
struct ModelNames {
    clean: (String, String),
    noisy: Option<(String, String)>,
}

impl ModelNames {
    fn new(m: &Models) -> ModelNames {
        let hash = ten::io::manifest::model_hash;
        ModelNames {
            clean: (m.main_name.clone(), hash(&m.main)),
            noisy: m.noisy.as_ref().zip(m.noisy_name.as_ref()).map(|(n, name)| (format!("{name} for noisy frames"), hash(n))),
        }
    }
}

/// One manifest line for a written output (docs/cluster.md).
fn manifest_entry(
    job: &Job,
    label: Option<&str>,
    models: &ModelNames,
    seconds: f64,
    device: &str,
    target: ten::Target,
) -> Result<serde_json::Value> {
    let file_hash = ten::io::manifest::file_hash;
    let (name, hash) = match (label, &models.noisy) {
        (Some("noisy"), Some(n)) => n,
        _ => &models.clean,
    };
    Ok(serde_json::json!({
        "input": job.input.display().to_string(), "input_hash": file_hash(&job.input)?,
        "output": job.output.display().to_string(), "output_hash": file_hash(&job.output)?,
        "model": name, "model_hash": hash, "scale": target_json(target), "device": device, "ms": seconds * 1e3,
    }))
}

/// The target as the manifest records it: a whole factor as a number (as it always was), any
/// other factor as a float, an output size as text.
fn target_json(t: ten::Target) -> serde_json::Value {
    match t {
        ten::Target::Factor(f) => f.integer().map_or_else(|| f.value().into(), |s| s.into()),
        other => other.to_string().into(),
    }
}

/// What a batch reports as its outcomes come in: a line per file (through the progress bar
/// where there is one), the JSON records, the manifest lines, the noisy-frame counts.
struct Report {
    bar: Option<indicatif::ProgressBar>,
    quiet: bool,
    json: bool,
    several: bool,
    jobs: usize,
    target: ten::Target,
    manifest: Option<ten::io::manifest::Manifest>,
    model_names: ModelNames,
    /// How the main model and the one for noisy frames serve the factor (`direct`,
    /// `native x3 + area`); each file's record says how its own size was served. No model for
    /// noisy frames: null.
    strategy: String,
    noisy_strategy: Option<String>,
    downscale: ten::net::select::Downscale,
    describe: Vec<String>,
    records: Vec<serde_json::Value>,
    failed: Vec<PathBuf>,
    /// Written frames that went to the model for noisy frames, and that measured noisy with no
    /// such model. Counted as outcomes come in, so that a frame whose write failed is not.
    noisy_frames: usize,
    without_model: usize,
    manifest_error: Option<Error>,
}

impl Report {
    fn new(a: &Args, manifest: Option<ten::io::manifest::Manifest>, weights: &Models, runners: &[Runner], jobs: usize) -> Report {
        let bar = (!a.quiet && jobs > 1 && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
            let b = indicatif::ProgressBar::new(jobs as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} images {per_sec} eta {eta} {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        });
        Report {
            bar,
            quiet: a.quiet,
            json: a.json,
            several: runners.len() > 1,
            target: a.geometry.target(),
            manifest,
            jobs,
            model_names: ModelNames::new(weights),
            strategy: weights.strategy.name(a.downscale),
            noisy_strategy: weights.noisy.is_some().then(|| weights.noisy_strategy.name(a.downscale)),
            downscale: a.downscale,
            describe: runners.iter().map(|r| r.describe()).collect(),
            records: Vec::new(),
            failed: Vec::new(),
            noisy_frames: 0,
            without_model: 0,
            manifest_error: None,
        }
    }

    fn say(&self, m: String) {
        match &self.bar {
            Some(b) => b.println(m),
            None => errln!("{m}"),
        }
    }

    fn record(&mut self, o: &Outcome) {
        let (input, output) = (o.job.input.display().to_string(), o.job.output.display().to_string());
        let record = match &o.status {
            Status::Done { width, height, compute_seconds, device, model, measured_noisy, noise, strategy } => {
                self.noisy_frames += usize::from(*model == Some("noisy"));
                self.without_model += usize::from(*measured_noisy);
                if let Some(m) = &self.manifest {
                    let entry = manifest_entry(&o.job, *model, &self.model_names, *compute_seconds, &self.describe[*device], self.target);
                    if let Err(e) = entry.and_then(|r| m.append(&r)) {
                        self.say(format!("error: {e}"));
                        self.manifest_error.get_or_insert(e);
                    }
                }
                if !self.quiet && !self.json {
                    let on = if self.several { format!(", device {device}") } else { String::new() };
                    let by = model.map(|m| format!(", {m} model")).unwrap_or_default();
                    self.say(format!("ok {input} -> {output} ({width}x{height}, {compute_seconds:.2} s{on}{by})"));
                }
                let mut r = serde_json::json!({"input": input, "output": output, "status": "ok", "width": width, "height": height,
                                               "seconds": compute_seconds, "device": device});
                if let Some(m) = model {
                    r["model"] = (*m).into();
                }
                if let Some(st) = strategy {
                    r["strategy"] = st.name(self.downscale).into();
                }
                if let Some(n) = noise {
                    r["noise_sigma_levels"] = (*n).into();
                }
                r
            }
            Status::Skipped => serde_json::json!({"input": input, "output": output, "status": "skipped"}),
            Status::Interrupted => serde_json::json!({"input": input, "output": output, "status": "interrupted"}),
            Status::Failed(e) => {
                self.say(format!("error: {e}"));
                self.failed.push(o.job.input.clone());
                serde_json::json!({"input": input, "status": "failed", "error": e.to_string()})
            }
        };
        self.records.push(record);
        if let Some(b) = &self.bar {
            b.inc(1);
        }
    }

    /// The JSON document, the summary and the warnings; the exit code.
    fn finish(self, a: &Args, stats: &Stats, runners: &[Runner], auto: bool, share: Option<&Share>) -> Result<ExitCode> {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        if a.json {
            let doc = serde_json::json!({"files": self.records, "summary": self.summary_json(stats, runners, share)});
            // The images are written: a closed stdout only cuts the report short (see cli::out).
            crate::cli::out::tolerate_closed(outln!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default()))?;
        }
        if self.jobs > 1 || stats.skipped > 0 {
            self.summary_lines(stats, runners);
        }
        if auto && stats.done > 0 && !a.quiet && !a.json {
            errln!(
                "model: the model for noisy frames took {} of {} frames (measured noise sigma >= {} levels; --model clean|noisy forces one)",
                self.noisy_frames,
                stats.done,
                ten::runner::NOISY_FROM
            );
        }
        if self.without_model > 0 && !a.quiet && !a.json {
            errln!("warning: {}", unserved_warning(&format!("{} of {} frames measure", self.without_model, stats.done), a.geometry.need()));
        }
        if let Some(e) = self.manifest_error {
            return Err(e);
        }
        if let Some(code) = crate::cli::signals::stopped() {
            errln!(
                "stopped by a signal: {} done, {} not started (rerun with --skip-existing to finish); nothing partial was written",
                stats.done,
                stats.interrupted
            );
            return Ok(code);
        }
        Ok(if stats.failed == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
    }

    fn summary_json(&self, stats: &Stats, runners: &[Runner], share: Option<&Share>) -> serde_json::Value {
        let secs = stats.wall.as_secs_f64();
        serde_json::json!({"done": stats.done, "failed": stats.failed, "skipped": stats.skipped, "interrupted": stats.interrupted, "seconds": secs,
            "images_per_second": stats.frames_per_second(), "gpu_idle_share": stats.gpu_idle_share(),
            "compute_seconds": stats.compute.as_secs_f64(), "load_seconds": stats.load.as_secs_f64(),
            "save_seconds": stats.save.as_secs_f64(),
            "noisy_model_frames": self.noisy_frames, "strategy": self.strategy, "noisy_strategy": self.noisy_strategy,
            "shard": share.map(|s| serde_json::json!({"index": s.shard.index, "count": s.shard.count,
                     "source": s.shard.source.name(), "inputs": s.inputs, "of": s.of})),
            "noisy_frames_without_model": self.without_model,
            "device": runners.first().map(|r| r.describe()),
            "devices": runners.iter().zip(&stats.devices).map(|(r, d)| serde_json::json!({
                "device": r.describe(), "frames": d.frames, "compute_seconds": d.compute.as_secs_f64(),
                "images_per_second": d.frames as f64 / secs.max(1e-9)})).collect::<Vec<_>>()})
    }

    fn summary_lines(&self, stats: &Stats, runners: &[Runner]) {
        let secs = stats.wall.as_secs_f64();
        errln!(
            "summary: {} done, {} failed, {} skipped in {secs:.1} s ({:.2} images/s; compute busy {:.1} s, idle {:.0}% of the run)",
            stats.done,
            stats.failed,
            stats.skipped,
            stats.frames_per_second(),
            stats.compute.as_secs_f64(),
            100.0 * stats.gpu_idle_share()
        );
        if runners.len() > 1 {
            for (i, (r, d)) in runners.iter().zip(&stats.devices).enumerate() {
                errln!(
                    "device {i}: {} frames ({:.2} images/s, compute busy {:.1} s) on {}",
                    d.frames,
                    d.frames as f64 / secs.max(1e-9),
                    d.compute.as_secs_f64(),
                    r.describe()
                );
            }
        }
        for f in &self.failed {
            errln!("failed file: {}", f.display());
        }
    }
}
