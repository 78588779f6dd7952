// winograd_output: the output transform of Winograd's F(m x m, r x r) with the bias and the
// ReLU fused: Y = A^T M A + b (then max(0, .) when relu) for each tile t of the chunk and
// output channel co, written into the padded activation layout where the tile lies inside the
// image (tiles overhang the right and bottom edges).
//
// M: [alpha^2][cout][tc] (winograd_gemm); transform buffer as winograd_input's (A^T at alpha^2);
// bias: cout floats at bias_offset of the flat parameter buffer.
// Grid: ceil(tc / 64) x cout x 1, workgroup (64, 1, 1), one (tile, channel) per invocation.
// Params: the layout winograd_input shares (`WinogradTileParams`; channels = cout here).
// Bindings: 0 uniform Params, 1 storage read m, 2 storage read transform, 3 storage read params,
// 4 storage read_write y.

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

// One pipeline per variant, as winograd_input: ALPHA = m + r - 1, MT = m.
override ALPHA: u32 = 8u;
override MT: u32 = 4u;

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> mm: array<f32>;
@group(0) @binding(2) var<storage, read> tf: array<f32>;
@group(0) @binding(3) var<storage, read> params: array<f32>;
@group(0) @binding(4) var<storage, read_write> y: array<f32>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let t = gid.x;
    let co = wid.y;
    let tg = P.t0 + t;
    if (t >= P.tc || co >= P.channels || tg >= P.tiles) {
        return;
    }
    let a = ALPHA;
    let m = MT;
    let at0 = a * a;
    let stride = P.channels * P.tc;
    let base = co * P.tc + t;
    var d: array<f32, 64>;
    for (var q = 0u; q < a * a; q++) {
        d[(q / a) * 8u + q % a] = mm[q * stride + base];
    }
    // e = A^T M (m x alpha), then Y = e A (m x m).
    var e: array<f32, 64>;
    for (var i = 0u; i < m; i++) {
        for (var j = 0u; j < a; j++) {
            var s = 0.0;
            for (var k = 0u; k < a; k++) {
                s += tf[at0 + i * a + k] * d[k * 8u + j];
            }
            e[i * 8u + j] = s;
        }
    }
    let tx = tg % P.tiles_x;
    let ty = (tg / P.tiles_x) % P.tiles_y;
    let n = tg / (P.tiles_x * P.tiles_y);
    let b = params[P.bias_offset + co];
    let plane = (n * P.channels + co) * P.rows;
    for (var i = 0u; i < m; i++) {
        let yy = ty * m + i;
        if (yy >= P.h) {
            break;
        }
        for (var j = 0u; j < m; j++) {
            let xx = tx * m + j;
            if (xx >= P.w) {
                break;
            }
            var s = b;
            for (var k = 0u; k < a; k++) {
                s += e[i * 8u + k] * tf[at0 + j * a + k];
            }
            if (P.relu != 0u) {
                s = max(s, 0.0);
            }
            y[(plane + yy + P.border) * P.pitch + xx + P.border] = s;
        }
    }
}
