// L2 normalisation of one embedding row in place (Wojke 2017 DeepSORT; the official code
// normalises every stored feature), shared by `l2norm.wgsl` and `ema.wgsl`. Mirrors
// `crowdsort::association::cost::l2_normalize`: the squared norm summed in the order of
// `association::cost::dot` (as `cosine.wgsl`'s `dot_rows`: lanes k mod 8 over the whole blocks
// of 8, combined as ((l0+l4)+(l2+l6))+((l1+l5)+(l3+l7)), then the leftover squares in index
// order); an all-zero or non-finite-norm row is left unchanged.
// `o` is the row's first index in the `rows` binding of the including shader (`params.dim`
// floats a row):
// included only, validated inside `l2norm.wgsl` and `ema.wgsl`.

fn normalize_row(o: u32) {
    let whole = params.dim / 8u * 8u;
    var lo = vec4<f32>(0.0);
    var hi = vec4<f32>(0.0);
    for (var k = 0u; k < whole; k += 8u) {
        let x0 = vec4<f32>(rows[o + k], rows[o + k + 1u], rows[o + k + 2u], rows[o + k + 3u]);
        let x1 = vec4<f32>(rows[o + k + 4u], rows[o + k + 5u], rows[o + k + 6u], rows[o + k + 7u]);
        lo += x0 * x0;
        hi += x1 * x1;
    }
    let s = lo + hi;
    var n2 = (s.x + s.z) + (s.y + s.w);
    for (var k = whole; k < params.dim; k++) {
        n2 += rows[o + k] * rows[o + k];
    }
    let n = sqrt(n2);
    if (n > 0.0 && n <= 3.40282347e38) {
        for (var k = 0u; k < params.dim; k++) {
            rows[o + k] = rows[o + k] / n;
        }
    }
}
