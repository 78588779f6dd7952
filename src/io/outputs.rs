//! Where each input of a batch writes: the output names planned before any work, so that two
//! inputs never share one output (the second would be refused mid-batch, or with `overwrite`
//! silently replace the first). A collision is a usage error naming both inputs, raised before
//! anything is read or written; [`Layout::KeepTree`] mirrors the inputs' folders under the
//! output folder so that same-named files of different folders stay apart.
//!
//! Planned names include the side pictures a job writes (`STEM.compare.png`, `STEM.<map>.png`):
//! an input named `x.compare.png` must not take the comparison picture of `x.png`.

use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};

use crate::error::{Error, Result, Setting};
use crate::image::imageio;

/// Where a job's image comes from and where its result goes.
#[derive(Clone, Debug)]
pub struct Job {
    /// An image file, or `-` for standard input.
    pub input: PathBuf,
    /// The output file, or `-` for standard output (PNG).
    pub output: PathBuf,
}

/// How a folder of outputs is laid out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Layout {
    /// Every output directly in the output folder, named by its input's file name (the stem,
    /// with the input's extension where ten writes it, else `.png`).
    #[default]
    Flat,
    /// Each output under the output folder at its input's path as given (its normal components:
    /// no root, `.` or `..`): `a/x.png` and `b/x.png` go to `OUT/a/x.png` and `OUT/b/x.png`.
    KeepTree,
}

/// The side pictures a job writes beside its output: `(compare, colormap name)`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Sides<'a> {
    pub compare: bool,
    pub colormap: Option<&'a str>,
}

/// The output of `input` in the folder `out` under `layout`.
pub fn output_for(input: &Path, out: &Path, layout: Layout) -> PathBuf {
    let ext = input.extension().and_then(|e| e.to_str()).filter(|_| imageio::is_image(input)).unwrap_or("png");
    let name = Path::new(input.file_stem().unwrap_or_default()).with_extension(ext);
    match layout {
        Layout::Flat => out.join(name),
        Layout::KeepTree => {
            let mut p = out.to_path_buf();
            if let Some(parent) = input.parent() {
                p.extend(parent.components().filter_map(|c| match c {
                    Component::Normal(s) => Some(s),
                    _ => None,
                }));
            }
            p.join(name)
        }
    }
}

/// The side picture `suffix` (`compare`, a colormap's name) of an output: `STEM.suffix.png`.
pub fn side_output(output: &Path, suffix: &str) -> PathBuf {
    output.with_extension(format!("{suffix}.png"))
}

/// The side pictures of an output (the names `batch` writes them under).
pub fn side_outputs(output: &Path, sides: Sides<'_>) -> Vec<PathBuf> {
    let side = |suffix: &str| side_output(output, suffix);
    let mut v = Vec::new();
    if sides.compare {
        v.push(side("compare"));
    }
    if let Some(m) = sides.colormap {
        v.push(side(m));
    }
    v
}

/// One job per input, each with its own output in `out`; an error naming both inputs where two
/// of them (or one's output and another's side picture) would write one file.
pub fn plan(inputs: &[PathBuf], out: &Path, layout: Layout, sides: Sides<'_>) -> Result<Vec<Job>> {
    let mut owner: HashMap<PathBuf, (usize, bool)> = HashMap::new();
    let jobs: Vec<Job> = inputs.iter().map(|f| Job { input: f.clone(), output: output_for(f, out, layout) }).collect();
    for (i, job) in jobs.iter().enumerate() {
        let names = std::iter::once((job.output.clone(), false)).chain(side_outputs(&job.output, sides).into_iter().map(|p| (p, true)));
        for (name, side) in names {
            if let Some(&(j, other_side)) = owner.get(&name) {
                if j == i {
                    continue;
                }
                let what = |s: bool| if s { "a side picture of" } else { "the output of" };
                let hint = match layout {
                    Layout::Flat => format!("; {} mirrors the input folders under the output", Setting("Layout::KeepTree")),
                    Layout::KeepTree => String::new(),
                };
                return Err(Error::Usage(format!(
                    "{} and {} would both write {} ({} the first, {} the second): rename one{hint}",
                    jobs[j].input.display(),
                    job.input.display(),
                    name.display(),
                    what(other_side),
                    what(side),
                )));
            }
            owner.insert(name, (i, side));
        }
    }
    Ok(jobs)
}
