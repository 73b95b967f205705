// Kalman predict for every track: xyah (Wojke 2017 DeepSORT, height-relative process
// noise) or xysr (Bewley 2016 SORT, fixed noise, area-velocity zeroing), one thread per
// track. Mirrors `crowdsort::motion::kalman::propagate` operation by operation.
// Several batches (MultiStream) share one dispatch: `segs` gives each batch's track range
// and model.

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

struct Seg {
    start: u32,
    end: u32,
    model: u32,
    pad0: u32,
    wp: f32,
    wv: f32,
    pad1: f32,
    pad2: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> segs: array<Seg>;
@group(0) @binding(2) var<storage, read_write> means: array<f32>;
@group(0) @binding(3) var<storage, read_write> covs: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = gid.x + gid.y * nwg.x * 64u;
    if (t >= params.n) {
        return;
    }
    let g = params.base + t;
    var s = 0u;
    for (var k = 0u; k < params.nseg; k++) {
        if (g >= segs[k].start && g < segs[k].end) {
            s = k;
        }
    }
    let seg = segs[s];
    var m: array<f32, 8>;
    var p: array<f32, 64>;
    for (var i = 0u; i < 8u; i++) {
        m[i] = means[t * 8u + i];
    }
    for (var i = 0u; i < 64u; i++) {
        p[i] = covs[t * 64u + i];
    }
    var q: array<f32, 8>;
    if (seg.model == 0u) {
        let h = m[3];
        let sp = seg.wp * h;
        let sv = seg.wv * h;
        let sa = 1e-2f;
        let sva = 1e-5f;
        q = array<f32, 8>(sp * sp, sp * sp, sa * sa, sp * sp, sv * sv, sv * sv, sva * sva, sv * sv);
    } else {
        if (m[6] + m[2] <= 0.0) {
            m[6] = 0.0;
        }
        m[7] = 0.0;
        for (var k = 0u; k < 8u; k++) {
            p[7u * 8u + k] = 0.0;
            p[k * 8u + 7u] = 0.0;
        }
        q = array<f32, 8>(1.0, 1.0, 1.0, 1.0, 1e-2f, 1e-2f, 1e-4f, 0.0);
    }
    for (var j = 0u; j < 4u; j++) {
        m[j] += m[j + 4u];
    }
    var a = p;
    for (var i = 0u; i < 4u; i++) {
        for (var k = 0u; k < 8u; k++) {
            a[i * 8u + k] = p[i * 8u + k] + p[(i + 4u) * 8u + k];
        }
    }
    for (var i = 0u; i < 8u; i++) {
        for (var j = 0u; j < 4u; j++) {
            p[i * 8u + j] = a[i * 8u + j] + a[i * 8u + j + 4u];
        }
        for (var j = 4u; j < 8u; j++) {
            p[i * 8u + j] = a[i * 8u + j];
        }
    }
    for (var i = 0u; i < 8u; i++) {
        p[i * 8u + i] += q[i];
    }
    for (var i = 0u; i < 8u; i++) {
        means[t * 8u + i] = m[i];
    }
    for (var i = 0u; i < 64u; i++) {
        covs[t * 64u + i] = p[i];
    }
}
