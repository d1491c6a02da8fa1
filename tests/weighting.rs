//! The projective weighting (`Weighting::Projective`): the pixel's own box
//! filter under perspective, against an independent estimate of the pixel
//! integral (stratified point samples in screen space through the exact
//! camera), and its hard cases.

mod common;

use common::{grey, horizon_uv, parallelogram};
use fragtex::lookup::weighting::{MAX_CELLS, WEIGHT_SHARE};
use fragtex::*;
use proptest::prelude::*;

/// The texels of the test texture (64 x 64, values in [0, 1]): a ramp in
/// `t` plus a checker, so both the weighting and the cover matter.
fn value(s: u32, t: u32) -> f32 {
    let ramp = t as f32 / 63.0;
    let check = if ((s >> 3) + (t >> 3)).is_multiple_of(2) {
        0.25
    } else {
        0.0
    };
    0.75 * ramp + check
}

fn texture() -> Texture {
    grey(64, 64, value)
}

/// Box-reconstructed texel at `(u, v)` (tile units, repeat).
fn point(u: f64, v: f64) -> f64 {
    let s = ((u * 64.0).floor() as i64).rem_euclid(64) as u32;
    let t = ((v * 64.0).floor() as i64).rem_euclid(64) as u32;
    f64::from(value(s, t))
}

/// Horizon pixel `(i, j)`'s quad, corners `(i,j), (i+1,j), (i+1,j+1),
/// (i,j+1)`, and its screen-space mean from `n x n` stratified jittered
/// point samples (a fixed LCG: deterministic), with the estimate's
/// standard error.
fn pixel(i: u32, j: u32, n: u32) -> (Quad, f64, f64) {
    let (x, y) = (f64::from(i), f64::from(j));
    let c = |dx: f64, dy: f64| horizon_uv(x + dx, y + dy).expect("below the horizon");
    let quad = [c(0.0, 0.0), c(1.0, 0.0), c(1.0, 1.0), c(0.0, 1.0)];
    let mut seed = 0x9e37_79b9_7f4a_7c15u64 ^ u64::from(i * 1000 + j);
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut sum, mut sq) = (0.0, 0.0);
    let nn = f64::from(n);
    for a in 0..n {
        for b in 0..n {
            let px = x + (f64::from(a) + rnd()) / nn;
            let py = y + (f64::from(b) + rnd()) / nn;
            let uv = horizon_uv(px, py).expect("below the horizon");
            let v = point(uv[0], uv[1]);
            sum += v;
            sq += v * v;
        }
    }
    let m = sum / (nn * nn);
    // stratification only lowers the variance: the plain estimate's error
    // bounds it
    let sigma = ((sq / (nn * nn) - m * m).max(0.0) / (nn * nn)).sqrt();
    (quad, m, sigma)
}

fn with(weighting: Weighting) -> FilterOptions {
    FilterOptions {
        weighting,
        budget: 1 << 16,
        ..FilterOptions::default()
    }
}

/// Near the horizon the quad's uniform weight is far from the pixel's; the
/// projective lookup lands on the screen-space integral within what δ
/// promises (δ/2 of the range for the weight, the rest the cover's), and
/// much closer than the uniform one.
#[test]
fn projective_matches_the_pixel_integral_near_the_horizon() {
    let t = texture();
    let delta = 0.01;
    let (mut worse, mut sum_p, mut sum_u) = (0, 0.0, 0.0);
    for (i, j) in [
        (256, 110),
        (100, 111),
        (400, 113),
        (30, 118),
        (300, 140),
        (200, 200),
    ] {
        let (q, m, sigma) = pixel(i, j, 1024);
        let p = filter_footprint(&q, &t, delta, &with(Weighting::Projective)).unwrap();
        let u = filter_footprint(&q, &t, delta, &with(Weighting::Uniform)).unwrap();
        let (ep, eu) = (
            (f64::from(p.colour[0]) - m).abs(),
            (f64::from(u.colour[0]) - m).abs(),
        );
        assert_eq!(p.weighting, Weighting::Projective, "({i}, {j})");
        assert!(
            p.coarsened || p.weight_error <= 0.5 * delta,
            "({i}, {j}): {p:?}"
        );
        assert!(
            ep <= delta + 5.0 * sigma,
            "pixel ({i}, {j}): projective {} against {m} ± {sigma}: {p:?}",
            p.colour[0]
        );
        if eu > 2.0 * ep + 4.0 * sigma {
            worse += 1;
        }
        (sum_p, sum_u) = (sum_p + ep, sum_u + eu);
    }
    assert!(
        sum_p < 0.5 * sum_u,
        "projective {sum_p} against uniform {sum_u}"
    );
    // the pixels nearest the horizon are where the weights differ most
    assert!(worse >= 2, "the uniform weight was not clearly worse");
}

#[test]
fn parallelograms_give_the_uniform_result_bit_for_bit() {
    let t = texture();
    for q in [
        parallelogram([0.3, 0.7], [0.02, 0.001], [-0.003, 0.05]),
        parallelogram([-12.5, 3.1], [2.0, 0.5], [0.1, 0.3]),
    ] {
        let p = filter_footprint(&q, &t, 0.05, &with(Weighting::Projective)).unwrap();
        let u = filter_footprint(&q, &t, 0.05, &with(Weighting::Uniform)).unwrap();
        assert_eq!(p.colour, u.colour);
        assert_eq!(p.weight_cells, 1);
        assert_eq!(p.weight_error, 0.0);
    }
}

#[test]
fn quads_without_a_projective_measure_fall_back_to_uniform_flagged() {
    let t = texture();
    let cases: [Quad; 4] = [
        [[0.0, 0.0], [2.0, 1.0], [2.0, 0.0], [0.0, 1.0]], // bow-tie
        [[0.0, 0.0], [4.0, 2.0], [0.0, 4.0], [1.0, 2.0]], // non-convex
        [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]], // edge-on: a line
        [[0.5, 0.5]; 4],                                  // a point
    ];
    for q in cases {
        let p = filter_footprint(&q, &t, 0.05, &with(Weighting::Projective)).unwrap();
        let u = filter_footprint(&q, &t, 0.05, &with(Weighting::Uniform)).unwrap();
        assert_eq!(p.weighting, Weighting::Uniform, "{q:?}");
        assert_eq!(p.colour, u.colour, "{q:?}");
    }
}

/// A pixel a hair below the vanishing line: its far corners are thousands
/// of tiles away and `ω` varies by a factor of 10^4 across it. More bands
/// than the cap would be needed: the result is finite, in range, and
/// flagged coarsened with its weighting bound stated.
#[test]
fn the_horizon_sliver_is_stable_and_flagged() {
    let t = texture();
    let yh = 192.0 * (1.0 - 0.25 / (30.0f64).to_radians().tan());
    let y = yh + 1e-4;
    let c = |dx: f64, dy: f64| horizon_uv(200.0 + dx, y + dy).unwrap();
    let q = [c(0.0, 0.0), c(1.0, 0.0), c(1.0, 1.0), c(0.0, 1.0)];
    let p = filter_footprint(&q, &t, 0.05, &with(Weighting::Projective)).unwrap();
    assert!(
        p.colour[0].is_finite() && (0.0..=1.0).contains(&p.colour[0]),
        "{p:?}"
    );
    assert!(p.coarsened && p.weight_error > WEIGHT_SHARE * 0.05, "{p:?}");
    assert_eq!(p.weight_cells, MAX_CELLS);
}

#[test]
fn a_constant_texture_stays_constant_under_projective_weighting() {
    let t = grey(16, 16, |_, _| 0.625);
    for j in [109, 110, 115, 150, 383] {
        for i in [0, 255, 511] {
            let c = |dx: f64, dy: f64| horizon_uv(f64::from(i) + dx, f64::from(j) + dy).unwrap();
            let q = [c(0.0, 0.0), c(1.0, 0.0), c(1.0, 1.0), c(0.0, 1.0)];
            let p = filter_footprint(&q, &t, 0.05, &with(Weighting::Projective)).unwrap();
            assert!((p.colour[0] - 0.625).abs() < 1e-6, "({i}, {j}): {p:?}");
        }
    }
}

fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        -4.0f64..4.0,
        -1e6f64..1e6,
        (-1e-6f64..1e-6).prop_map(|v| 1e7 + v),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(1e300),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, .. ProptestConfig::default() })]

    /// Any quad at all: the projective lookup fails exactly when the
    /// uniform one does, and otherwise gives a finite colour within the
    /// texels' range with a finite, non-negative weighting bound.
    #[test]
    fn projective_is_finite_and_in_range_for_any_quad(
        c in prop::array::uniform8(coord()),
        delta in prop_oneof![Just(0.05), 1e-4f64..2.0],
    ) {
        let t = texture();
        let q = [[c[0], c[1]], [c[2], c[3]], [c[4], c[5]], [c[6], c[7]]];
        let p = filter_footprint(&q, &t, delta, &with(Weighting::Projective));
        let u = filter_footprint(&q, &t, delta, &with(Weighting::Uniform));
        prop_assert_eq!(p.is_ok(), u.is_ok());
        if let Ok(p) = p {
            let v = p.colour[0];
            prop_assert!(v.is_finite() && (-1e-4..=1.0001).contains(&v), "{:?}", p);
            prop_assert!(p.weight_error.is_finite() && p.weight_error >= 0.0, "{:?}", p);
            prop_assert!(p.weight_cells >= 1 && p.weight_cells <= MAX_CELLS);
        }
    }
}

/// The banded outline (one Green's-theorem pass over every band) and the
/// descent mode (one descent weighting every piece by its exact screen
/// area) agree within the weighting bound they both report; the outline's
/// exact agreement with the bands looked up one by one is a unit test of
/// `lookup::weighting`.
#[test]
fn banded_outline_and_the_descent_agree_within_the_bound() {
    let t = common::photo(256, 256);
    let (mut checked, mut upgraded) = (0, 0);
    for j in [109u32, 110, 112, 118, 130, 160, 250] {
        for i in [3u32, 130, 256, 400, 509] {
            let c = |dx: f64, dy: f64| horizon_uv(f64::from(i) + dx, f64::from(j) + dy).unwrap();
            let q = [c(0.0, 0.0), c(1.0, 0.0), c(1.0, 1.0), c(0.0, 1.0)];
            for delta in [0.05, 0.01] {
                let o = with(Weighting::Projective);
                let a = filter_footprint(&q, &t, delta, &o).unwrap();
                let d = filter_footprint(
                    &q,
                    &t,
                    delta,
                    &FilterOptions {
                        mode: Mode::Descent,
                        ..o
                    },
                )
                .unwrap();
                if a.weight_cells == 2 && d.weight_cells == 1 {
                    // a pixel one band would do: only the outline takes it
                    // in two (at another level), within the tighter bound
                    assert!(a.weight_error < d.weight_error, "{a:?} {d:?}");
                    upgraded += 1;
                    continue;
                }
                assert_eq!(a.weight_cells, d.weight_cells);
                if a.family.is_some() && a.weight_cells > 1 && !a.coarsened && !d.coarsened {
                    assert!(
                        (a.colour[0] - d.colour[0]).abs() <= a.weight_error as f32 + 2e-5,
                        "({i}, {j}) delta {delta}: {a:?} {d:?}"
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked >= 10, "only {checked} banded outlines compared");
    assert!(upgraded >= 10, "only {upgraded} two-band outlines");
}
