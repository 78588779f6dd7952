// load_probe: what one kind of load costs on this adapter, beside plain multiply-adds. Each
// invocation runs ITERS iterations of 8 independent accumulators; MODE (pipeline constant)
// picks what feeds them: 0 = a computed value (the baseline), 1 = an SSBO load whose address
// differs per lane, 2 = an SSBO load whose address is the same for every lane, 3 = textureLoad
// from an r32float texture (per-lane coordinates), 4 = the same from rgba32float (4 values per
// load), 5 = a workgroup-memory load (per-lane address), 6 = subgroupShuffle with a per-lane
// index, 7 = subgroupBroadcast with a constant lane, 8 = an SSBO load at consecutive addresses
// across the lanes (x[base + lane]), 9 = the baseline plus a per-lane SSBO store of each value. The loop runs inside a loop, as in every
// conv kernel, so lavapipe keeps an execution mask around each load.
// Grid: groups x 1 x 1, workgroup 64. Bindings: 0 storage read xs, 1 storage read_write out,
// 2 texture r32float, 3 texture rgba32float.

override MODE: u32 = 0u;
override ITERS: u32 = 256u;

@group(0) @binding(0) var<storage, read> xs: array<f32>;
@group(0) @binding(1) var<storage, read_write> out: array<f32>;
@group(0) @binding(2) var t1: texture_2d<f32>;
@group(0) @binding(3) var t4: texture_2d<f32>;

var<workgroup> sh: array<f32, 1024>;

fn feed(k: u32, i: u32, lane: u32, sid: u32, a: f32) -> f32 {
    switch MODE {
        case 1u: { return xs[(lane * 16u + i * 8u + k) & 65535u]; }
        case 2u: { return xs[(i * 8u + k) & 65535u]; }
        case 3u: { return textureLoad(t1, vec2<u32>((lane + k) & 255u, i & 255u), 0).x; }
        case 4u: {
            let t = textureLoad(t4, vec2<u32>((lane + k) & 255u, i & 255u), 0);
            return t.x + t.y + t.z + t.w;
        }
        case 5u: { return sh[(lane * 16u + i * 8u + k) & 1023u]; }
        case 6u: { return subgroupShuffle(a, (sid + k + i) & 7u); }
        case 7u: { return subgroupBroadcast(a, 3u); }
        case 8u: { return xs[((i * 8u + k) * 64u + (lane & 63u)) & 65535u]; }
        case 9u: {
            out[(lane * 8u + k) % arrayLength(&out)] = a;
            return f32(i + k);
        }
        default: { return f32(i + k); }
    }
}

@compute @workgroup_size(64, 1, 1)
fn main(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
    @builtin(subgroup_invocation_id) sid: u32,
) {
    for (var j = li; j < 1024u; j += 64u) {
        sh[j] = f32(j);
    }
    workgroupBarrier();
    let lane = gid.x;
    var a0 = f32(lane);
    var a1 = a0 + 1.0;
    var a2 = a0 + 2.0;
    var a3 = a0 + 3.0;
    var a4 = a0 + 4.0;
    var a5 = a0 + 5.0;
    var a6 = a0 + 6.0;
    var a7 = a0 + 7.0;
    for (var r = 0u; r < 1u + (lane >> 30u); r++) {
        for (var i = 0u; i < ITERS; i++) {
            a0 = fma(a0, 0.999, feed(0u, i, lane, sid, a0));
            a1 = fma(a1, 0.999, feed(1u, i, lane, sid, a1));
            a2 = fma(a2, 0.999, feed(2u, i, lane, sid, a2));
            a3 = fma(a3, 0.999, feed(3u, i, lane, sid, a3));
            a4 = fma(a4, 0.999, feed(4u, i, lane, sid, a4));
            a5 = fma(a5, 0.999, feed(5u, i, lane, sid, a5));
            a6 = fma(a6, 0.999, feed(6u, i, lane, sid, a6));
            a7 = fma(a7, 0.999, feed(7u, i, lane, sid, a7));
        }
    }
    out[lane] = a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7;
}
