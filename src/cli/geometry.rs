//! The output geometry flags that `enhance` shares: `--scale` (any factor in (1, 8]: `2`, `2.5`,
//! `8/3`), `--size WxH` (independent x and y factors), `--width W` or `--height H` (the other
//! side keeps the aspect). One of them at most; none means x2.

use ten::net::select::Need;
use ten::{Factor, Target};

#[derive(clap::Args, Debug, Clone)]
pub struct Geometry {
    /// Upscaling factor in (1, 8]: a whole 2..=8, or any factor such as 2.5 or 8/3 (output sides
    /// round(side x factor)); default 2. Shipped: x2, x3 and x4 models; at any other factor the
    /// model of the whole factor above runs and its output is area-downscaled (past x4: the x4
    /// model, then bicubic); a multi-scale model from 1.5 to 4 by name (see --model).
    #[arg(short, long, value_name = "FACTOR", conflicts_with_all = ["size", "width", "height"])]
    pub scale: Option<Factor>,
    /// Output size WxH (each side 1..=65536): every image is resized to it, with its own x and
    /// y factors (each in [1, 8]).
    #[arg(long, value_name = "WxH", value_parser = out_size, conflicts_with_all = ["width", "height"])]
    pub size: Option<(usize, usize)>,
    /// Output width (1..=65536); the height keeps the input's aspect.
    #[arg(long, value_name = "W", value_parser = clap::value_parser!(u64).range(1..=65536), conflicts_with = "height")]
    pub width: Option<u64>,
    /// Output height (1..=65536); the width keeps the input's aspect.
    #[arg(long, value_name = "H", value_parser = clap::value_parser!(u64).range(1..=65536))]
    pub height: Option<u64>,
}

impl Geometry {
    /// What every image is enhanced to.
    pub fn target(&self) -> Target {
        match (self.scale, self.size, self.width, self.height) {
            (_, Some((w, h)), _, _) => Target::Size(w, h),
            (_, _, Some(w), _) => Target::Width(w as usize),
            (_, _, _, Some(h)) => Target::Height(h as usize),
            (f, None, None, None) => Target::Factor(f.unwrap_or(Factor::int(2))),
        }
    }

    /// What the model must serve.
    pub fn need(&self) -> Need {
        match self.target() {
            Target::Factor(f) => Need::Factor(f),
            _ => Need::Sizes,
        }
    }
}

/// WxH with each side in 1..=65536.
fn out_size(s: &str) -> Result<(usize, usize), String> {
    super::values::wxh(s, 65536, "1024x768")
}
