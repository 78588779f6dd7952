//! Tiles for images larger than one pass: each tile's core is extended by the network's receptive
//! radius (7 px) on every side that is inside the image, so the core of every tile equals the
//! untiled result; image borders keep the zero padding the untiled network sees (network::enhance
//! adds an edge-replicated border first, so that padding lies outside every output pixel's view).

use crate::engine::tensor::{Layout, Rect};
use crate::net::model::{channels, RADIUS};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    /// Pixels this tile contributes to the output.
    pub core: Rect,
    /// Pixels the network runs on (core + halo, clipped to the image).
    pub region: Rect,
}

/// Tiles covering a w x h output with cores of at most `core` x `core`.
pub fn plan(w: usize, h: usize, core: usize) -> Vec<Tile> {
    grid(w, h, Rect { x: 0, y: 0, w, h }, core, core)
}

/// Tiles whose cores partition `keep` (a rectangle of a w x h output) in cores of at most
/// `cw` x `ch`; each region is its core plus the halo, clipped to the w x h output.
pub fn grid(w: usize, h: usize, keep: Rect, cw: usize, ch: usize) -> Vec<Tile> {
    let (cw, ch) = (cw.max(1), ch.max(1));
    let mut tiles = Vec::new();
    for y0 in (keep.y..keep.y + keep.h).step_by(ch) {
        for x0 in (keep.x..keep.x + keep.w).step_by(cw) {
            let c = Rect { x: x0, y: y0, w: cw.min(keep.x + keep.w - x0), h: ch.min(keep.y + keep.h - y0) };
            let rx0 = x0.saturating_sub(RADIUS);
            let ry0 = y0.saturating_sub(RADIUS);
            let rx1 = (x0 + c.w + RADIUS).min(w);
            let ry1 = (y0 + c.h + RADIUS).min(h);
            tiles.push(Tile { core: c, region: Rect { x: rx0, y: ry0, w: rx1 - rx0, h: ry1 - ry0 } });
        }
    }
    tiles
}

/// Longest side of a tile region: keeps every kernel's grid far below 65,535 workgroups per
/// dimension whatever the image's shape.
pub const MAX_SIDE: usize = 16384;

/// Pixels of work charged to each tile beyond its region's area (a submission, a read-back, the
/// clears; a 64 x 64 tile's worth): a tie-breaker that prefers fewer tiles.
const TILE_COST: usize = 4096;

/// Tiles for `keep` of a w x h output that follow the image's shape: one tile if its region
/// `fits`, else one row of wide tiles (a strip), one column of tall ones, or squares, whichever
/// computes the fewest pixels (halo included). `fits(rw, rh)`: a region of rw x rh fits the
/// workspace; it must hold for some square of side >= 2 * RADIUS + 1 and grow monotonically.
pub fn shaped(w: usize, h: usize, keep: Rect, fits: impl Fn(usize, usize) -> bool) -> Vec<Tile> {
    let fits = |rw: usize, rh: usize| rw <= MAX_SIDE && rh <= MAX_SIDE && fits(rw, rh);
    // Extent of the region of a core spanning all of keep along one axis.
    let span = |x0: usize, len: usize, total: usize| (x0 + len + RADIUS).min(total) - x0.saturating_sub(RADIUS);
    let (fw, fh) = (span(keep.x, keep.w, w), span(keep.y, keep.h, h));
    // Largest r in lo..=hi with ok(r) (ok is monotone), if any.
    let largest = |lo: usize, hi: usize, ok: &dyn Fn(usize) -> bool| {
        if lo > hi || !ok(lo) {
            return None;
        }
        let (mut a, mut b) = (lo, hi);
        while a < b {
            let m = (a + b).div_ceil(2);
            if ok(m) {
                a = m;
            } else {
                b = m - 1;
            }
        }
        Some(a)
    };
    let min = 2 * RADIUS + 1;
    if fits(fw, fh) {
        return grid(w, h, keep, keep.w, keep.h);
    }
    let mut options = Vec::new();
    if let Some(rw) = largest(min, fw, &|r| fits(r, fh)) {
        options.push(grid(w, h, keep, rw - 2 * RADIUS, keep.h));
    }
    if let Some(rh) = largest(min, fh, &|r| fits(fw, r)) {
        options.push(grid(w, h, keep, keep.w, rh - 2 * RADIUS));
    }
    let side = largest(min, fw.max(fh), &|r| fits(r, r)).unwrap_or(min);
    options.push(grid(w, h, keep, side - 2 * RADIUS, side - 2 * RADIUS));
    let cost = |t: &Vec<Tile>| t.iter().map(|t| t.region.w * t.region.h + TILE_COST).sum::<usize>();
    options.into_iter().min_by_key(cost).unwrap_or_default()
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
