//! Value parsers shared by the subcommands: every option that takes a number is checked where it
//! is parsed, so a value outside its range stops at clap with a one-line error that names the
//! flag, the value and the range (exit code 2). The ranges are stated in each flag's `--help`.

use clap::builder::{RangedU64ValueParser, TypedValueParser};

/// Scales a model can have: 2..=8 (x1 is not super-resolution; past x8 the 15-px receptive
/// field sees less than two input pixels).
pub const SCALES: std::ops::RangeInclusive<i64> = 2..=8;

pub fn scale() -> impl TypedValueParser<Value = u32> {
    clap::value_parser!(u32).range(SCALES)
}

/// A u64 in `lo..=hi`, as usize.
pub fn usize_in(lo: u64, hi: u64) -> impl TypedValueParser<Value = usize> {
    RangedU64ValueParser::<u64>::new().range(lo..=hi).map(|v| v as usize)
}

/// A finite float in (0, 1]: learning rates.
pub fn rate(s: &str) -> Result<f32, String> {
    let v: f32 = s.trim().parse().map_err(|_| format!("{s:?} is not a number"))?;
    if v.is_finite() && v > 0.0 && v <= 1.0 {
        Ok(v)
    } else {
        Err(format!("{v} is outside (0, 1]"))
    }
}

/// A finite float in [0, 1): weight decay.
pub fn decay(s: &str) -> Result<f32, String> {
    let v: f32 = s.trim().parse().map_err(|_| format!("{s:?} is not a number"))?;
    if v.is_finite() && (0.0..1.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is outside [0, 1)"))
    }
}

/// Validation crop: 0 (whole images) or 16..=65536 px.
pub fn val_crop(s: &str) -> Result<usize, String> {
    let v: usize = s.trim().parse().map_err(|_| format!("{s:?} is not a whole number"))?;
    if v == 0 || (16..=65536).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is neither 0 (whole images) nor in 16..=65536"))
    }
}

/// WxH with each side in 1..=16384: sizes of synthetic frames (`ten bench --size`).
pub fn size(s: &str) -> Result<(usize, usize), String> {
    wxh(s, 16384, "640x512")
}

/// WxH with each side in 1..=`max` (`example` in the message).
pub fn wxh(s: &str, max: usize, example: &str) -> Result<(usize, usize), String> {
    let bad = || format!("{s:?} is not WxH with each side in 1..={max}, e.g. {example}");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (usize, usize) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    if (1..=max).contains(&w) && (1..=max).contains(&h) {
        Ok((w, h))
    } else {
        Err(bad())
    }
}

/// A finite number in lo..=hi; the error names the range and its `unit`.
fn finite_in(s: &str, lo: f64, hi: f64, unit: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("{s:?} is not a number"))?;
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is outside {lo}..={hi} {unit}").trim_end().to_string())
    }
}

/// Noise sigma in 8-bit gray levels, finite, 0..=64.
pub fn levels(s: &str) -> Result<f64, String> {
    finite_in(s, 0.0, 64.0, "gray levels")
}

/// `--mix-noise`: `auto` (estimated from the training frames), gray levels 0..=64 (the largest
/// sigma; the smallest is 0), or a range `LO..HI` of them with LO <= HI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MixNoise {
    Auto,
    Levels { min: f64, max: f64 },
}

pub fn mix_noise(s: &str) -> Result<MixNoise, String> {
    if s == "auto" {
        return Ok(MixNoise::Auto);
    }
    let hint = |e: String| format!("{e}, a range LO..HI of them, or auto");
    match s.split_once("..") {
        None => levels(s).map(|max| MixNoise::Levels { min: 0.0, max }).map_err(hint),
        Some((lo, hi)) => {
            let (min, max) = (levels(lo).map_err(hint)?, levels(hi).map_err(hint)?);
            if min > max {
                return Err(format!("{s}: the range's low end is above its high end"));
            }
            Ok(MixNoise::Levels { min, max })
        }
    }
}

/// A homography's largest corner move as a share of the side, finite, 0..=0.25.
pub fn share(s: &str) -> Result<f64, String> {
    finite_in(s, 0.0, 0.25, "of the side")
}

/// A finite float in [0, 1]: where a blend lies between its two models.
pub fn unit(s: &str) -> Result<f32, String> {
    finite_in(s, 0.0, 1.0, "").map(|v| v as f32)
}

/// `--tune`, shared by the commands that run kernels.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct Tune {
    /// Kernel tuning: auto (the per-adapter cache, timing what it lacks), off (the built-in
    /// rules), force (time everything again). Default from $TEN_TUNE, else auto.
    #[arg(long = "tune", value_name = "TUNE", value_enum, env = "TEN_TUNE", default_value_t = ten::tune::Mode::Auto)]
    pub mode: ten::tune::Mode,
}
