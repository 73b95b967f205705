// Squared Mahalanobis gating distances, tracks x detections (Wojke 2017 DeepSORT
// `gating_distance`), one thread per track: its Cholesky factor once, then every
// detection. Mirrors `crowdsort::motion::gating`: project
// `S = P[:n, :n] + diag(R)` (R without NSA), Cholesky of the leading n = 4 (or 2 with
// `only_position`) dims, forward substitution, sum of squares; non-finite gives infinity.
// Detections arrive as measurements (xyah / xysr) from the host's
// `MotionModel::measurement`, as in `kalman_update.wgsl`.
// `flag` bit 0: xysr model; bit 1: only_position. `f0`: xyah position weight.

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
@group(0) @binding(1) var<storage, read> means: array<f32>;
@group(0) @binding(2) var<storage, read> covs: array<f32>;
@group(0) @binding(3) var<storage, read> meas: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> out: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * 64u;
    if (i >= params.n) {
        return;
    }
    let xysr = (params.flag & 1u) != 0u;
    let n = select(4u, 2u, (params.flag & 2u) != 0u);
    var r: array<f32, 4>;
    if (xysr) {
        r = array<f32, 4>(1.0, 1.0, 10.0, 10.0);
    } else {
        let wh = params.f0 * means[i * 8u + 3u];
        let sa = 1e-1f;
        r = array<f32, 4>(wh * wh, wh * wh, sa * sa, wh * wh);
    }
    var s: array<f32, 16>;
    for (var a = 0u; a < 4u; a++) {
        for (var c = 0u; c < 4u; c++) {
            s[a * 4u + c] = covs[i * 64u + a * 8u + c];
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
    for (var c = 0u; c < params.cols; c++) {
        let z = meas[c];
        var y: array<f32, 4>;
        var sq = 0.0;
        for (var a = 0u; a < n; a++) {
            var v = z[a] - means[i * 8u + a];
            for (var k = 0u; k < a; k++) {
                v -= l[a * 4u + k] * y[k];
            }
            y[a] = v / l[a * 4u + a];
            sq += y[a] * y[a];
        }
        out[i * params.cols + c] = select(bitcast<f32>(0x7f800000u), sq, abs(sq) <= 3.40282347e38);
    }
}
