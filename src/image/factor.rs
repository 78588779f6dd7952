//! Resampling factors: `Factor` (one real factor in (1, 8], written `2`, `2.5` or `8/3`), the
//! output size it gives an image, and the low-resolution size a degradation makes. Every path
//! that resamples (bicubic, degradations, tiling, training) reads its sizes here, so that an
//! integer factor s gives exactly the sizes and results of the integer code: w * s out, w / s
//! (after cropping the ground truth to a multiple of s) in.

use std::fmt;
use std::str::FromStr;

use crate::kernels::op::Resize;

/// The largest factor: past x8 the 15-px receptive field sees less than two input pixels.
pub const MAX_FACTOR: f64 = 8.0;

/// A resampling factor f in (1, 8]: output sides are round(side x f).
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct Factor(f64);

impl Factor {
    /// `f` if it is finite and in (1, 8].
    pub fn new(f: f64) -> Result<Factor, String> {
        if f.is_finite() && f > 1.0 && f <= MAX_FACTOR {
            Ok(Factor(f))
        } else {
            Err(format!("{f} is outside (1, {MAX_FACTOR}]"))
        }
    }

    /// The integer factor s, exactly.
    pub fn int(s: usize) -> Factor {
        Factor(s as f64)
    }

    pub fn value(self) -> f64 {
        self.0
    }

    /// The factor as an integer, when it is one.
    pub fn integer(self) -> Option<usize> {
        (self.0.fract() == 0.0).then_some(self.0 as usize)
    }

    /// Output length of an input side of `n` pixels: round(n f), at least 1.
    pub fn out_len(self, n: usize) -> usize {
        match self.integer() {
            Some(s) => n * s,
            None => ((n as f64 * self.0).round() as usize).max(1),
        }
    }

    /// Low-resolution length a degradation makes of a ground-truth side of `n` pixels:
    /// floor(n / f) (the ground truth is then cropped to `out_len` of it).
    pub fn low_len(self, n: usize) -> usize {
        match self.integer() {
            Some(s) => n / s,
            // The small slack keeps n = k f (in exact arithmetic) at k.
            None => (n as f64 / self.0 + 1e-9).floor() as usize,
        }
    }

    /// The output size of a w x h input.
    pub fn out_size(self, (w, h): (usize, usize)) -> (usize, usize) {
        (self.out_len(w), self.out_len(h))
    }
}

impl fmt::Display for Factor {
    /// `2`, `2.5`, `2.6667`: at most four decimals, no trailing zeros.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = format!("{:.4}", self.0);
        f.write_str(s.trim_end_matches('0').trim_end_matches('.'))
    }
}

impl FromStr for Factor {
    type Err = String;

    /// `2`, `2.5` or a fraction `8/3`.
    fn from_str(s: &str) -> Result<Factor, String> {
        let num = |t: &str| t.trim().parse::<f64>().map_err(|_| format!("{s:?} is not a number or a fraction like 8/3"));
        let v = match s.split_once('/') {
            Some((a, b)) => num(a)? / num(b)?,
            None => num(s)?,
        };
        Factor::new(v).map_err(|e| format!("{s:?}: {e}"))
    }
}

/// Factors drawn uniformly from `lo..=hi` (training a multi-scale model, `--scale 1.5..4`); a
/// single factor is the range `f..=f`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FactorRange {
    pub lo: Factor,
    pub hi: Factor,
}

impl FactorRange {
    pub fn one(f: Factor) -> FactorRange {
        FactorRange { lo: f, hi: f }
    }

    /// The one factor of a range that holds one.
    pub fn single(self) -> Option<Factor> {
        (self.lo == self.hi).then_some(self.lo)
    }

    /// The factor at t in [0, 1] of the range.
    pub fn at(self, t: f64) -> Factor {
        Factor(self.lo.0 + (self.hi.0 - self.lo.0) * t.clamp(0.0, 1.0))
    }
}

impl fmt::Display for FactorRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.single() {
            Some(one) => write!(f, "{one}"),
            None => write!(f, "{}..{}", self.lo, self.hi),
        }
    }
}

impl FromStr for FactorRange {
    type Err = String;

    /// `3`, `2.5` or `LO..HI` (`1.5..4`).
    fn from_str(s: &str) -> Result<FactorRange, String> {
        match s.split_once("..") {
            Some((a, b)) => {
                let (lo, hi): (Factor, Factor) = (a.parse()?, b.parse()?);
                if lo > hi {
                    return Err(format!("{s:?}: {lo} is above {hi}"));
                }
                Ok(FactorRange { lo, hi })
            }
            None => Ok(FactorRange::one(s.parse()?)),
        }
    }
}

/// What size an enhanced image has: its input's sides times a factor, a fixed size (`--size
/// WxH`: independent x and y factors), or a fixed width or height with the aspect kept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    Factor(Factor),
    Size(usize, usize),
    Width(usize),
    Height(usize),
}

impl Target {
    /// The output size of a w x h input.
    pub fn out_size(self, w: usize, h: usize) -> (usize, usize) {
        let keep = |len: usize, num: usize, den: usize| ((len as f64 * num as f64 / den as f64).round() as usize).max(1);
        match self {
            Target::Factor(f) => f.out_size((w, h)),
            Target::Size(ow, oh) => (ow, oh),
            Target::Width(ow) => (ow, keep(h, ow, w)),
            Target::Height(oh) => (keep(w, oh, h), oh),
        }
    }

    /// [`Target::checked_out_size`] with how output pixels map onto the input: by the exact
    /// factor when the target is one (OpenCV's fx/fy), by the sizes otherwise (OpenCV's dsize);
    /// see [`Resize`].
    pub fn checked_resize(self, w: usize, h: usize) -> Result<Resize, String> {
        let (ow, oh) = self.checked_out_size(w, h)?;
        Ok(match self {
            Target::Factor(f) => Resize::by_factors(ow, oh, f.value(), f.value()),
            _ => Resize::to_size(ow, oh),
        })
    }

    /// The output of a w x h input if it enlarges both sides by at most [`MAX_FACTOR`], else
    /// why not (one line, naming the sizes).
    pub fn checked_out_size(self, w: usize, h: usize) -> Result<(usize, usize), String> {
        let (ow, oh) = self.out_size(w, h);
        let (fx, fy) = (ow as f64 / w as f64, oh as f64 / h as f64);
        if fx < 1.0 || fy < 1.0 || fx > MAX_FACTOR || fy > MAX_FACTOR {
            return Err(format!("{w}x{h} to {ow}x{oh} is a factor of {fx:.3} x {fy:.3}; each must be in [1, {MAX_FACTOR}]"));
        }
        Ok((ow, oh))
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Target::Factor(x) => write!(f, "x{x}"),
            Target::Size(w, h) => write!(f, "{w}x{h}"),
            Target::Width(w) => write!(f, "width {w}"),
            Target::Height(h) => write!(f, "height {h}"),
        }
    }
}
