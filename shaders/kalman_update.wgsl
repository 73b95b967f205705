// Kalman measurement update of matched tracks, one thread per match (gathered states).
// xyah (Wojke 2017 DeepSORT; NSA of Du 2023 StrongSORT when `cols != 0`): `P - (K S) K^T`.
// xysr (Bewley 2016 SORT): padding cleared, Joseph form. Mirrors
// `crowdsort::motion::kalman::correct`: Cholesky of the 4x4 innovation covariance with
// pivots floored at 1e-12, a bad measurement skipped, a non-finite result marked by an
// all-NaN mean. Measurements `meas` (xyah or xysr) come from the host's
// `MotionModel::measurement`, the CPU function itself: a Vulkan compiler may legally
// simplify `(x + w) - x` to `w` and break parity.

struct Params {
    n: u32,
    cols: u32,
    base: u32,
    flag: u32,
    f0: f32,
    f1: f32,
    dim: u32,
    nseg: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> meas: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> conf: array<f32>;
@group(0) @binding(3) var<storage, read_write> means: array<f32>;
@group(0) @binding(4) var<storage, read_write> covs: array<f32>;

fn finite(v: f32) -> bool {
    return abs(v) <= 3.40282347e38;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = gid.x + gid.y * nwg.x * 64u;
    if (t >= params.n) {
        return;
    }
    var m: array<f32, 8>;
    var p: array<f32, 64>;
    for (var i = 0u; i < 8u; i++) {
        m[i] = means[t * 8u + i];
    }
    for (var i = 0u; i < 64u; i++) {
        p[i] = covs[t * 64u + i];
    }
    let z = meas[t];
    var r: array<f32, 4>;
    let xysr = params.flag != 0u;
    if (xysr) {
        r = array<f32, 4>(1.0, 1.0, 10.0, 10.0);
        m[7] = 0.0;
        for (var k = 0u; k < 8u; k++) {
            p[7u * 8u + k] = 0.0;
            p[k * 8u + 7u] = 0.0;
        }
    } else {
        let wh = params.f0 * m[3];
        var sd = array<f32, 4>(wh, wh, 1e-1f, wh);
        if (params.cols != 0u) {
            let c0 = conf[t];
            let c = select(0.0, min(c0, 1.0), c0 > 0.0);
            for (var k = 0u; k < 4u; k++) {
                sd[k] *= 1.0 - c;
            }
        }
        for (var k = 0u; k < 4u; k++) {
            r[k] = sd[k] * sd[k];
        }
    }
    // S = P[:4, :4] + diag(r), L = chol(S).
    var s: array<f32, 16>;
    for (var i = 0u; i < 4u; i++) {
        for (var j = 0u; j < 4u; j++) {
            s[i * 4u + j] = p[i * 8u + j];
        }
        s[i * 4u + i] += r[i];
    }
    var l: array<f32, 16>;
    for (var j = 0u; j < 4u; j++) {
        var d = s[j * 4u + j];
        for (var k = 0u; k < j; k++) {
            d -= l[j * 4u + k] * l[j * 4u + k];
        }
        d = select(1e-12f, d, d > 1e-12f);
        let ljj = sqrt(d);
        l[j * 4u + j] = ljj;
        for (var i = j + 1u; i < 4u; i++) {
            var v = s[i * 4u + j];
            for (var k = 0u; k < j; k++) {
                v -= l[i * 4u + k] * l[j * 4u + k];
            }
            l[i * 4u + j] = v / ljj;
        }
    }
    // K rows: solve L L^T k = P[i, :4].
    var kg: array<f32, 32>;
    for (var i = 0u; i < 8u; i++) {
        var y: array<f32, 4>;
        for (var a = 0u; a < 4u; a++) {
            var v = p[i * 8u + a];
            for (var k = 0u; k < a; k++) {
                v -= l[a * 4u + k] * y[k];
            }
            y[a] = v / l[a * 4u + a];
        }
        var x: array<f32, 4>;
        for (var c = 0u; c < 4u; c++) {
            let a = 3u - c;
            var v = y[a];
            for (var k = a + 1u; k < 4u; k++) {
                v -= l[k * 4u + a] * x[k];
            }
            x[a] = v / l[a * 4u + a];
        }
        for (var a = 0u; a < 4u; a++) {
            kg[i * 4u + a] = x[a];
        }
    }
    var inn: array<f32, 4>;
    for (var j = 0u; j < 4u; j++) {
        inn[j] = z[j] - m[j];
    }
    var nm = m;
    for (var i = 0u; i < 8u; i++) {
        for (var j = 0u; j < 4u; j++) {
            nm[i] += kg[i * 4u + j] * inn[j];
        }
    }
    var np: array<f32, 64>;
    if (xysr) {
        var ikh: array<f32, 64>;
        for (var i = 0u; i < 8u; i++) {
            ikh[i * 8u + i] = 1.0;
            for (var j = 0u; j < 4u; j++) {
                ikh[i * 8u + j] -= kg[i * 4u + j];
            }
        }
        var mm: array<f32, 64>;
        for (var i = 0u; i < 8u; i++) {
            for (var j = 0u; j < 8u; j++) {
                var v = 0.0;
                for (var k = 0u; k < 8u; k++) {
                    v += ikh[i * 8u + k] * p[k * 8u + j];
                }
                mm[i * 8u + j] = v;
            }
        }
        for (var i = 0u; i < 8u; i++) {
            for (var j = 0u; j < 8u; j++) {
                var v = 0.0;
                for (var k = 0u; k < 8u; k++) {
                    v += mm[i * 8u + k] * ikh[j * 8u + k];
                }
                var krk = 0.0;
                for (var k = 0u; k < 4u; k++) {
                    krk += kg[i * 4u + k] * r[k] * kg[j * 4u + k];
                }
                np[i * 8u + j] = v + krk;
            }
        }
    } else {
        var ks: array<f32, 32>;
        for (var i = 0u; i < 8u; i++) {
            for (var j = 0u; j < 4u; j++) {
                var v = 0.0;
                for (var k = 0u; k < 4u; k++) {
                    v += kg[i * 4u + k] * s[k * 4u + j];
                }
                ks[i * 4u + j] = v;
            }
        }
        np = p;
        for (var i = 0u; i < 8u; i++) {
            for (var j = 0u; j < 8u; j++) {
                var v = 0.0;
                for (var k = 0u; k < 4u; k++) {
                    v += ks[i * 4u + k] * kg[j * 4u + k];
                }
                np[i * 8u + j] -= v;
            }
        }
    }
    var ok = true;
    for (var i = 0u; i < 8u; i++) {
        ok = ok && finite(nm[i]);
    }
    for (var i = 0u; i < 64u; i++) {
        ok = ok && finite(np[i]);
    }
    // A bad measurement leaves the state unchanged; a non-finite result from good inputs
    // leaves an all-NaN mean, for the host to re-initiate the track.
    var inputs_ok = finite(z.x) && finite(z.y) && finite(z.z) && finite(z.w);
    for (var k = 0u; k < 4u; k++) {
        inputs_ok = inputs_ok && finite(r[k]);
    }
    if (inputs_ok) {
        m = nm;
        p = np;
        if (!ok) {
            for (var i = 0u; i < 8u; i++) {
                m[i] = bitcast<f32>(0x7fc00000u);
            }
        }
    }
    for (var i = 0u; i < 8u; i++) {
        means[t * 8u + i] = m[i];
    }
    for (var i = 0u; i < 64u; i++) {
        covs[t * 64u + i] = p[i];
    }
}
