//! `ten init-weights`: a seeded He-initialised model, for tests, benchmarks and training starts.

use std::path::PathBuf;
use std::process::ExitCode;

use ten::{Result, Weights};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Upscaling factor the model is for, 2..=8.
    #[arg(long, default_value_t = 2, value_parser = super::values::scale())]
    scale: u32,
    /// Seed of the ChaCha8 stream the weights are drawn from (any u64).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output file (.safetensors).
    #[arg(short, long)]
    output: PathBuf,
    /// Replace an existing file.
    #[arg(long)]
    overwrite: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    Weights::he_init(a.scale, a.seed).save(&a.output, a.overwrite, &Vec::new())?;
    Ok(ExitCode::SUCCESS)
}
