//! Tiles for images larger than one pass: each tile's core is extended by the network's receptive
//! radius (7 px) on every side that is inside the image, so the core of every tile equals the
//! untiled result; image borders keep the zero padding the untiled network sees (network::enhance
//! adds an edge-replicated border first, so that padding lies outside every output pixel's view).

use crate::model::{channels, RADIUS};
use crate::tensor::{Layout, Rect};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    /// Pixels this tile contributes to the output.
    pub core: Rect,
    /// Pixels the network runs on (core + halo, clipped to the image).
    pub region: Rect,
}

/// Tiles covering a w x h output with cores of at most `core` x `core`.
pub fn plan(w: usize, h: usize, core: usize) -> Vec<Tile> {
    let core = core.max(1);
    let mut tiles = Vec::new();
    for y0 in (0..h).step_by(core) {
        for x0 in (0..w).step_by(core) {
            let c = Rect { x: x0, y: y0, w: core.min(w - x0), h: core.min(h - y0) };
            let rx0 = x0.saturating_sub(RADIUS);
            let ry0 = y0.saturating_sub(RADIUS);
            let rx1 = (x0 + c.w + RADIUS).min(w);
            let ry1 = (y0 + c.h + RADIUS).min(h);
            tiles.push(Tile { core: c, region: Rect { x: rx0, y: ry0, w: rx1 - rx0, h: ry1 - ry0 } });
        }
    }
    tiles
}

/// Floats of device memory one forward pass over a region x region tile holds: every
/// activation, the input and output planes included.
pub fn workspace_floats(region: usize) -> usize {
    Layout::new(1, channels().iter().sum(), region, region).len()
}

/// The smallest tile region `Workspace::for_budget` accepts: a 33-px core plus the halo each
/// side (smaller tiles spend most of their work on the halo).
pub const MIN_REGION: usize = 2 * RADIUS + 33;

/// Largest square region whose workspace fits `budget` bytes and whose largest buffer (64
/// channels) fits one binding of `max_binding` bytes. At least 2*RADIUS + 1.
pub fn max_region(budget: u64, max_binding: u64) -> usize {
    let mut r = 2 * RADIUS + 1;
    while {
        let n = r + 8;
        let widest = channels().into_iter().max().unwrap_or(1);
        (workspace_floats(n) as u64) * 4 <= budget && (Layout::new(1, widest, n, n).bytes()) <= max_binding
    } {
        r += 8;
    }
    r
}
