//! `ten init-weights`: a seeded He-initialised model, for tests, benchmarks and training starts.

use std::path::PathBuf;
use std::process::ExitCode;

use ten::{Result, Weights};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Upscaling factor the model is for, 2..=8, or a range LO..HI (1.5..4) for a multi-scale
    /// model (its `scales` metadata; nominal scale the whole factor nearest LO, at least 2).
    #[arg(long, default_value = "2")]
    scale: ten::FactorRange,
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
    let whole = a.scale.single().and_then(|f| f.integer()).filter(|s| (2..=8).contains(s));
    let nominal = whole.unwrap_or_else(|| (a.scale.lo.value().round() as usize).clamp(2, 8));
    let mut w = Weights::he_init(nominal as u32, a.seed);
    if whole.is_none() {
        w.meta.insert("scales".into(), a.scale.to_string());
    }
    w.save(&a.output, a.overwrite, &Vec::new())?;
    Ok(ExitCode::SUCCESS)
}
