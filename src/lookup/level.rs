//! The split level `k` (formulas (5)-(9)) and the work budget.
//!
//! Units: areas and lengths are in tile units (a unit texture has side 1), so
//! a level-`k` classification square has side `l(k) = 2^-k`. Levels may be
//! negative: a level-`-m` square spans `2^m x 2^m` tiles.

/// Levels are clamped to this range; `2^-60` tiles is far below any texel
/// and `2^60` tiles far beyond any footprint a renderer produces.
pub const LEVEL_RANGE: std::ops::RangeInclusive<i32> = -60..=60;

/// Side of a level-`k` square, `l(k) = 2^-k` (tile units).
///
/// Built from its exponent bits inside [`LEVEL_RANGE`] (the value `exp2`
/// gives exactly, without its libm call: a lookup computes several sides).
#[inline]
pub fn side(k: i32) -> f64 {
    if LEVEL_RANGE.contains(&k) {
        f64::from_bits(((1023 - i64::from(k)) as u64) << 52)
    } else {
        (-f64::from(k)).exp2()
    }
}

/// `floor(log2(x))` read from the exponent bits of a positive normal `x`
/// (exact: `x = m 2^e` with `m` in `[1, 2)`; a rounded `log2` can land a
/// value a hair below a power of two on it), `None` for anything else.
/// libm's `log2` is a call of some fifty instructions, and a lookup takes
/// the levels of its quad, its bands and its descent from it.
#[inline]
pub fn floor_log2(x: f64) -> Option<i32> {
    if !(x.is_normal() && x > 0.0) {
        return None;
    }
    Some(((x.to_bits() >> 52) & 0x7ff) as i32 - 1023)
}

/// `ceil(log2(x))` for a positive normal `x` (exact), `None` otherwise.
#[inline]
pub fn ceil_log2(x: f64) -> Option<i32> {
    let e = floor_log2(x)?;
    let power_of_two = x.to_bits() & ((1u64 << 52) - 1) == 0;
    Some(if power_of_two { e } else { e + 1 })
}

/// Formula (9): the coarsest level whose estimated relative error (8) is at
/// most `delta`,
///
/// ```text
/// k = ceil( -log2(delta * S_pp / P_pp) - 1 )
/// ```
///
/// Rounding up keeps `l(k) <= 2 delta S / P`, i.e. estimate (8) `<= delta`.
/// `area` and `perimeter` must be positive and finite (the footprint
/// normalisation guarantees it).
pub fn split_level(delta: f64, area: f64, perimeter: f64) -> i32 {
    let x = delta * area / perimeter;
    // with x = m 2^e, m in [1, 2): -log2(x) - 1 lies in (-e - 2, -e - 1],
    // so its ceiling is -e - 1 exactly
    if let Some(e) = floor_log2(x) {
        return (-e - 1).clamp(*LEVEL_RANGE.start(), *LEVEL_RANGE.end());
    }
    let k = (-x.log2() - 1.0).ceil();
    if k.is_nan() {
        return *LEVEL_RANGE.end();
    }
    (k as i32).clamp(*LEVEL_RANGE.start(), *LEVEL_RANGE.end())
}

/// Formula (8): the estimated relative error of a level-`k` fragment set,
/// `l(k) P / (2 S)`.
#[inline]
pub fn estimated_error(k: i32, area: f64, perimeter: f64) -> f64 {
    side(k) * perimeter / (2.0 * area)
}

/// Formula (6), with the worst-case factor for slanted edges: the number of
/// level-`k` squares the outline crosses is at most `sqrt(2) P / l(k)`, plus
/// up to 4 at the corners.
#[inline]
pub fn crossed_squares(k: i32, perimeter: f64) -> f64 {
    std::f64::consts::SQRT_2 * perimeter / side(k) + 4.0
}

/// The finest level `<= k` whose crossed-square estimate fits `budget`.
pub fn level_within_budget(k: i32, perimeter: f64, budget: u32) -> i32 {
    let room = (f64::from(budget) - 4.0).max(1.0);
    // sqrt(2) P 2^k <= room  <=>  k <= log2(room / (sqrt(2) P))
    let y = room / (std::f64::consts::SQRT_2 * perimeter);
    if let Some(e) = floor_log2(y) {
        return k.min(e.clamp(*LEVEL_RANGE.start(), *LEVEL_RANGE.end()));
    }
    let kmax = y.log2().floor();
    if kmax.is_nan() {
        return k;
    }
    k.min(kmax.clamp(
        f64::from(*LEVEL_RANGE.start()),
        f64::from(*LEVEL_RANGE.end()),
    ) as i32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Worked example (the figure-like case): a square footprint of side
    /// 1/64 tile, i.e. 16 x 16 texels of a 1024^2 texture.
    /// S = 1/4096, P = 4/64 = 1/16, S/P = 1/256.
    /// delta = 0.05: -log2(0.05/256) - 1 = log2(5120) - 1 = 12.32 - 1 = 11.32,
    /// rounded up: k = 12 (squares of 1/4 texel). Estimate (8) at k = 12:
    /// 2^-12 * (1/16) / (2/4096) = 0.03125 <= 0.05, while k = 11 would give
    /// 0.0625 > 0.05.
    #[test]
    fn formula_9_worked_example() {
        let (s, p) = (1.0 / 4096.0, 1.0 / 16.0);
        assert_eq!(split_level(0.05, s, p), 12);
        assert_eq!(estimated_error(12, s, p), 0.03125);
        assert_eq!(estimated_error(11, s, p), 0.0625);
        // delta = 0.5: log2(512) - 1 = 8 exactly, no rounding
        assert_eq!(split_level(0.5, s, p), 8);
        assert_eq!(estimated_error(8, s, p), 0.5);
    }

    #[test]
    fn huge_footprints_go_below_level_zero() {
        // a 1000 x 1000 tile square: S/P = 250, delta 0.1 -> -log2(25) - 1 = -5.64 -> -5
        assert_eq!(split_level(0.1, 1e6, 4000.0), -5);
        assert!(estimated_error(-5, 1e6, 4000.0) <= 0.1);
    }

    #[test]
    fn error_bound_holds_for_all_rounding() {
        for i in 0..1000 {
            let s = 10f64.powf(-8.0 + 12.0 * (i as f64) / 1000.0);
            let p = 4.0 * s.sqrt() * (1.0 + (i % 7) as f64);
            for d in [0.5, 0.2, 0.1, 0.05, 0.01] {
                let k = split_level(d, s, p);
                assert!(estimated_error(k, s, p) <= d * (1.0 + 1e-12));
                assert!(estimated_error(k - 1, s, p) > d * (1.0 - 1e-12));
            }
        }
    }

    /// The exponent-bit logarithms and sides equal libm's on powers of two,
    /// their neighbours, subnormals and non-finite values.
    #[test]
    fn exponent_logs_and_sides_are_libms() {
        for k in LEVEL_RANGE {
            assert_eq!(side(k).to_bits(), (-f64::from(k)).exp2().to_bits(), "{k}");
        }
        assert_eq!(side(100), (-100f64).exp2());
        // (not f64::MAX: libm's log2 rounds it up to 1024)
        for x in [f64::MIN_POSITIVE, 1.0, 3.0, 0.1, 1e-300, 1e300] {
            assert_eq!(floor_log2(x), Some(x.log2().floor() as i32), "{x:e}");
            assert_eq!(ceil_log2(x), Some(x.log2().ceil() as i32), "{x:e}");
        }
        // exact at and beside every power of two (where a rounded log2 may
        // land on the integer from either side), and at the largest float
        assert_eq!(floor_log2(f64::MAX), Some(1023));
        for e in -1021..=1023 {
            let p = f64::from(e).exp2();
            assert_eq!((floor_log2(p), ceil_log2(p)), (Some(e), Some(e)));
            let above = [p.next_up(), p * 1.5];
            for x in above.into_iter().filter(|x| x.is_finite()) {
                assert_eq!((floor_log2(x), ceil_log2(x)), (Some(e), Some(e + 1)));
            }
            let below = p.next_down();
            assert_eq!(
                (floor_log2(below), ceil_log2(below)),
                (Some(e - 1), Some(e))
            );
        }
        for x in [0.0, -1.0, 1e-310, f64::INFINITY, f64::NAN] {
            assert_eq!(floor_log2(x), None);
            assert_eq!(ceil_log2(x), None);
        }
    }

    #[test]
    fn budget_coarsens() {
        let k = level_within_budget(20, 10.0, 4096);
        assert!(crossed_squares(k, 10.0) <= 4096.0);
        assert!(crossed_squares(k + 1, 10.0) > 4096.0);
        assert_eq!(level_within_budget(3, 10.0, 4096), 3);
    }
}
