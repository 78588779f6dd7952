// conv2d_pack: rearranges one layer's weights from the flat parameter buffer (standard layout
// W[co][ci][ky][kx] at w_off, b[co] at b_off) into conv2d's vec4-over-output-channel layout.
//
// flip = 0 (forward):  out[((cob*Cin + ci)*k + ky)*k + kx][j] = W[4cob+j][ci][ky][kx], then bias.
// flip = 1 (backward input, dX = conv(dY, W^T flipped)): the packed conv has Cin' = Cout and
//   Cout' = Cin: out[((cob*Cout + co)*k + ky)*k + kx][j] = W[co][4cob+j][k-1-ky][k-1-kx], bias 0.
// Channels past the real count are zero, so conv2d may compute them and discard them.
//
// Grid: ceil(total/64) x 1 x 1, workgroup 64, one invocation per output vec4,
// total = cobs*cin_p*k*k + cobs (cin_p, cobs of the packed conv).
// Bindings, declared from the launcher (`spec!`, `params!`): 0 uniform Params P, 1 storage read params (flat f32), 2 storage read_write out (vec4).

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.total) {
        return;
    }
    let kk = P.k * P.k;
    // Channel counts as seen by the packed (consumer) convolution.
    var pin = P.cin;
    var pout = P.cout;
    if (P.flip != 0u) {
        pin = P.cout;
        pout = P.cin;
    }
    let cobs = (pout + 3u) / 4u;
    let nw = cobs * pin * kk;
    var v = vec4<f32>(0.0);
    if (i >= nw) {
        let cob = i - nw;
        if (P.flip == 0u) {
            for (var j = 0u; j < 4u; j++) {
                let co = cob * 4u + j;
                if (co < P.cout) {
                    v[j] = src[P.b_off + co];
                }
            }
        }
        dst[i] = v;
        return;
    }
    let t = i % kk;
    let ky = t / P.k;
    let kx = t % P.k;
    let ci_p = (i / kk) % pin;
    let cob = i / (kk * pin);
    for (var j = 0u; j < 4u; j++) {
        let co_p = cob * 4u + j;
        if (co_p < pout) {
            if (P.flip == 0u) {
                v[j] = src[P.w_off + ((co_p * P.cin + ci_p) * P.k + ky) * P.k + kx];
            } else {
                // co_p is the original input channel, ci_p the original output channel.
                v[j] = src[P.w_off + ((ci_p * P.cin + co_p) * P.k + (P.k - 1u - ky)) * P.k + (P.k - 1u - kx)];
            }
        }
    }
    dst[i] = v;
}
