// Sparse IoU on the device: every pair of finite boxes (a_i, b_j) of the same segment with a
// positive IoU, found through a uniform grid over each segment's B boxes and compacted into one
// pair list, so that only the pairs cross the bus (the device twin of
// `crowdsort::association::cost::iou_pairs`, the uniform-grid candidate search of
// `crowdsort::geometry::BoxGrid`). A segment is one independent `(A, B)` problem (a camera
// stream of `MultiStream`); all segments run in the same dispatches, each on its own grid, its
// cells one range of the shared cell table.
//
// Passes, all in one submission except the last: `bin_count` (each B box adds 1 to every
// cell its extent covers), `scan` (exclusive prefix sum: cell starts), `bin_fill` (each B box
// writes its index into those cells), `pair_count` (each A box counts its pairs), `scan` (row
// starts), then `pair_write` (each A box writes its `(j, iou)` pairs from its row start, global
// indices) and `pair_sort` (each row of at most `SORT_MAX` pairs sorted by `j`); the host reads
// the row starts beside the pairs, so the row index never crosses the bus, and sorts the rare
// longer rows itself. A pair is counted only in the cell of its reference point
// `(max(a.x1, b.x1), max(a.y1, b.y1))`, which lies in both boxes' (padded) cell ranges whenever
// the boxes overlap: every pair once, none lost, so the columns of a row are distinct and the
// sort leaves one order whatever order the atomic fill gave the cells' items.
// IoU is `iou_pad` of `iou_common.wgsl` (prepended when built), as in `iou.wgsl`.
// requires: iou_common.wgsl

struct Grid {
    // Rows (A boxes) and columns (B boxes) of all segments, and the segment count.
    n_a: u32,
    n_b: u32,
    n_seg: u32,
    // 0, or 1 for the cython_bbox "+1 pixel" convention.
    pad: f32,
}

// One segment: its first A and B box, its first cell, and its grid (no cell: no finite B box).
struct Seg {
    a_lo: u32,
    b_lo: u32,
    cell_base: u32,
    dim_x: u32,
    dim_y: u32,
    origin_x: f32,
    origin_y: f32,
    inv_x: f32,
    inv_y: f32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

struct ScanLen {
    len: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

@group(0) @binding(0) var<uniform> grid: Grid;
@group(0) @binding(1) var<storage, read> boxes_a: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> boxes_b: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read_write> items: array<u32>;
@group(0) @binding(6) var<storage, read_write> row_count: array<u32>;
@group(0) @binding(7) var<storage, read> row_start: array<u32>;
// `(j, iou bits)` pairs, two words each, row `i`'s from `row_start[i]`.
@group(0) @binding(8) var<storage, read_write> pairs: array<u32>;

// The scan's own bindings (`counts` in, `starts` out: `len + 1` entries).
@group(0) @binding(9) var<uniform> scan_len: ScanLen;
@group(0) @binding(10) var<storage, read> counts: array<u32>;
@group(0) @binding(11) var<storage, read_write> starts: array<u32>;
// Segments in order of `a_lo` and `b_lo` (both non-decreasing).
@group(0) @binding(12) var<storage, read> segs: array<Seg>;
// Set (to 1) by a row whose search would take more than `VISIT_MAX` steps.
@group(0) @binding(13) var<storage, read_write> overflow: array<atomic<u32>>;

// llvmpipe leaves a loop silently once the loops of one shader run have iterated 65,535 times
// in all, a run being the 8 or 16 invocations it executes side by side. A row may take at most
// this many steps (cells and grid items visited), and a B box may cover at most this many
// cells: with the loops over cell rows, at most twice as many iterations per invocation, and
// 16 x 3,072 = 49,152 of them, plus the segment search, stay under the limit. A longer search
// (a box over a thousand others) sets `overflow`, and the host searches that frame itself.
const VISIT_MAX: u32 = 1536u;

// The number of cells in the ranges `r` of `box_cells`.
fn cell_count_of(r: array<vec2<i32>, 2>) -> u32 {
    return u32(max(r[1].y - r[1].x + 1, 0) * max(r[0].y - r[0].x + 1, 0));
}

fn finite(b: vec4<f32>) -> bool {
    return all(abs(b) <= vec4<f32>(3.40282347e38));
}

// The segment holding box `i` of A (`of_a`) or of B: the last whose first box is `<= i`.
fn seg_of(i: u32, of_a: bool) -> Seg {
    var lo = 0u;
    var hi = grid.n_seg;
    while (hi - lo > 1u) {
        let mid = (lo + hi) / 2u;
        var first = segs[mid].b_lo;
        if (of_a) {
            first = segs[mid].a_lo;
        }
        if (first <= i) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return segs[lo];
}

fn cell_of(v: f32, origin: f32, inv: f32, last: u32) -> i32 {
    let c = floor((v - origin) * inv);
    return i32(clamp(c, -1.0, f32(last) + 1.0));
}

// Cell range `[lo, hi]` of the span `[p, q + pad]` (either corner order) on one axis, or
// `lo > hi` when it misses the grid (or the grid has no cell).
fn cell_range(p: f32, q: f32, origin: f32, inv: f32, dims: u32) -> vec2<i32> {
    if (dims == 0u) {
        return vec2<i32>(1, 0);
    }
    let last = dims - 1u;
    let a = cell_of(min(p, q), origin, inv, last);
    let b = cell_of(max(p, q) + grid.pad, origin, inv, last);
    if (b < 0 || a > i32(last)) {
        return vec2<i32>(1, 0);
    }
    return vec2<i32>(max(a, 0), min(b, i32(last)));
}

fn clamp_cell(v: f32, origin: f32, inv: f32, dims: u32) -> i32 {
    return clamp(cell_of(v, origin, inv, dims - 1u), 0, i32(dims) - 1);
}

// The x (`.x`) and y (`.y`) cell ranges of box `b` in segment `g`'s grid.
fn box_cells(b: vec4<f32>, g: Seg) -> array<vec2<i32>, 2> {
    return array<vec2<i32>, 2>(
        cell_range(b.x, b.z, g.origin_x, g.inv_x, g.dim_x),
        cell_range(b.y, b.w, g.origin_y, g.inv_y, g.dim_y),
    );
}

fn iou(a: vec4<f32>, b: vec4<f32>) -> f32 {
    return iou_pad(a, b, grid.pad);
}

fn thread(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * 64u;
}

// Adds box `j` of B to every cell it covers: counts them (`fill` false), or writes `j` at
// each cell's cursor (`fill`: `cell_count` was reset to the cell starts before that pass).
fn bin(j: u32, fill: bool) {
    if (j >= grid.n_b || !finite(boxes_b[j])) {
        return;
    }
    let g = seg_of(j, false);
    let r = box_cells(boxes_b[j], g);
    if (cell_count_of(r) > VISIT_MAX) {
        atomicMax(&overflow[0], 1u);
        return;
    }
    for (var cy = r[1].x; cy <= r[1].y; cy++) {
        for (var cx = r[0].x; cx <= r[0].y; cx++) {
            let c = g.cell_base + u32(cy) * g.dim_x + u32(cx);
            let at = atomicAdd(&cell_count[c], 1u);
            if (fill) {
                items[at] = j;
            }
        }
    }
}

@compute @workgroup_size(64)
fn bin_count(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    bin(thread(gid, nwg), false);
}

@compute @workgroup_size(64)
fn bin_fill(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    bin(thread(gid, nwg), true);
}

// Visits the pairs of row `i`; writes them from `row_start[i]` when `write`, and returns
// their number.
fn visit(i: u32, write: bool) -> u32 {
    let a = boxes_a[i];
    if (!finite(a)) {
        return 0u;
    }
    let g = seg_of(i, true);
    let r = box_cells(a, g);
    var steps = cell_count_of(r);
    if (steps > VISIT_MAX) {
        atomicMax(&overflow[0], 1u);
        return 0u;
    }
    var k = 0u;
    for (var cy = r[1].x; cy <= r[1].y; cy++) {
        for (var cx = r[0].x; cx <= r[0].y; cx++) {
            let c = g.cell_base + u32(cy) * g.dim_x + u32(cx);
            steps += cell_start[c + 1u] - cell_start[c];
            if (steps > VISIT_MAX) {
                atomicMax(&overflow[0], 1u);
                return 0u;
            }
            for (var s = cell_start[c]; s < cell_start[c + 1u]; s++) {
                let j = items[s];
                let b = boxes_b[j];
                let px = clamp_cell(max(a.x, b.x), g.origin_x, g.inv_x, g.dim_x);
                let py = clamp_cell(max(a.y, b.y), g.origin_y, g.inv_y, g.dim_y);
                if (px != cx || py != cy) {
                    continue;
                }
                let v = iou(a, b);
                if (v > 0.0) {
                    if (write) {
                        let at = 2u * (row_start[i] + k);
                        pairs[at] = j;
                        pairs[at + 1u] = bitcast<u32>(v);
                    }
                    k++;
                }
            }
        }
    }
    return k;
}

@compute @workgroup_size(64)
fn pair_count(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread(gid, nwg);
    if (i < grid.n_a) {
        row_count[i] = visit(i, false);
    }
}

@compute @workgroup_size(64)
fn pair_write(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread(gid, nwg);
    if (i < grid.n_a) {
        visit(i, true);
    }
}

// The longest row sorted on the device (`DEVICE_SORT_MAX` in `src/compute/gpu/pairs.rs`). An
// insertion sort of n pairs takes at most n (n + 1) / 2 loop iterations, here 2,080: 16 of
// them stay well inside llvmpipe's loop limit (see `VISIT_MAX`), and a crowd's rows hold a
// few pairs.
const SORT_MAX: u32 = 64u;

@compute @workgroup_size(64)
fn pair_sort(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread(gid, nwg);
    if (i < grid.n_a) {
        let n = row_start[i + 1u] - row_start[i];
        if (n <= SORT_MAX) {
            sort_row(row_start[i], n);
        }
    }
}

// Insertion sort by column of the `n` pairs from pair `lo`.
fn sort_row(lo: u32, n: u32) {
    for (var x = 1u; x < n; x++) {
        let j = pairs[2u * (lo + x)];
        let v = pairs[2u * (lo + x) + 1u];
        var y = x;
        loop {
            if (y == 0u || pairs[2u * (lo + y - 1u)] < j) {
                break;
            }
            pairs[2u * (lo + y)] = pairs[2u * (lo + y - 1u)];
            pairs[2u * (lo + y) + 1u] = pairs[2u * (lo + y - 1u) + 1u];
            y--;
        }
        pairs[2u * (lo + y)] = j;
        pairs[2u * (lo + y) + 1u] = v;
    }
}

var<workgroup> partial: array<u32, 256>;

// Exclusive prefix sum of `counts[0..len]` into `starts[0..=len]` by one workgroup: each
// thread sums a contiguous chunk, the 256 sums are scanned in shared memory, then each
// thread writes its chunk's running sums.
@compute @workgroup_size(256)
fn scan(@builtin(local_invocation_index) t: u32) {
    let len = scan_len.len;
    let per = (len + 255u) / 256u;
    let lo = min(t * per, len);
    let hi = min(lo + per, len);
    var sum = 0u;
    for (var k = lo; k < hi; k++) {
        sum += counts[k];
    }
    partial[t] = sum;
    workgroupBarrier();
    for (var off = 1u; off < 256u; off *= 2u) {
        var v = 0u;
        if (t >= off) {
            v = partial[t - off];
        }
        workgroupBarrier();
        partial[t] += v;
        workgroupBarrier();
    }
    var run = partial[t] - sum;
    for (var k = lo; k < hi; k++) {
        starts[k] = run;
        run += counts[k];
    }
    if (t == 255u) {
        starts[len] = partial[255];
    }
}
