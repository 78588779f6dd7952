//! `ten convert`: weights between `ten`'s format and a PyTorch (or Keras) port's safetensors
//! (`ten::net::foreign` lists the namings it reads).

use std::path::PathBuf;
use std::process::ExitCode;

use ten::net::foreign::{from_port_bytes, is_ten_format, to_port_bytes};
use ten::{Error, Result, Weights};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Weights to convert (.safetensors): a port's file (conv1.weight ... conv4.bias, and the
    /// other namings docs/usage.md lists) or one of ten's.
    input: PathBuf,
    /// Output file (.safetensors), written atomically.
    #[arg(short, long)]
    output: PathBuf,
    /// What to write: ten (ten's format, from a port's file), pytorch (conv1.weight ... from a
    /// ten file) or auto (the other format than the input's).
    #[arg(long, value_enum, default_value_t = To::Auto)]
    to: To,
    /// Upscaling factor, 2..=8, of a port's model whose file does not say (its `scale`
    /// metadata).
    #[arg(long, value_parser = super::values::scale())]
    scale: Option<u32>,
    /// Replace an existing output file.
    #[arg(long)]
    overwrite: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum To {
    Auto,
    Ten,
    Pytorch,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let bytes = std::fs::read(&a.input).map_err(|e| Error::io(&a.input, e))?;
    let ten_in = is_ten_format(&bytes);
    let to = match a.to {
        To::Auto if ten_in => To::Pytorch,
        To::Auto => To::Ten,
        t => t,
    };
    let weights = if ten_in { Weights::from_bytes(&bytes, &a.input)?.0 } else { from_port_bytes(&bytes, &a.input, a.scale)? };
    match to {
        To::Pytorch => ten::atomic::write_bytes(&a.output, a.overwrite, &to_port_bytes(&weights)?)?,
        _ => weights.save(&a.output, a.overwrite, &Vec::new())?,
    }
    errln!(
        "convert: {} -> {} ({} format, x{})",
        a.input.display(),
        a.output.display(),
        if to == To::Pytorch { "pytorch" } else { "ten" },
        weights.factors()
    );
    Ok(ExitCode::SUCCESS)
}
