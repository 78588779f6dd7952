// winograd_input: the input transform of Winograd's F(m x m, r x r) for one chunk of tiles:
// V[q][ci][t] = (B^T d B)[q] for each tile t of the chunk and input channel ci, where d is the
// alpha x alpha window (alpha = m + r - 1) of input channel ci whose top-left pixel is
// (ty m - r/2, tx m - r/2): zero outside the image (the convolution's padding, and the tiles
// that overhang the right and bottom edges).
//
// Input: the padded activation layout (planes of rows x pitch, interior at (border, border)).
// Tiles: t_global = t0 + t = (n tiles_y + ty) tiles_x + tx; t_global >= tiles writes zeros (the
// chunk is rounded up to whole vec4 groups for winograd_gemm).
// Transform buffer: B^T (alpha x alpha, row-major) at 0, then A^T (m x alpha) at alpha^2: the
// matrices `cpu::Transform` generates from the Cook-Toom points.
// Grid: ceil(tc / 64) x cin x 1, workgroup (64, 1, 1), one (tile, channel) per invocation (the
// channel from the workgroup id, uniform across the workgroup).
// Params: the layout winograd_output shares (`WinogradTileParams`; channels = cin here).
// Bindings: 0 uniform Params, 1 storage read x, 2 storage read transform, 3 storage read_write v.

struct Params {
    channels: u32,
    h: u32,
    w: u32,
    pitch: u32,
    rows: u32,
    border: u32,
    tiles_x: u32,
    tiles_y: u32,
    tiles: u32,
    t0: u32,
    tc: u32,
    m: u32,
    alpha: u32,
    half: u32,
    relu: u32,
    bias_offset: u32,
}

// One pipeline per variant (the loops unroll and the windows stay in registers): ALPHA = m + r - 1,
// MT = m, HALF = r / 2; the same values are in Params for the host's checks.
override ALPHA: u32 = 8u;
override MT: u32 = 4u;
override HALF: u32 = 2u;

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> x: array<f32>;
@group(0) @binding(2) var<storage, read> tf: array<f32>;
@group(0) @binding(3) var<storage, read_write> v: array<f32>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let t = gid.x;
    let ci = wid.y;
    if (t >= P.tc || ci >= P.channels) {
        return;
    }
    let a = ALPHA;
    let tg = P.t0 + t;
    let stride = P.channels * P.tc;
    let out0 = ci * P.tc + t;
    if (tg >= P.tiles) {
        for (var q = 0u; q < a * a; q++) {
            v[q * stride + out0] = 0.0;
        }
        return;
    }
    let tx = tg % P.tiles_x;
    let ty = (tg / P.tiles_x) % P.tiles_y;
    let n = tg / (P.tiles_x * P.tiles_y);
    let x0 = i32(tx * MT) - i32(HALF);
    let y0 = i32(ty * MT) - i32(HALF);
    let plane = (n * P.channels + ci) * P.rows;
    var d: array<f32, 64>;
    for (var i = 0u; i < a; i++) {
        let yy = y0 + i32(i);
        for (var j = 0u; j < a; j++) {
            let xx = x0 + i32(j);
            var val = 0.0;
            if (yy >= 0 && xx >= 0 && yy < i32(P.h) && xx < i32(P.w)) {
                val = x[(plane + u32(yy) + P.border) * P.pitch + u32(xx) + P.border];
            }
            d[i * 8u + j] = val;
        }
    }
    // e = B^T d, then V = e B (B = (B^T)^T).
    var e: array<f32, 64>;
    for (var i = 0u; i < a; i++) {
        for (var j = 0u; j < a; j++) {
            var s = 0.0;
            for (var k = 0u; k < a; k++) {
                s += tf[i * a + k] * d[k * 8u + j];
            }
            e[i * 8u + j] = s;
        }
    }
    for (var i = 0u; i < a; i++) {
        for (var j = 0u; j < a; j++) {
            var s = 0.0;
            for (var k = 0u; k < a; k++) {
                s += e[i * 8u + k] * tf[j * a + k];
            }
            v[(i * a + j) * stride + out0] = s;
        }
    }
}
