//! Image files in and out: 8- and 16-bit gray, RGB and RGBA (PNG, TIFF, JPEG), mapped to the f32
//! planes the network works on, and written back atomically at the input's bit depth.
//!
//! Value mapping: 8-bit v -> v/255. 16-bit: `Range::Full` maps v -> v/65535; `Range::Auto` (the
//! default for 16-bit) stretches the frame's own [min, max] to [0, 1] and maps back to the same
//! counts on output, because radiometric thermal frames use a narrow band of the 16-bit range
//! while the network was trained on full-contrast images. Colour: the luma (BT.601 YCbCr) is
//! enhanced; chroma and alpha are upscaled bicubically.

use std::path::Path;

use image::{DynamicImage, ImageBuffer, ImageFormat, Luma, Rgb, Rgba};

use crate::error::{Error, Result};
use crate::image::plane::Plane;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Range {
    /// 16-bit: v/65535 (absolute counts).
    Full,
    /// 16-bit: stretch the frame's min..max to 0..1, and back on output.
    Auto,
}

/// PNG encoder effort (`--png`). The outputs decode to the same pixels; only the time to
/// encode and the bytes differ (measured figures: docs/performance.md, "Host pipeline").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum PngLevel {
    /// Fast deflate: the quickest encode, fine for intermediates (the default).
    #[default]
    Fast,
    /// zlib's default level: smaller files, several times the encode time.
    Balanced,
    /// The strongest level: smallest files, slowest.
    Best,
}

impl PngLevel {
    fn compression(self) -> image::codecs::png::CompressionType {
        use image::codecs::png::CompressionType as C;
        match self {
            PngLevel::Fast => C::Fast,
            PngLevel::Balanced => C::Default,
            PngLevel::Best => C::Best,
        }
    }
}

/// Writes `img` as PNG with `level` (adaptive row filters, as the image crate's default).
pub fn write_png<W: std::io::Write>(img: &DynamicImage, w: W, level: PngLevel) -> image::ImageResult<()> {
    use image::codecs::png::{FilterType, PngEncoder};
    img.write_with_encoder(PngEncoder::new_with_quality(w, level.compression(), FilterType::Adaptive))
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Depth {
    U8,
    U16,
}

/// A decoded frame: luma and, for colour input, chroma and alpha planes, all in [0, 1] (luma
/// after the range mapping).
#[derive(Clone, Debug)]
pub struct Frame {
    pub depth: Depth,
    pub luma: Plane,
    pub chroma: Option<(Plane, Plane)>,
    pub alpha: Option<Plane>,
    /// Luma range mapping: stored = lo + v * (hi - lo), in [0, 1] units of the bit depth.
    pub lo: f32,
    pub hi: f32,
}

/// Limits on decoded images, checked from the header before pixels are allocated.
#[derive(Clone, Copy, Debug)]
pub struct LoadLimits {
    pub max_pixels: u64,
}

impl Default for LoadLimits {
    fn default() -> Self {
        LoadLimits { max_pixels: 100_000_000 }
    }
}

/// The luma of `path` as ground truth for training, validation and evaluation: default limits,
/// and 16-bit frames stretched min..max (`Range::Auto`), as `enhance` feeds them to the network;
/// raw counts of a low-contrast scene span a few hundredths of v/65535.
pub fn load_luma(path: &Path) -> Result<Plane> {
    load(path, LoadLimits::default(), Range::Auto).map(|f| f.luma)
}

pub fn load(path: &Path, limits: LoadLimits, range: Range) -> Result<Frame> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    load_bytes(&bytes, path, limits, range)
}

/// Decodes an image held in memory (a file's bytes, or standard input); `path` names it in errors.
pub fn load_bytes(bytes: &[u8], path: &Path, limits: LoadLimits, range: Range) -> Result<Frame> {
    let err = |r: String| Error::image(path, r);
    if bytes.is_empty() {
        return Err(err("empty file".into()));
    }
    let reader = || image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().map_err(|e| Error::io(path, e));
    let r = reader()?;
    if r.format().is_none() {
        return Err(err("not a recognised image format (PNG, TIFF or JPEG)".into()));
    }
    let (w, h) = r.into_dimensions().map_err(|e| err(format!("cannot read the header: {e}")))?;
    if w == 0 || h == 0 {
        return Err(err(format!("image is {w}x{h}")));
    }
    if (w as u64) * (h as u64) > limits.max_pixels {
        return Err(err(format!(
            "image is {w}x{h} = {} pixels, over the limit of {} (raise it with {})",
            w as u64 * h as u64,
            limits.max_pixels,
            crate::error::Setting("LoadLimits.max_pixels")
        )));
    }
    let mut r = reader()?;
    let mut lim = image::Limits::default();
    lim.max_image_width = Some(w);
    lim.max_image_height = Some(h);
    lim.max_alloc = Some(limits.max_pixels.saturating_mul(16).max(1 << 20));
    r.limits(lim);
    let img = r.decode().map_err(|e| err(format!("cannot decode: {e}")))?;
    Ok(from_dynamic(img, range))
}

pub fn from_dynamic(img: DynamicImage, range: Range) -> Frame {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let depth = match img {
        DynamicImage::ImageLuma16(_) | DynamicImage::ImageLumaA16(_) | DynamicImage::ImageRgb16(_) | DynamicImage::ImageRgba16(_) => {
            Depth::U16
        }
        DynamicImage::ImageRgb32F(_) | DynamicImage::ImageRgba32F(_) => Depth::U16,
        _ => Depth::U8,
    };
    let has_alpha = img.color().has_alpha();
    let gray = !img.color().has_color();
    let rgba = img.to_rgba32f();
    let n = w * h;
    let mut y = vec![0.0f32; n];
    let mut cb = vec![0.0f32; n];
    let mut cr = vec![0.0f32; n];
    let mut a = vec![0.0f32; n];
    for (i, p) in rgba.pixels().enumerate() {
        let [r, g, b, al] = p.0;
        if gray {
            y[i] = r;
        } else {
            y[i] = 0.299 * r + 0.587 * g + 0.114 * b;
            cb[i] = (b - y[i]) * 0.564 + 0.5;
            cr[i] = (r - y[i]) * 0.713 + 0.5;
        }
        a[i] = al;
    }
    let (mut lo, mut hi) = (0.0f32, 1.0f32);
    if depth == Depth::U16 && range == Range::Auto {
        lo = y.iter().cloned().fold(f32::INFINITY, f32::min);
        hi = y.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        if hi - lo < 1e-6 {
            hi = lo + 1e-6;
        }
        for v in &mut y {
            *v = (*v - lo) / (hi - lo);
        }
    }
    Frame {
        depth,
        luma: Plane::new(w, h, y),
        chroma: (!gray).then(|| (Plane::new(w, h, cb), Plane::new(w, h, cr))),
        alpha: has_alpha.then(|| Plane::new(w, h, a)),
        lo,
        hi,
    }
}

/// Builds the output frame: the enhanced luma, and the other planes upscaled by s.
pub fn assemble(input: &Frame, luma: Plane) -> Frame {
    let (w, h) = (luma.w, luma.h);
    Frame {
        depth: input.depth,
        chroma: input.chroma.as_ref().map(|(b, r)| (b.resize(w, h), r.resize(w, h))),
        alpha: input.alpha.as_ref().map(|a| a.resize(w, h)),
        luma,
        lo: input.lo,
        hi: input.hi,
    }
}

pub fn to_dynamic(f: &Frame) -> DynamicImage {
    let (w, h) = (f.luma.w as u32, f.luma.h as u32);
    let n = f.luma.data.len();
    let y: Vec<f32> = f.luma.data.iter().map(|v| f.lo + v * (f.hi - f.lo)).collect();
    let mut rgb = vec![[0.0f32; 4]; n];
    for i in 0..n {
        let (r, g, b) = match &f.chroma {
            None => (y[i], y[i], y[i]),
            Some((cb, cr)) => {
                let (u, v) = (cb.data[i] - 0.5, cr.data[i] - 0.5);
                (y[i] + 1.402 * v, y[i] - 0.344136 * u - 0.714136 * v, y[i] + 1.772 * u)
            }
        };
        let a = f.alpha.as_ref().map_or(1.0, |a| a.data[i]);
        rgb[i] = [r, g, b, a];
    }
    let q8 = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    let q16 = |v: f32| (v.clamp(0.0, 1.0) * 65535.0).round() as u16;
    let gray = f.chroma.is_none();
    let alpha = f.alpha.is_some();
    match (f.depth, gray, alpha) {
        (Depth::U8, true, false) => DynamicImage::ImageLuma8(ImageBuffer::from_fn(w, h, |x, yy| Luma([q8(rgb[(yy * w + x) as usize][0])]))),
        (Depth::U16, true, false) => {
            DynamicImage::ImageLuma16(ImageBuffer::from_fn(w, h, |x, yy| Luma([q16(rgb[(yy * w + x) as usize][0])])))
        }
        (Depth::U8, _, false) => DynamicImage::ImageRgb8(ImageBuffer::from_fn(w, h, |x, yy| {
            let p = rgb[(yy * w + x) as usize];
            Rgb([q8(p[0]), q8(p[1]), q8(p[2])])
        })),
        (Depth::U16, _, false) => DynamicImage::ImageRgb16(ImageBuffer::from_fn(w, h, |x, yy| {
            let p = rgb[(yy * w + x) as usize];
            Rgb([q16(p[0]), q16(p[1]), q16(p[2])])
        })),
        (Depth::U8, _, true) => DynamicImage::ImageRgba8(ImageBuffer::from_fn(w, h, |x, yy| {
            let p = rgb[(yy * w + x) as usize];
            Rgba([q8(p[0]), q8(p[1]), q8(p[2]), q8(p[3])])
        })),
        (Depth::U16, _, true) => DynamicImage::ImageRgba16(ImageBuffer::from_fn(w, h, |x, yy| {
            let p = rgb[(yy * w + x) as usize];
            Rgba([q16(p[0]), q16(p[1]), q16(p[2]), q16(p[3])])
        })),
    }
}

/// File extensions read as images (lower case).
pub const EXTS: [&str; 5] = ["png", "tif", "tiff", "jpg", "jpeg"];

/// Whether `p` has one of the image extensions (any case).
pub fn is_image(p: &Path) -> bool {
    p.extension().and_then(|e| e.to_str()).is_some_and(|e| EXTS.contains(&e.to_ascii_lowercase().as_str()))
}

/// The image files of `dir`, sorted; an error if there are none.
pub fn image_files(dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|f| f.is_file() && is_image(f))
        .collect();
    v.sort();
    if v.is_empty() {
        return Err(Error::Usage(format!("{}: no PNG, TIFF or JPEG files in this directory", dir.display())));
    }
    Ok(v)
}

/// Output format from the extension: png, tif/tiff, jpg/jpeg.
pub fn format_for(path: &Path) -> Result<ImageFormat> {
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "png" => Ok(ImageFormat::Png),
        "tif" | "tiff" => Ok(ImageFormat::Tiff),
        "jpg" | "jpeg" => Ok(ImageFormat::Jpeg),
        _ => Err(Error::image(path, format!("unsupported output extension {ext:?} (use .png, .tif or .jpg)"))),
    }
}

/// Encodes the frame as PNG (standard output).
pub fn encode_png(f: &Frame, level: PngLevel) -> Result<Vec<u8>> {
    let mut v = Vec::new();
    write_png(&to_dynamic(f), &mut v, level).map_err(|e| Error::image("<stdout>", format!("cannot encode: {e}")))?;
    Ok(v)
}

/// Writes the frame to `path` atomically (temp file + rename) in the format of its extension.
/// JPEG has no 16-bit or alpha: such frames are reduced to 8-bit RGB/gray there. `png`: the
/// encoder effort when the format is PNG.
pub fn save(path: &Path, f: &Frame, overwrite: bool, png: PngLevel) -> Result<()> {
    let fmt = format_for(path)?;
    let mut img = to_dynamic(f);
    if fmt == ImageFormat::Jpeg {
        img = if f.chroma.is_none() { DynamicImage::ImageLuma8(img.to_luma8()) } else { DynamicImage::ImageRgb8(img.to_rgb8()) };
    }
    if fmt == ImageFormat::Png {
        return save_png(path, &img, overwrite, png);
    }
    crate::util::atomic::write_with(path, overwrite, |w| {
        img.write_to(w, fmt).map_err(|e| Error::image(path, format!("cannot encode: {e}")))
    })
}

/// Writes `img` to `path` as PNG with `level`, atomically (the one PNG file writer: outputs,
/// side pictures, match pictures and plots).
pub fn save_png(path: &Path, img: &DynamicImage, overwrite: bool, level: PngLevel) -> Result<()> {
    crate::util::atomic::write_with(path, overwrite, |w| {
        write_png(img, w, level).map_err(|e| Error::image(path, format!("cannot encode: {e}")))
    })
}
