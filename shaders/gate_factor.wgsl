// The Mahalanobis gates of device-resident tracks (Wojke 2017 DeepSORT): for each listed
// slot, the lower Cholesky factor of its innovation covariance (`innovation_factor` of
// `gate_common.wgsl`), packed row by row as its 10 lower entries (`l00, l10, l11, l20, ...`).
// The host, which holds the means, measures its candidate detections with them
// (`crowdsort::motion::Gate`), so a gated stage reads back 40 bytes a track instead of the
// 256 of its covariance.
// `flag` bit 0: xysr model; bit 1: only_position. `f0`: xyah position weight.
// requires: gate_common.wgsl

struct Params {
    n: u32,
    flag: u32,
    f0: f32,
    pad: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> slots: array<u32>;
@group(0) @binding(2) var<storage, read> means: array<f32>;
@group(0) @binding(3) var<storage, read> covs: array<f32>;
@group(0) @binding(4) var<storage, read_write> out: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * 64u;
    if (i >= params.n) {
        return;
    }
    let xysr = (params.flag & 1u) != 0u;
    let n = select(4u, 2u, (params.flag & 2u) != 0u);
    let l = innovation_factor(slots[i], xysr, n, params.f0);
    var w = i * 10u;
    for (var a = 0u; a < 4u; a++) {
        for (var k = 0u; k <= a; k++) {
            out[w] = l[a * 4u + k];
            w++;
        }
    }
}
