//! Subcommands, one file each; each parses nothing itself and calls the library. Every line
//! they print goes through `out` (`outln!`, `errln!`).

#[macro_use]
pub(crate) mod out;

mod bench;
mod blend;
mod convert;
mod devices;
mod enhance;
mod eval;
mod geometry;
mod init_weights;
mod plot;
pub(crate) mod signals;
mod train;
mod tune;
mod values;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use ten::Result;

#[derive(Parser, Debug)]
#[command(name = "ten", version, about = "TEN thermal image super-resolution on WGSL compute shaders (wgpu)")]
pub struct Cli {
    #[command(subcommand)]
    pub cmd: Cmd,
}

#[derive(Subcommand, Debug)]
pub enum Cmd {
    /// Upscale images by any factor or to a size: bicubic, then the network.
    Enhance(enhance::Args),
    /// PSNR/SSIM of bicubic and TEN against ground truth.
    Eval(eval::Args),
    /// Write a He-initialised (untrained) weights file.
    InitWeights(init_weights::Args),
    /// Convert weights between ten's format and a PyTorch (or Keras) port's safetensors.
    Convert(convert::Args),
    /// Interpolate two models of one scale in weight space: (1 - t) A + t B.
    Blend(blend::Args),
    /// Time each kernel and the whole forward pass; print a table.
    Bench(bench::Args),
    /// Train a model on the GPU kernels.
    Train(train::Args),
    /// Time every variant of the tunable kernels on this adapter; keep the fastest (cached).
    Tune(tune::Args),
    /// List the GPU adapters wgpu can see.
    Devices,
}

pub fn run(cli: Cli) -> Result<ExitCode> {
    // The library's messages name its settings; here they name the flags that set them.
    ten::error::name_settings(flag);
    match cli.cmd {
        Cmd::Enhance(a) => enhance::run(a),
        Cmd::Eval(a) => eval::run(a),
        Cmd::InitWeights(a) => init_weights::run(a),
        Cmd::Blend(a) => blend::run(a),
        Cmd::Convert(a) => convert::run(a),
        Cmd::Bench(a) => bench::run(a),
        Cmd::Train(a) => train::run(a),
        Cmd::Tune(a) => tune::run(a),
        Cmd::Devices => devices::run(),
    }
}

/// The flag that sets a library setting, for the library's error messages: `Config.loss_margin`
/// is `--loss-margin`, and so on, but for the few whose flag has another name.
fn flag(s: ten::error::Setting) -> String {
    match s.0 {
        "Device::Cpu" => "`--device cpu`".into(),
        "Runner::new's budget" => "--memory-budget".into(),
        "Shard::parse" => "--shard".into(),
        "Layout::KeepTree" => "--keep-tree".into(),
        "select's need" => "--scale".into(),
        "AdapterChoice.name" => "--adapter or WGPU_ADAPTER_NAME".into(),
        "Config.wd" => "--weight-decay".into(),
        "Sampling::Grid.stride" => "--grid-stride".into(),
        "Sampling.per_epoch" => "--patches-per-epoch".into(),
        api => format!("--{}", api.rsplit('.').next().unwrap_or(api).replace('_', "-")),
    }
}

/// The runner of `enhance` and `eval`, with the model for noisy frames beside the main one when
/// `--model auto` found one: warns on stderr when `--device auto` fell back to the CPU.
fn runner(device: ten::Device, adapter: &Option<String>, models: &ten::net::select::Models, budget: u64) -> ten::Result<ten::Runner> {
    let mut r = ten::Runner::new(device, &ten::AdapterChoice { name: adapter.clone() }, models.main.clone(), budget)?
        .with_strategy(models.strategy)
        .with_noisy_strategy(models.noisy_strategy);
    if let Some(n) = &models.noisy {
        r = r.with_noisy(n.clone(), ten::runner::NOISY_FROM)?;
    }
    if let Some(why) = r.fallback() {
        errln!("warning: {why}; using the CPU reference");
    }
    Ok(r)
}

/// A runner as a run wants it: enhancing to `target`, its convolutions by `conv`, a native
/// model's output shrunk by `down`, and with `paper_exact` the network as the paper states it.
fn finish_runner(
    r: ten::Runner,
    target: ten::Target,
    paper_exact: bool,
    conv: ten::ConvChoice,
    down: ten::net::select::Downscale,
) -> ten::Result<ten::Runner> {
    let r = r.with_target(target).with_conv(conv).with_downscale(down);
    if paper_exact {
        r.paper_exact()
    } else {
        Ok(r)
    }
}

/// Prints what tuning did: its warnings always, one summary line when it timed anything (unless
/// `quiet`).
fn report_tune(outcome: Option<ten::tune::Outcome>, quiet: bool) {
    let Some(o) = outcome else { return };
    for w in &o.warnings {
        errln!("{w}");
    }
    if !quiet && o.timed > 0 {
        let cache = o.cache.as_ref().map_or("no cache directory".to_string(), |p| format!("cached in {}", p.display()));
        errln!("tune: timed {} shapes in {:.1}s ({cache}; --tune off skips it)", o.timed, o.seconds);
    }
}

/// `--adapter` as a list: `0,1` (indices or names, the same one twice for two devices on one
/// adapter) or `all` (every adapter `ten devices` lists); one name or none is a list of one.
fn adapters(spec: &Option<String>) -> Vec<Option<String>> {
    match spec.as_deref() {
        Some("all") => {
            let n = ten::engine::list_adapters(&ten::engine::instance()).len();
            if n == 0 {
                vec![None]
            } else {
                (0..n).map(|i| Some(i.to_string())).collect()
            }
        }
        Some(s) if s.contains(',') => s.split(',').map(|p| Some(p.trim().to_string())).collect(),
        other => vec![other.map(str::to_string)],
    }
}

/// One runner per adapter of `--adapter` (see [`adapters`]), each announced on stderr unless
/// `quiet`.
fn runners(
    device: ten::Device,
    adapter: &Option<String>,
    models: &ten::net::select::Models,
    budget: u64,
    quiet: bool,
) -> ten::Result<Vec<ten::Runner>> {
    adapters(adapter)
        .iter()
        .map(|name| {
            let r = runner(device, name, models, budget)?;
            if !quiet {
                errln!("ten: {}", r.describe());
            }
            Ok(r)
        })
        .collect()
}
