// conv2d: Y = conv(X, W) + b, optional fused ReLU. Square kernel k (odd, <= 7), zero padding (k-1)/2,
// stride 1, so Y has X's spatial size.
//
// Layout ("padded activation", see src/engine/tensor.rs): N x C x rows x pitch, row-major, f32, with a zero
// border of PAD = 3 pixels left/top and pitch = align8(W) + 8, rows = H + 6. Element (n, c, y, x)
// lives at ((n*C + c)*rows + y + 3)*pitch + x + 3. The border is never written, so reads at
// y - p .. y + p and x - p .. x + 7 + p need no bounds checks: that is what makes this kernel fast.
//
// Weights: `conv2d_pack` output, vec4 over 4 output channels: wt[((cob*Cin + ci)*k + ky)*k + kx]
// holds W[4cob..4cob+3][ci][ky][kx]; then cobs bias vec4s at wt[cobs*Cin*k*k + cob].
//
// Register blocking: one invocation = 8 consecutive x pixels x 4 output channels (8 vec4
// accumulators, 32 FMAs per scalar input load thanks to a sliding window along kx). With the
// pipeline constant COB2 = true (variant `conv2d_c8`) it also does the next 4 output channels:
// 64 FMAs per input load, at the price of 16 accumulators (register pressure).
// Grid: x = tiles, y = 1, z = N*cobs (N*ceil(cobs/2) with COB2), workgroup 64. Two mappings of
// the 64 invocations to (register block xb, row oy), chosen by the host for the least idle lanes:
// tiles_x > 0: 8 x 8 tiles (8 blocks wide, 8 rows high; rows shared by a tile stay in cache),
//   tiles = tiles_x * ceil(H/8);
// tiles_x = 0: blocks numbered row after row (xb = i % xblocks), tiles = ceil(xblocks*H/64), so
//   narrow images (36-px training patches) leave no lane idle.
// n and cob come from workgroup_id so the weight loads are uniform across the workgroup (one
// load, broadcast).
//
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read X, 2 storage read wt, 3 storage read_write Y.

// PAD (the activation layout's zero border) is appended from `engine::tensor::PAD`
// (`KernelSpec::prelude`).
override COB2: bool = false;

fn finish(v: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    let o = v + b;
    if (P.relu != 0u) {
        return max(o, vec4<f32>(0.0));
    }
    return o;
}

// Writes the 4 channels of one pixel, skipping channels past Cout and pixels past W.
fn store(n: u32, cob: u32, oy: u32, ox: u32, v: vec4<f32>) {
    if (ox >= P.w) {
        return;
    }
    let plane = P.rows * P.pitch;
    let pix = (oy + PAD) * P.pitch + ox + PAD;
    for (var j = 0u; j < 4u; j++) {
        let co = cob * 4u + j;
        if (co < P.cout) {
            y[(n * P.cout + co) * plane + pix] = v[j];
        }
    }
}

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(local_invocation_index) li: u32, @builtin(workgroup_id) wid: vec3<u32>) {
    // Output-channel blocks handled per workgroup-z slice: 1, or 2 with COB2.
    let zper = select(P.cobs, (P.cobs + 1u) / 2u, COB2);
    let n = wid.z / zper;
    let cob = (wid.z % zper) * select(1u, 2u, COB2);
    var xb: u32;
    var oy: u32;
    if (P.tiles_x > 0u) {
        xb = (wid.x % P.tiles_x) * 8u + li % 8u;
        oy = (wid.x / P.tiles_x) * 8u + li / 8u;
    } else {
        let i = wid.x * 64u + li;
        xb = i % P.xblocks;
        oy = i / P.xblocks;
    }
    if (xb >= P.xblocks || oy >= P.h) {
        return;
    }
    let p = (P.k - 1u) / 2u;
    // Input buffers carry a 3-pixel border; a k-kernel needs p of it.
    let off = PAD - p;
    let plane = P.rows * P.pitch;
    let x0 = xb * 8u;
    let kk = P.k * P.k;

    var a0 = vec4<f32>(0.0);
    var a1 = vec4<f32>(0.0);
    var a2 = vec4<f32>(0.0);
    var a3 = vec4<f32>(0.0);
    var a4 = vec4<f32>(0.0);
    var a5 = vec4<f32>(0.0);
    var a6 = vec4<f32>(0.0);
    var a7 = vec4<f32>(0.0);
    var b0 = vec4<f32>(0.0);
    var b1 = vec4<f32>(0.0);
    var b2 = vec4<f32>(0.0);
    var b3 = vec4<f32>(0.0);
    var b4 = vec4<f32>(0.0);
    var b5 = vec4<f32>(0.0);
    var b6 = vec4<f32>(0.0);
    var b7 = vec4<f32>(0.0);
    // The next block's weights start Cin*k*k vec4s later; past the last block the reads hit the
    // bias or are clamped, and those channels are never stored.
    let next = P.cin * kk;

    for (var ci = 0u; ci < P.cin; ci++) {
        let ibase = (n * P.cin + ci) * plane + (oy + off) * P.pitch + x0 + off;
        let wbase = (cob * P.cin + ci) * kk;
        for (var ky = 0u; ky < P.k; ky++) {
            let r = ibase + ky * P.pitch;
            var v0 = x[r];
            var v1 = x[r + 1u];
            var v2 = x[r + 2u];
            var v3 = x[r + 3u];
            var v4 = x[r + 4u];
            var v5 = x[r + 5u];
            var v6 = x[r + 6u];
            let wrow = wbase + ky * P.k;
            for (var kx = 0u; kx < P.k; kx++) {
                let v7 = x[r + kx + 7u];
                let wv = wt[wrow + kx];
                a0 = fma(vec4<f32>(v0), wv, a0);
                a1 = fma(vec4<f32>(v1), wv, a1);
                a2 = fma(vec4<f32>(v2), wv, a2);
                a3 = fma(vec4<f32>(v3), wv, a3);
                a4 = fma(vec4<f32>(v4), wv, a4);
                a5 = fma(vec4<f32>(v5), wv, a5);
                a6 = fma(vec4<f32>(v6), wv, a6);
                a7 = fma(vec4<f32>(v7), wv, a7);
                if (COB2) {
                    let wv2 = wt[wrow + kx + next];
                    b0 = fma(vec4<f32>(v0), wv2, b0);
                    b1 = fma(vec4<f32>(v1), wv2, b1);
                    b2 = fma(vec4<f32>(v2), wv2, b2);
                    b3 = fma(vec4<f32>(v3), wv2, b3);
                    b4 = fma(vec4<f32>(v4), wv2, b4);
                    b5 = fma(vec4<f32>(v5), wv2, b5);
                    b6 = fma(vec4<f32>(v6), wv2, b6);
                    b7 = fma(vec4<f32>(v7), wv2, b7);
                }
                v0 = v1;
                v1 = v2;
                v2 = v3;
                v3 = v4;
                v4 = v5;
                v5 = v6;
                v6 = v7;
            }
        }
    }

    let b = wt[P.cobs * P.cin * kk + cob];
    store(n, cob, oy, x0 + 0u, finish(a0, b));
    store(n, cob, oy, x0 + 1u, finish(a1, b));
    store(n, cob, oy, x0 + 2u, finish(a2, b));
    store(n, cob, oy, x0 + 3u, finish(a3, b));
    store(n, cob, oy, x0 + 4u, finish(a4, b));
    store(n, cob, oy, x0 + 5u, finish(a5, b));
    store(n, cob, oy, x0 + 6u, finish(a6, b));
    store(n, cob, oy, x0 + 7u, finish(a7, b));
    if (COB2 && cob + 1u < P.cobs) {
        let c = wt[P.cobs * P.cin * kk + cob + 1u];
        store(n, cob + 1u, oy, x0 + 0u, finish(b0, c));
        store(n, cob + 1u, oy, x0 + 1u, finish(b1, c));
        store(n, cob + 1u, oy, x0 + 2u, finish(b2, c));
        store(n, cob + 1u, oy, x0 + 3u, finish(b3, c));
        store(n, cob + 1u, oy, x0 + 4u, finish(b4, c));
        store(n, cob + 1u, oy, x0 + 5u, finish(b5, c));
        store(n, cob + 1u, oy, x0 + 6u, finish(b6, c));
        store(n, cob + 1u, oy, x0 + 7u, finish(b7, c));
    }
}
