// Moves of device-resident Kalman states (8-float means, 64-float covariances) by an index
// list: `gather` writes `dst[i] = src[idx[i]]` (skipping `idx[i] == NONE`: a slot the host
// uploads itself), `scatter` writes `dst[idx[i]] = src[i]`, `scatter_means` the same for the
// means only (means the host edited while the covariance stays on the device). Used to compact a batch after
// removals without a transfer, to gather the matched tracks for the update kernel and put them
// back, and to fetch chosen tracks for the host.

struct Copy {
    n: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

@group(0) @binding(0) var<uniform> copy: Copy;
@group(0) @binding(1) var<storage, read> idx: array<u32>;
@group(0) @binding(2) var<storage, read> src_means: array<f32>;
@group(0) @binding(3) var<storage, read> src_covs: array<f32>;
@group(0) @binding(4) var<storage, read_write> dst_means: array<f32>;
@group(0) @binding(5) var<storage, read_write> dst_covs: array<f32>;

const NONE: u32 = 0xffffffffu;

fn move_state(s: u32, d: u32) {
    for (var k = 0u; k < 8u; k++) {
        dst_means[d * 8u + k] = src_means[s * 8u + k];
    }
    for (var k = 0u; k < 64u; k++) {
        dst_covs[d * 64u + k] = src_covs[s * 64u + k];
    }
}

@compute @workgroup_size(64)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * 64u;
    if (i >= copy.n || idx[i] == NONE) {
        return;
    }
    move_state(idx[i], i);
}

@compute @workgroup_size(64)
fn scatter_means(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * 64u;
    if (i >= copy.n) {
        return;
    }
    for (var k = 0u; k < 8u; k++) {
        dst_means[idx[i] * 8u + k] = src_means[i * 8u + k];
    }
}

@compute @workgroup_size(64)
fn scatter(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * 64u;
    if (i >= copy.n) {
        return;
    }
    move_state(i, idx[i]);
}
