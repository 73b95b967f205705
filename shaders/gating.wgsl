// Squared Mahalanobis gating distances, tracks x detections (Wojke 2017 DeepSORT
// `gating_distance`), one thread per track: its Cholesky factor once, then every
// detection. Mirrors `crowdsort::motion::gating`: project
// `S = P[:n, :n] + diag(R)` (R without NSA), Cholesky of the leading n = 4 (or 2 with
// `only_position`) dims, forward substitution, sum of squares; non-finite gives infinity.
// Detections arrive as measurements (xyah / xysr) from the host's
// `MotionModel::measurement`, as in `kalman_update.wgsl`.
// `flag` bit 0: xysr model; bit 1: only_position. `f0`: xyah position weight.
// The factor is `innovation_factor` of `gate_common.wgsl` (prepended when built).
// requires: gate_common.wgsl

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
    let l = innovation_factor(i, xysr, n, params.f0);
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
