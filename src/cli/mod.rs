//! Subcommands, one file each; each parses nothing itself and calls the library.

mod bench;
mod devices;
mod enhance;
mod eval;
mod init_weights;
mod plot;
mod train;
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
    /// Upscale images by s: bicubic, then the network.
    Enhance(enhance::Args),
    /// PSNR/SSIM of bicubic and TEN against ground truth.
    Eval(eval::Args),
    /// Write a He-initialised (untrained) weights file.
    InitWeights(init_weights::Args),
    /// Time each kernel and the whole forward pass; print a table.
    Bench(bench::Args),
    /// Train a model on the GPU kernels.
    Train(train::Args),
    /// List the GPU adapters wgpu can see.
    Devices,
}

pub fn run(cli: Cli) -> Result<ExitCode> {
    match cli.cmd {
        Cmd::Enhance(a) => enhance::run(a),
        Cmd::Eval(a) => eval::run(a),
        Cmd::InitWeights(a) => init_weights::run(a),
        Cmd::Bench(a) => bench::run(a),
        Cmd::Train(a) => train::run(a),
        Cmd::Devices => devices::run(),
    }
}

/// The runner of `enhance` and `eval`: warns on stderr when `--device auto` fell back to the CPU.
fn runner(device: ten::Device, adapter: &Option<String>, weights: ten::Weights, budget: u64) -> ten::Result<ten::Runner> {
    let r = ten::Runner::new(device, &ten::AdapterChoice { name: adapter.clone() }, weights, budget)?;
    if let Some(why) = r.fallback() {
        eprintln!("warning: {why}; using the CPU reference");
    }
    Ok(r)
}
