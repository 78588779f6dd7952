//! Raw frame streams (`ten enhance --raw WxH:FMT - -o -`): frames of one size and pixel format
//! back to back on a reader (stdin, e.g. `ffmpeg -f rawvideo -pix_fmt gray16le -`), enhanced
//! frames of the same format back to back on a writer (stdout), in order.
//!
//! Three stages as in [`crate::io::batch`]: a reader thread reads and maps values, the calling
//! thread upscales (it owns the GPU queue), a writer thread quantises and writes; bounded queues
//! of `depth` frames between them keep memory flat whatever the stream's length. A short last
//! frame is an error naming it (frames count from 1), raised after every complete frame was
//! written, and so is a stream of no frame at all; a writer that
//! fails (a downstream reader gone: broken pipe) stops the stream with an error naming the
//! frame.
//!
//! Value mapping (`StreamRange`): gray8 is always v/255. gray16le: `Full` is v/65535,
//! `Fixed { lo, hi }` maps lo..hi counts to 0..1 (and back), `Running` (the default for 16-bit
//! streams) follows the stream's own min..max: it widens at once to any frame's min or max, so
//! no value clips, and narrows by `RUNNING_DECAY` of the gap per frame, so the stretch changes
//! smoothly (a per-frame stretch would flicker as one hot pixel comes and goes).

use std::io::{Read, Write};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};

use crate::error::{Error, Result};
use crate::image::plane::Plane;

/// Share of the gap between the running range and a frame's own range closed per frame when
/// the frame's range is narrower: about 60 frames (2 s at 30 frames/s) to follow a scene change.
pub const RUNNING_DECAY: f32 = 0.05;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixFmt {
    Gray8,
    Gray16le,
}

impl PixFmt {
    pub fn bytes(self) -> usize {
        match self {
            PixFmt::Gray8 => 1,
            PixFmt::Gray16le => 2,
        }
    }
    fn max(self) -> f32 {
        match self {
            PixFmt::Gray8 => 255.0,
            PixFmt::Gray16le => 65535.0,
        }
    }
}

/// The shape of one raw frame: `WxH:gray8` or `WxH:gray16le`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawSpec {
    pub w: usize,
    pub h: usize,
    pub fmt: PixFmt,
}

impl std::str::FromStr for RawSpec {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<RawSpec, String> {
        let bad = || format!("{s:?} is not WxH:gray8 or WxH:gray16le with each side in 1..=65535, e.g. 320x256:gray16le");
        let (size, fmt) = s.split_once(':').ok_or_else(bad)?;
        let (w, h) = size.split_once(['x', 'X']).ok_or_else(bad)?;
        let (w, h): (usize, usize) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
        let fmt = match fmt.trim() {
            "gray8" | "gray" => PixFmt::Gray8,
            "gray16le" => PixFmt::Gray16le,
            _ => return Err(bad()),
        };
        if !(1..=65535).contains(&w) || !(1..=65535).contains(&h) {
            return Err(bad());
        }
        Ok(RawSpec { w, h, fmt })
    }
}

/// How 16-bit stream values map to the network's 0..1 (see the module header).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StreamRange {
    Full,
    Fixed { lo: u16, hi: u16 },
    Running,
}

impl std::str::FromStr for StreamRange {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<StreamRange, String> {
        match s.trim() {
            "full" => Ok(StreamRange::Full),
            "auto" | "running" => Ok(StreamRange::Running),
            t => {
                let bad = || format!("{s:?} is not auto, full or fixed:LO:HI with 0 <= LO < HI <= 65535");
                let rest = t.strip_prefix("fixed:").ok_or_else(bad)?;
                let (lo, hi) = rest.split_once(':').ok_or_else(bad)?;
                let (lo, hi): (u16, u16) = (lo.trim().parse().map_err(|_| bad())?, hi.trim().parse().map_err(|_| bad())?);
                if lo >= hi {
                    return Err(bad());
                }
                Ok(StreamRange::Fixed { lo, hi })
            }
        }
    }
}

/// The running min..max of `StreamRange::Running`, in counts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunningRange {
    state: Option<(f32, f32)>,
}

impl RunningRange {
    /// Takes one frame's min and max; returns the lo..hi to map it with (at least 1 count wide).
    pub fn update(&mut self, fmin: f32, fmax: f32) -> (f32, f32) {
        let (lo, hi) = match self.state {
            None => (fmin, fmax),
            Some((lo, hi)) => (
                if fmin < lo { fmin } else { lo + RUNNING_DECAY * (fmin - lo) },
                if fmax > hi { fmax } else { hi + RUNNING_DECAY * (fmax - hi) },
            ),
        };
        self.state = Some((lo, hi));
        (lo, if hi - lo < 1.0 { lo + 1.0 } else { hi })
    }
}

/// What a stream did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StreamStats {
    pub frames: u64,
}

/// A frame on its way: number, values in 0..1, and the counts lo..hi they map back to.
struct Item {
    n: u64,
    plane: Plane,
    lo: f32,
    hi: f32,
}

/// Reads whole frames; Ok(None) at a clean end, an error for a short frame.
fn read_frame(r: &mut impl Read, buf: &mut [u8], n: u64, source: &str) -> Result<Option<()>> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(Error::io(source, e)),
        }
    }
    match got {
        0 => Ok(None),
        g if g == buf.len() => Ok(Some(())),
        g => Err(Error::Image {
            path: source.into(),
            reason: format!("frame {} is short: {g} of {} bytes (the stream ended mid-frame)", n + 1, buf.len()),
        }),
    }
}

/// Raw values of one frame, as counts.
fn counts(buf: &[u8], fmt: PixFmt) -> Vec<f32> {
    match fmt {
        PixFmt::Gray8 => buf.iter().map(|&b| b as f32).collect(),
        PixFmt::Gray16le => buf.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]]) as f32).collect(),
    }
}

/// v / max through `imageio` (the conversion image files get).
fn direct(buf: &[u8], spec: RawSpec) -> Result<Plane> {
    let (w, h) = (spec.w as u32, spec.h as u32);
    let img = match spec.fmt {
        PixFmt::Gray8 => image::GrayImage::from_raw(w, h, buf.to_vec()).map(image::DynamicImage::ImageLuma8),
        PixFmt::Gray16le => {
            let v: Vec<u16> = buf.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
            image::ImageBuffer::from_raw(w, h, v).map(image::DynamicImage::ImageLuma16)
        }
    };
    img.map(|img| crate::image::imageio::from_dynamic(img, crate::image::imageio::Range::Full).luma)
        .ok_or_else(|| Error::Internal(format!("stream: {} bytes for a {spec:?} frame", buf.len())))
}

/// A stream's settings: the frame shape, the value mapping, the upscaled frame's size, and the
/// frames each queue between two stages may hold.
#[derive(Clone, Copy, Debug)]
pub struct StreamOptions {
    pub spec: RawSpec,
    pub range: StreamRange,
    pub out: (usize, usize),
    pub depth: usize,
}

/// What the reader stage sends on: a frame, or the stream's clean end. An error is its last
/// message; a channel that closes without either means the reader died (a panic), which is an
/// error, never a clean end.
enum FromReader {
    Frame(Item),
    Failed(Error),
    End,
}

/// Runs the stream: frames from `input` (named `source` in errors) through `upscale` to
/// `output`. However the stream stops (the reader's error, `upscale`'s, a frame of the wrong
/// size), every frame computed before it is written and flushed first; the error names the
/// frame (counting from 1).
pub fn run<R, W>(
    source: &str,
    input: R,
    output: W,
    o: StreamOptions,
    mut upscale: impl FnMut(&Plane) -> Result<Plane>,
) -> Result<StreamStats>
where
    R: Read + Send + 'static,
    W: Write + Send + 'static,
{
    let StreamOptions { spec, range, out, depth } = o;
    let depth = depth.max(1);
    let (to_compute, from_reader) = sync_channel::<FromReader>(depth);
    let (to_writer, from_compute) = sync_channel::<Item>(depth);
    let src = source.to_string();
    // The reader is not joined: it may sit in a read of a stream that never ends after a later
    // stage failed; the process ends it.
    std::thread::spawn(move || read_frames(input, spec, range, &src, &to_compute));
    let writer = std::thread::spawn(move || write_frames(output, spec, from_compute));
    let mut failed = None;
    let mut frames = 0u64;
    loop {
        let item = match from_reader.recv() {
            Ok(FromReader::Frame(it)) => it,
            Ok(FromReader::End) => break,
            Ok(FromReader::Failed(e)) => {
                failed = Some(e);
                break;
            }
            Err(_) => {
                failed = Some(Error::Internal(format!(
                    "stream: the reader of {source} stopped after frame {frames} without an end (it panicked)"
                )));
                break;
            }
        };
        frames = item.n + 1;
        let up = match upscale(&item.plane) {
            Ok(up) if (up.w, up.h) == out => up,
            Ok(up) => {
                failed = Some(Error::Internal(format!("stream: frame {frames} came out {}x{}, not {}x{}", up.w, up.h, out.0, out.1)));
                break;
            }
            Err(e) => {
                failed = Some(at_frame(e, frames, source));
                break;
            }
        };
        if to_writer.send(Item { plane: up, ..item }).is_err() {
            break;
        }
    }
    drop(to_writer);
    let written = writer.join().map_err(|_| Error::Internal("stream writer thread panicked".into()))??;
    match failed {
        Some(e) => Err(e),
        // Zero frames is what a failed upstream (a wrong path given to ffmpeg) sends: an error.
        None if written == 0 => Err(Error::Image { path: source.into(), reason: "the stream holds no frame".into() }),
        None => Ok(StreamStats { frames: written }),
    }
}

/// `e`, raised on frame `n` of `source`, saying so (its kind kept).
fn at_frame(e: Error, n: u64, source: &str) -> Error {
    match e {
        Error::Gpu { what, message } => Error::Gpu { what: format!("{what} (frame {n} of {source})"), message },
        Error::Internal(m) => Error::Internal(format!("frame {n} of {source}: {m}")),
        Error::Memory(m) => Error::Memory(format!("frame {n} of {source}: {m}")),
        Error::Shape(m) => Error::Shape(format!("frame {n} of {source}: {m}")),
        Error::Usage(m) => Error::Usage(format!("frame {n} of {source}: {m}")),
        Error::DeviceLost(m) => Error::DeviceLost(format!("frame {n} of {source}: {m}")),
        other => Error::Image { path: source.into(), reason: format!("frame {n}: {other}") },
    }
}

/// The reader stage: frames of `input` mapped to planes (by `range`), sent on until the stream
/// ends (then `End`), an error (sent on as the last message) or a later stage hangs up.
fn read_frames(mut input: impl Read, spec: RawSpec, range: StreamRange, src: &str, to_compute: &SyncSender<FromReader>) {
    let mut buf = vec![0u8; spec.w * spec.h * spec.fmt.bytes()];
    let mut running = RunningRange::default();
    let full = spec.fmt.max();
    for n in 0u64.. {
        let item = match read_frame(&mut input, &mut buf, n, src) {
            Ok(None) => {
                let _ = to_compute.send(FromReader::End);
                return;
            }
            Err(e) => Err(e),
            // v / max: the file path's own conversion, so a stream gives the bytes
            // single-file runs give; the counts are only read when a range stretches them.
            Ok(Some(())) => match (spec.fmt, range) {
                (PixFmt::Gray8, _) | (_, StreamRange::Full) => direct(&buf, spec).map(|plane| Item { n, plane, lo: 0.0, hi: full }),
                (_, r) => {
                    let v = counts(&buf, spec.fmt);
                    let (lo, hi) = match r {
                        StreamRange::Fixed { lo, hi } => (lo as f32, hi as f32),
                        _ => {
                            let fmin = v.iter().cloned().fold(f32::INFINITY, f32::min);
                            let fmax = v.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
                            running.update(fmin, fmax)
                        }
                    };
                    if lo == 0.0 && hi == full {
                        direct(&buf, spec).map(|plane| Item { n, plane, lo, hi })
                    } else {
                        Ok(Item { n, plane: Plane::new(spec.w, spec.h, v.iter().map(|&c| (c - lo) / (hi - lo)).collect()), lo, hi })
                    }
                }
            },
        };
        let (msg, end) = match item {
            Ok(it) => (FromReader::Frame(it), false),
            Err(e) => (FromReader::Failed(e), true),
        };
        if to_compute.send(msg).is_err() || end {
            return;
        }
    }
}

/// The writer stage: each upscaled plane back to counts of the stream's format, written and
/// flushed; the frames written.
fn write_frames(output: impl Write, spec: RawSpec, from_compute: Receiver<Item>) -> Result<u64> {
    let mut out = std::io::BufWriter::new(output);
    let mut written = 0u64;
    let mut bytes = Vec::new();
    for it in from_compute {
        bytes.clear();
        let full = spec.fmt.max();
        for &v in &it.plane.data {
            let c = (it.lo + v * (it.hi - it.lo)).round().clamp(0.0, full);
            match spec.fmt {
                PixFmt::Gray8 => bytes.push(c as u8),
                PixFmt::Gray16le => bytes.extend_from_slice(&(c as u16).to_le_bytes()),
            }
        }
        out.write_all(&bytes).and_then(|_| out.flush()).map_err(|e| Error::io(format!("standard output (frame {})", it.n + 1), e))?;
        written += 1;
    }
    Ok(written)
}
