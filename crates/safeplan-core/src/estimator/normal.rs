//! Standard normal quantiles and the Šidák correction used for simultaneous bands.

/// The standard normal quantile `Φ⁻¹(p)` (Wichura's algorithm AS 241, "PPND16", accurate to about
/// one part in 10¹⁶ over the whole open interval).
///
/// # Arguments
/// * `p` — a probability.
///
/// # Returns
/// `z` with `Φ(z) = p`: `−∞` at `p = 0`, `+∞` at `p = 1`, NaN for NaN or `p` outside `[0, 1]`.
///
/// # Example
/// ```
/// use safeplan_core::estimator::normal_quantile;
/// assert!((normal_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-14);
/// ```
// The coefficients keep all the digits Wichura published (for checking against the paper);
// f64 rounds them.
#[allow(clippy::excessive_precision)]
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 8] = [
        3.387_132_872_796_366_608,
        1.331_416_678_917_843_774_5e2,
        1.971_590_950_306_551_442_7e3,
        1.373_169_376_550_946_112_5e4,
        4.592_195_393_154_987_145_7e4,
        6.726_577_092_700_870_085_3e4,
        3.343_057_558_358_812_810_5e4,
        2.509_080_928_730_122_672_7e3,
    ];
    const B: [f64; 8] = [
        1.0,
        4.231_333_070_160_091_125_2e1,
        6.871_870_074_920_579_083e2,
        5.394_196_021_424_751_107_7e3,
        2.121_379_430_158_659_586_7e4,
        3.930_789_580_009_271_061e4,
        2.872_908_573_572_194_267_4e4,
        5.226_495_278_852_854_561e3,
    ];
    const C: [f64; 8] = [
        1.423_437_110_749_683_577_34,
        4.630_337_846_156_545_295_9,
        5.769_497_221_460_691_405_5,
        3.647_848_324_763_204_605_04,
        1.270_458_252_452_368_382_58,
        2.417_807_251_774_506_117_7e-1,
        2.272_384_498_926_918_458_33e-2,
        7.745_450_142_783_414_076_4e-4,
    ];
    const D: [f64; 8] = [
        1.0,
        2.053_191_626_637_758_821_87,
        1.676_384_830_183_803_849_4,
        6.897_673_349_851_000_045_5e-1,
        1.481_039_764_274_800_745_9e-1,
        1.519_866_656_361_645_719_66e-2,
        5.475_938_084_995_344_946e-4,
        1.050_750_071_644_416_843_24e-9,
    ];
    const E: [f64; 8] = [
        6.657_904_643_501_103_777_2,
        5.463_784_911_164_114_369_9,
        1.784_826_539_917_291_335_8,
        2.965_605_718_285_048_912_3e-1,
        2.653_218_952_657_612_309_3e-2,
        1.242_660_947_388_078_438_6e-3,
        2.711_555_568_743_487_578_15e-5,
        2.010_334_399_292_288_132_65e-7,
    ];
    const F: [f64; 8] = [
        1.0,
        5.998_322_065_558_879_376_9e-1,
        1.369_298_809_227_358_053_1e-1,
        1.487_536_129_085_061_485_25e-2,
        7.868_691_311_456_132_591e-4,
        1.846_318_317_510_054_681_8e-5,
        1.421_511_758_316_445_888_7e-7,
        2.044_263_103_389_939_785_64e-15,
    ];
    fn poly(c: &[f64; 8], x: f64) -> f64 {
        c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci)
    }

    if p.is_nan() || !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 1.0 {
        return f64::INFINITY;
    }
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180_625 - q * q;
        return q * poly(&A, r) / poly(&B, r);
    }
    let tail = if q < 0.0 { p } else { 1.0 - p };
    let r = (-tail.ln()).sqrt();
    let z = if r <= 5.0 {
        let r = r - 1.6;
        poly(&C, r) / poly(&D, r)
    } else {
        let r = r - 5.0;
        poly(&E, r) / poly(&F, r)
    };
    if q < 0.0 {
        -z
    } else {
        z
    }
}

/// The per-interval significance level that makes `count` independent intervals hold jointly
/// with probability `1 − alpha` (Šidák): `α_S = 1 − (1 − α)^{1/count}`.
///
/// For dependent intervals (neighbouring points of one fit) the joint coverage is at least
/// `1 − alpha` whenever the errors are Gaussian (Šidák's inequality), so the band is
/// conservative.
///
/// # Arguments
/// * `alpha` — joint significance level in `(0, 1)`.
/// * `count` — number of intervals (`0` is treated as `1`).
///
/// # Example
/// ```
/// use safeplan_core::estimator::sidak_alpha;
/// let a = sidak_alpha(0.05, 10);
/// assert!((1.0 - (1.0 - a).powi(10) - 0.05).abs() < 1e-15);
/// ```
pub fn sidak_alpha(alpha: f64, count: usize) -> f64 {
    let count = count.max(1) as f64;
    // 1 − exp(ln(1 − α) / N), written to keep full precision when α/N is tiny.
    -((-alpha).ln_1p() / count).exp_m1()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Φ(z) by composite Simpson quadrature of the density on [0, |z|] (independent of AS 241).
    fn cdf(z: f64) -> f64 {
        let k = 20_000;
        let h = z.abs() / k as f64;
        let f = |t: f64| (-0.5 * t * t).exp() / (2.0 * std::f64::consts::PI).sqrt();
        let mut s = f(0.0) + f(z.abs());
        for i in 1..k {
            s += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        let half = s * h / 3.0;
        if z >= 0.0 {
            0.5 + half
        } else {
            0.5 - half
        }
    }

    #[test]
    fn estimator_quantile_matches_reference_values_and_inverts_the_cdf() {
        let known = [
            (0.975, 1.959_963_984_540_054),
            (0.995, 2.575_829_303_548_900_4),
            (0.9, 1.281_551_565_544_600_4),
            (0.5, 0.0),
            (0.025, -1.959_963_984_540_054),
        ];
        for (p, z) in known {
            assert!((normal_quantile(p) - z).abs() < 1e-14, "p = {p}");
        }
        for &p in &[1e-6, 0.001, 0.01, 0.2, 0.3, 0.6, 0.8, 0.99, 0.999] {
            let z = normal_quantile(p);
            assert!((cdf(z) - p).abs() < 1e-10 * p.max(1e-3), "p = {p}, z = {z}");
        }
        // The far tail branch (r > 5): Φ(−6.3613...) = 1e-10.
        assert!((normal_quantile(1e-10) + 6.361_340_902_404_056).abs() < 1e-12);
        assert!(normal_quantile(f64::NAN).is_nan());
        assert!(normal_quantile(1.5).is_nan());
        assert_eq!(normal_quantile(0.0), f64::NEG_INFINITY);
    }

    #[test]
    fn estimator_sidak_level_gives_the_joint_level() {
        for &n in &[1usize, 2, 17, 10_000] {
            let a = sidak_alpha(0.05, n);
            assert!((1.0 - (1.0 - a).powi(n as i32) - 0.05).abs() < 1e-12);
        }
        assert!((sidak_alpha(0.05, 1) - 0.05).abs() < 1e-16);
    }
}
