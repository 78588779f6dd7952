// winograd_input: the input transform of Winograd's F(m x m, r x r) for one chunk of tiles:
// V[q][ci][t] = (B^T d B)[q] for each tile t of the chunk and input channel ci, where d is the
// alpha x alpha window (alpha = m + r - 1) of input channel ci whose top-left pixel is
// (ty m - r/2, tx m - r/2): zero outside the image (the convolution's padding, and the tiles
// that overhang the right and bottom edges).
//
// Input: the padded activation layout (planes of rows x pitch, interior at (PAD, PAD)), read as
// vec4: the pitch is a multiple of 8, so with m = 4 every tile's window starts at the same offset
// in its vec4s, and a window row is two or three vec4 loads instead of alpha scalar ones.
// Tiles: t_global = t0 + t = (n tiles_y + ty) tiles_x + tx; t_global >= tiles writes zeros (the
// chunk is rounded up to whole vec4 groups for winograd_gemm).
// The transform: PAD (`engine::tensor::PAD`), ALPHA (= m + r - 1), MT (= m), HALF (= r / 2) and apply_bt (B^T times one
// column; tile_column / tile_row read the 8 x 8 working tiles) are generated per variant by `kernels::cook_toom::Transform::wgsl` from the Cook-Toom
// points and appended to this text (`KernelSpec::prelude`), so the matrices are literals the
// compiler folds, zeros and ones included, and never loaded.
// Grid: ceil(tc / 64) x cin x 1, workgroup (64, 1, 1), one (tile, channel) per invocation (the
// channel from the workgroup id, uniform across the workgroup).
// Params: the layout winograd_output shares (`WinogradTileParams`; channels = cin here).
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read x, 2 storage read_write v.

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
    // The first float of the window's row in its first vec4 (m = 4: the same for every tile).
    let o = (PAD - HALF) % 4u;
    var d: array<f32, 64>;
    for (var i = 0u; i < a; i++) {
        let yy = y0 + i32(i);
        if (yy < 0 || yy >= i32(P.h)) {
            continue;
        }
        let row = (plane + u32(yy) + PAD) * P.pitch;
        var r: array<f32, 12>;
        if (MT == 4u) {
            let vb = row / 4u + tx;
            for (var k = 0u; k < (o + a + 3u) / 4u; k++) {
                let q = x[vb + k];
                r[4u * k] = q.x;
                r[4u * k + 1u] = q.y;
                r[4u * k + 2u] = q.z;
                r[4u * k + 3u] = q.w;
            }
        } else {
            for (var j = 0u; j < a; j++) {
                let f = row + u32(x0 + i32(j) + i32(PAD));
                r[o + j] = x[f / 4u][f % 4u];
            }
        }
        for (var j = 0u; j < a; j++) {
            let xx = x0 + i32(j);
            d[i * 8u + j] = select(0.0, r[o + j], xx >= 0 && xx < i32(P.w));
        }
    }
    // e = B^T d column by column, then V = e B row by row (each row of V is B^T times a row of e).
    var e: array<f32, 64>;
    for (var j = 0u; j < a; j++) {
        let c = apply_bt(tile_column(&d, j));
        for (var i = 0u; i < a; i++) {
            e[i * 8u + j] = c[i];
        }
    }
    for (var i = 0u; i < a; i++) {
        let r = apply_bt(tile_row(&e, i));
        for (var j = 0u; j < a; j++) {
            v[(i * a + j) * stride + out0] = r[j];
        }
    }
}
