// The lower Cholesky factor of one track's innovation covariance (Wojke 2017 DeepSORT
// `gating_distance`), shared by `gating.wgsl` and `gate_factor.wgsl`. Mirrors
// `crowdsort::motion::TrackBatch::gate`: project `S = P[:n, :n] + diag(R)` (R without NSA:
// xysr's fixed noise, or xyah's from the height with position weight `f0`), Cholesky of
// the leading `n` dims with pivots floored at 1e-12 (`motion::kalman::cholesky4`).
// `t` indexes the `means` (8 floats a track) and `covs` (64) bindings of the including shader:
// included only, validated inside `gating.wgsl` and `gate_factor.wgsl`.

fn innovation_factor(t: u32, xysr: bool, n: u32, f0: f32) -> array<f32, 16> {
    var r: array<f32, 4>;
    if (xysr) {
        r = array<f32, 4>(1.0, 1.0, 10.0, 10.0);
    } else {
        let wh = f0 * means[t * 8u + 3u];
        let sa = 1e-1f;
        r = array<f32, 4>(wh * wh, wh * wh, sa * sa, wh * wh);
    }
    var s: array<f32, 16>;
    for (var a = 0u; a < 4u; a++) {
        for (var c = 0u; c < 4u; c++) {
            s[a * 4u + c] = covs[t * 64u + a * 8u + c];
        }
        s[a * 4u + a] += r[a];
    }
    var l: array<f32, 16>;
    for (var j = 0u; j < n; j++) {
        var d = s[j * 4u + j];
        for (var k = 0u; k < j; k++) {
            d -= l[j * 4u + k] * l[j * 4u + k];
        }
        d = select(1e-12f, d, d > 1e-12f);
        let ljj = sqrt(d);
        l[j * 4u + j] = ljj;
        for (var a = j + 1u; a < n; a++) {
            var v = s[a * 4u + j];
            for (var k = 0u; k < j; k++) {
                v -= l[a * 4u + k] * l[j * 4u + k];
            }
            l[a * 4u + j] = v / ljj;
        }
    }
    return l;
}
