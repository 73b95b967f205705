//! The `t(n) = overhead + n * per_item` model of `bench kernels`, fitted by least squares over
//! every measured size. The squares are of relative errors (weights `1 / t^2`), so that the
//! small sizes, which measure the overhead, count as much as the large ones, which measure the
//! per-item cost. Both coefficients are kept non-negative (a negative overhead or per-item cost
//! is impossible): when the free fit gives one below zero, it is fixed at zero and the other
//! refitted. The RMS relative residual says how well a straight line describes the points.

/// A fitted line and how well it fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// Microseconds per call at `n = 0`.
    pub overhead: f64,
    /// Microseconds per item.
    pub per_item: f64,
    /// Root mean square of `(fitted - measured) / measured` over the points.
    pub residual: f64,
}

impl Fit {
    /// `"12.3 us + 0.4567 us/item (fit residual 4.2%)"`.
    pub fn describe(&self) -> String {
        format!(
            "{:.1} us + {:.4} us/item (fit residual {:.1}%)",
            self.overhead,
            self.per_item,
            100.0 * self.residual
        )
    }
}

/// Fits `points` (`(n, microseconds)`, `t > 0`); `None` without two distinct sizes.
pub fn fit(points: &[(f64, f64)]) -> Option<Fit> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|&(n, t)| n.is_finite() && t.is_finite() && t > 0.0)
        .collect();
    let distinct = pts.iter().any(|p| p.0 != pts.first().map_or(0.0, |q| q.0));
    if pts.len() < 2 || !distinct {
        return None;
    }
    // Weighted normal equations with w = 1 / t^2.
    let (mut sw, mut sn, mut snn, mut st, mut snt) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(n, t) in &pts {
        let w = 1.0 / (t * t);
        sw += w;
        sn += w * n;
        snn += w * n * n;
        st += w * t;
        snt += w * n * t;
    }
    let det = sw * snn - sn * sn;
    let (mut a, mut b) = ((snn * st - sn * snt) / det, (sw * snt - sn * st) / det);
    if a < 0.0 {
        (a, b) = (0.0, snt / snn);
    }
    if b < 0.0 {
        (a, b) = (st / sw, 0.0);
    }
    let ss: f64 = pts
        .iter()
        .map(|&(n, t)| ((a + b * n - t) / t).powi(2))
        .sum();
    Some(Fit {
        overhead: a,
        per_item: b,
        residual: (ss / pts.len() as f64).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exact_line() {
        let pts: Vec<(f64, f64)> = [100.0, 1000.0, 10_000.0, 100_000.0]
            .iter()
            .map(|&n| (n, 50.0 + 2.0 * n))
            .collect();
        let f = fit(&pts).unwrap();
        assert!((f.overhead - 50.0).abs() < 1e-6 && (f.per_item - 2.0).abs() < 1e-9);
        assert!(f.residual < 1e-9);
        assert_eq!(fit(&pts[..1]), None);
        assert_eq!(fit(&[(10.0, 1.0), (10.0, 2.0)]), None);
    }

    #[test]
    fn impossible_coefficients_are_clamped_and_the_residual_says_so() {
        // Super-linear growth: the free fit's intercept is negative (the old two-point fit
        // printed "0.0 us + 38.7 us/item" for such data).
        let pts = [(100.0, 10.0), (1000.0, 200.0), (10_000.0, 3_870.0)];
        let f = fit(&pts).unwrap();
        assert_eq!(f.overhead, 0.0);
        assert!(f.per_item > 0.1 && f.per_item < 0.39, "{f:?}");
        assert!(f.residual > 0.1, "{f:?}");
        // Times that fall with n: a flat line at their weighted mean.
        let f = fit(&[(10.0, 100.0), (1000.0, 80.0)]).unwrap();
        assert_eq!(f.per_item, 0.0);
        assert!(f.overhead > 80.0 && f.overhead < 100.0, "{f:?}");
        assert_eq!(
            Fit {
                overhead: 12.34,
                per_item: 0.456_78,
                residual: 0.042
            }
            .describe(),
            "12.3 us + 0.4568 us/item (fit residual 4.2%)"
        );
    }
}
