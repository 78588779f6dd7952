// winograd_output: the output transform of Winograd's F(m x m, r x r) with the bias and the
// ReLU fused: Y = A^T M A + b (then max(0, .) when relu; b = 0 when Params.bias is 0, as for the
// input gradient) for each tile t of the chunk and output channel co, written into the padded
// activation layout where the tile lies inside the image (tiles overhang the right and bottom
// edges).
//
// M: [alpha^2][cout][tc] (winograd_gemm); bias: cout floats at bias_offset of the flat parameter
// buffer. PAD, ALPHA, MT, apply_at (A^T times one column) and tile_column / tile_row are generated per variant and appended,
// as in winograd_input.
// Grid: ceil(tc / 64) x cout x 1, workgroup (64, 1, 1), one (tile, channel) per invocation.
// Params: the layout winograd_input shares (`WinogradTileParams`; channels = cout here).
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read m, 2 storage read params, 3 storage read_write y.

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
    let stride = P.channels * P.tc;
    let base = co * P.tc + t;
    var d: array<f32, 64>;
    for (var q = 0u; q < a * a; q++) {
        d[(q / a) * 8u + q % a] = mm[q * stride + base];
    }
    // e = A^T M column by column (m x alpha), then Y = e A row by row (m x m).
    var e: array<f32, 64>;
    for (var j = 0u; j < a; j++) {
        let c = apply_at(tile_column(&d, j));
        for (var i = 0u; i < m; i++) {
            e[i * 8u + j] = c[i];
        }
    }
    let tx = tg % P.tiles_x;
    let ty = (tg / P.tiles_x) % P.tiles_y;
    let n = tg / (P.tiles_x * P.tiles_y);
    var b = 0.0;
    if (P.bias != 0u) {
        b = params[P.bias_offset + co];
    }
    let plane = (n * P.channels + co) * P.rows;
    for (var i = 0u; i < m; i++) {
        let yy = ty * m + i;
        if (yy >= P.h) {
            break;
        }
        let r = apply_at(tile_row(&e, i));
        for (var j = 0u; j < m; j++) {
            let xx = tx * m + j;
            if (xx >= P.w) {
                break;
            }
            var s = b + r[j];
            if (P.relu != 0u) {
                s = max(s, 0.0);
            }
            y[(plane + yy + PAD) * P.pitch + xx + PAD] = s;
        }
    }
}
