//! `ten blend`: the weight-space interpolation of two models of one scale (`Weights::blend`),
//! written with the command, the commit and both models' metadata.

use std::path::PathBuf;
use std::process::ExitCode;

use ten::{Result, Weights};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model at t = 0 (.safetensors).
    a: PathBuf,
    /// The model at t = 1, usually a fine-tune of A (.safetensors).
    b: PathBuf,
    /// Where between them: (1 - t) A + t B, 0..=1.
    #[arg(short, long, value_parser = super::values::unit)]
    t: f32,
    /// Output file (.safetensors).
    #[arg(short, long)]
    output: PathBuf,
    /// Replace an existing file.
    #[arg(long)]
    overwrite: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let mut w = Weights::blend(&Weights::load(&a.a)?, &Weights::load(&a.b)?, a.t)?;
    w.meta.insert("command".into(), std::env::args().collect::<Vec<_>>().join(" "));
    w.meta.insert("commit".into(), ten::train::checkpoint::git_commit());
    w.save(&a.output, a.overwrite, &Vec::new())?;
    Ok(ExitCode::SUCCESS)
}
