//! Fuzzes the image input path `ten enhance`/`eval`/`train` use: header check, pixel limit,
//! decode, mapping to planes. Any panic, abort or allocation beyond the limit is a bug.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use ten::imageio::{load_bytes, LoadLimits, Range};

// Small enough that a bomb header cannot exhaust the fuzzer's memory (-rss_limit_mb); the
// limit is the same check users get from --max-pixels.
const MAX_PIXELS: u64 = 1 << 22;

fuzz_target!(|data: &[u8]| {
    for range in [Range::Auto, Range::Full] {
        if let Ok(f) = load_bytes(data, Path::new("fuzz.png"), LoadLimits { max_pixels: MAX_PIXELS }, range) {
            let (w, h) = (f.luma.w, f.luma.h);
            assert!(w > 0 && h > 0 && (w * h) as u64 <= MAX_PIXELS, "{w}x{h} passed the limit");
            assert!(f.luma.data.iter().all(|v| v.is_finite()), "non-finite luma");
            // The encoder must accept whatever the decoder produced (the output path).
            ten::imageio::encode_png(&f, ten::imageio::PngLevel::default()).expect("re-encoding a decoded frame");
        }
    }
});
