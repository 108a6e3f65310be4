//! The statistics of the diagnosis's tests: χ² and F thresholds and the
//! normal quantile.

/// Upper quantile of χ²(n) at z standard deviations (Wilson–Hilferty).
pub(super) fn chi2_quantile(n: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * n);
    n * (1.0 - a + z * a.sqrt()).powi(3)
}
/// The threshold of a drop `Δ` of the objective (in units of the
/// estimated σ²) by `k` parameters at level `alpha`, σ² being estimated on
/// `df` degrees of freedom: `k·F⁻¹(1 − alpha; k, df)` (an F test).
pub(super) fn threshold(k: f64, df: f64, alpha: f64) -> f64 {
    let k = k.max(1.0);
    let df = df.max(1.0);
    let (mut lo, mut hi) = (0.0, chi2_quantile(k, normal_quantile(1.0 - alpha)) / k);
    while crate::analysis::stats::f_sf(hi, k, df) > alpha {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if crate::analysis::stats::f_sf(mid, k, df) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    k * hi
}
/// The standard normal quantile (Acklam's rational approximation, relative
/// error < 1.2·10⁻⁹).
pub(super) fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn f_thresholds() {
        // k·F⁻¹(0.999; k, ∞) → χ²: 10.83 for k = 1; F(1, 10) at 0.1 %:
        // 21.04 (tables).
        assert!((super::threshold(1.0, 1e7, 0.001) - 10.83).abs() < 0.02);
        assert!((super::threshold(1.0, 10.0, 0.001) - 21.04).abs() < 0.02);
        assert!((super::threshold(2.0, 20.0, 0.01) - 2.0 * 5.85).abs() < 0.02);
    }

    #[test]
    fn normal_quantiles() {
        for (p, z) in [
            (0.975, 1.959_964),
            (0.999, 3.090_232),
            (0.5, 0.0),
            (1e-5, -4.264_891),
        ] {
            assert!((super::normal_quantile(p) - z).abs() < 1e-5, "{p}");
        }
    }
}
