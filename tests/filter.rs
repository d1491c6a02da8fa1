//! Integration tests of `filter_footprint`: exactness, error bounds against
//! the exact integrator, fragment-cover properties, and every hard case of
//! the brief as its own named test.

mod common;

use common::{checker_1024, grey, parallelogram, photo};
use fragtex::lookup::filter::DEFAULT_BUDGET;
use fragtex::lookup::fragment::{Family, fragments, strips, total_area};
use fragtex::lookup::quad::Footprint;
use fragtex::yardstick::reference::{exact, supersampled};
use fragtex::*;
use proptest::prelude::*;

const REPEAT: [Wrap; 2] = [Wrap::Repeat; 2];

fn opts(mode: Mode) -> FilterOptions {
    FilterOptions {
        mode,
        ..FilterOptions::default()
    }
}

fn all_modes() -> [FilterOptions; 3] {
    [
        opts(Mode::Adaptive),
        opts(Mode::Descent),
        opts(Mode::Strips),
    ]
}

fn rot(c: [f64; 2], w: f64, h: f64, angle: f64) -> Quad {
    let (s, co) = angle.sin_cos();
    parallelogram(c, [w * co, w * s], [-h * s, h * co])
}

/// A 64 x 64 texture with texels in [0, 1] and real contrast everywhere.
fn small_photo() -> Texture {
    photo(64, 64)
}

// ---------------------------------------------------------------- exactness

#[test]
fn constant_texture_returns_the_constant_for_every_quad() {
    let t = grey(37, 23, |_, _| 0.3125);
    let quads: Vec<Quad> = vec![
        rot([0.5, 0.5], 0.01, 0.02, 0.3),
        rot([-3.7, 12.2], 5.0, 0.001, 1.1),
        [[0.0, 0.0], [2.0, 1.0], [2.0, 0.0], [0.0, 1.0]], // bow-tie
        [[0.0, 0.0], [4.0, 2.0], [0.0, 4.0], [1.0, 2.0]], // non-convex
        [
            [1e7, 1e7],
            [1e7 + 1e-6, 1e7],
            [1e7 + 1e-6, 1e7 + 1e-6],
            [1e7, 1e7 + 1e-6],
        ],
        [[0.0, 0.0], [1e9, 0.0], [1e9, 1e9], [0.0, 1e9]],
        [[0.25, 0.25]; 4],
    ];
    for q in &quads {
        for o in all_modes() {
            for wrap in [REPEAT, [Wrap::Clamp; 2], [Wrap::Mirror; 2]] {
                for magnification in [Magnification::Box, Magnification::Bilinear] {
                    let o = FilterOptions {
                        wrap,
                        magnification,
                        ..o
                    };
                    let f = filter_footprint(q, &t, 0.05, &o).unwrap();
                    assert!(
                        (f.colour[0] - 0.3125).abs() < 1e-6,
                        "{q:?} {o:?}: {}",
                        f.colour[0]
                    );
                }
            }
        }
    }
}

#[test]
fn adaptive_mode_is_exact_at_texel_level() {
    // when formula (9) asks for squares finer than texels the adaptive mode
    // clips against texels: the box-filtered integral, exactly
    let t = small_photo();
    for (i, q) in [
        rot([0.3, 0.6], 0.05, 0.03, 0.4),
        rot([2.1, -0.4], 0.2, 0.01, 2.0),
    ]
    .iter()
    .enumerate()
    {
        let f = filter_footprint(q, &t, 0.01, &FilterOptions::default()).unwrap();
        assert_eq!(f.traversal_level, i32::from(t.tree().depth()), "case {i}");
        let e = exact(t.tree(), q, REPEAT).unwrap();
        assert!(
            (f64::from(f.colour[0]) - e[0]).abs() < 1e-6,
            "case {i}: {} vs {}",
            f.colour[0],
            e[0]
        );
        assert_eq!(f.area_ratio, 1.0);
    }
}

#[test]
fn exact_and_supersampled_references_agree() {
    let t = small_photo();
    let q = rot([0.4, 0.45], 0.3, 0.2, 0.7);
    let e = exact(t.tree(), &q, REPEAT).unwrap()[0];
    let s = supersampled(t.tree(), &q, REPEAT, 400, 7).unwrap()[0];
    assert!((e - s).abs() < 2e-3, "{e} vs {s}");
}

// ---------------------------------------------------------------- checker, analytic

#[test]
fn checker_over_known_quads_matches_analytic_values() {
    let t = checker_1024();
    // one white square: s, t in [0, 1/8)
    let q = [[0.01, 0.01], [0.1, 0.01], [0.1, 0.1], [0.01, 0.1]];
    for o in all_modes() {
        assert_eq!(filter_footprint(&q, &t, 0.05, &o).unwrap().colour[0], 1.0);
    }
    // a square straddling the corner of four checker squares symmetrically: 1/2
    let q = rot([0.125, 0.125], 0.05, 0.05, 0.0);
    for o in all_modes() {
        let c = filter_footprint(&q, &t, 0.05, &o).unwrap().colour[0];
        assert!((c - 0.5).abs() < 1e-6, "{c}");
    }
    // a rectangle [0.1, 0.2] x [0.0, 0.1]: s in [0.1, 0.125) white col 0,
    // [0.125, 0.2] black col 1 (rows 0): white fraction 0.025/0.1 = 0.25
    let q = [[0.1, 0.0], [0.2, 0.0], [0.2, 0.1], [0.1, 0.1]];
    let c = filter_footprint(&q, &t, 0.05, &FilterOptions::default())
        .unwrap()
        .colour[0];
    assert!((c - 0.25).abs() < 1e-6, "{c}");
    // a right triangle with legs 0.25 from the checker corner (1/8, 1/8)
    // (the fourth corner lies on its hypotenuse's opposite leg): in
    // x' = s - 1/8, y' = t - 1/8 it is x' + y' <= 1/4. White square (1, 1),
    // x', y' in [0, 1/8], lies wholly inside (area 1/64); the black squares
    // (2, 1) and (1, 2) take the rest; white (2, 2) touches it at a point.
    // Triangle area 1/32, so the mean is (1/64) / (1/32) = 1/2.
    let q = [
        [0.125, 0.125],
        [0.375, 0.125],
        [0.125, 0.375],
        [0.125, 0.25],
    ];
    let e = exact(t.tree(), &q, REPEAT).unwrap()[0];
    assert!((e - 0.5).abs() < 1e-9, "{e}");
    let c = filter_footprint(&q, &t, 0.05, &FilterOptions::default())
        .unwrap()
        .colour[0];
    assert!((f64::from(c) - 0.5).abs() < 1e-6, "{c}");
}

// ---------------------------------------------------------------- properties

fn quad_strategy() -> impl Strategy<Value = Quad> {
    (
        -4.0f64..4.0,
        -4.0f64..4.0,
        -7.0f64..0.0, // log2 of size
        0.0f64..3.0,  // log2 of anisotropy
        0.0f64..std::f64::consts::PI,
        -0.3f64..0.3, // skew / perspective perturbation
    )
        .prop_map(|(cx, cy, ls, la, ang, skew)| {
            let w = ls.exp2() * la.exp2().sqrt();
            let h = ls.exp2() / la.exp2().sqrt();
            let mut q = rot([cx, cy], w, h, ang);
            // perturb one corner to make a general (perspective-like) quad
            q[2][0] += skew * w;
            q[2][1] += skew * h;
            q
        })
}

fn is_convex(q: &Quad) -> bool {
    let mut sign = 0.0;
    for i in 0..4 {
        let (a, b, c) = (q[i], q[(i + 1) % 4], q[(i + 2) % 4]);
        let cr = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if cr != 0.0 {
            if sign != 0.0 && cr.signum() != sign {
                return false;
            }
            sign = cr.signum();
        }
    }
    true
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, .. ProptestConfig::default() })]

    /// Rules 1 and 2 for the strip construction: the fragments cover the
    /// footprint (the footprint's area inside them is all of it) and no two
    /// overlap; area ratio >= 1 and within the bound of estimate (8)
    /// (`sqrt 2` times it for non-convex quads, see `fragment`).
    #[test]
    fn strips_cover_without_overlap_within_the_bound(q in quad_strategy(), d in prop::sample::select(vec![0.5, 0.2, 0.1, 0.05])) {
        let fp = Footprint::new(&q).unwrap();
        let k = fragtex::lookup::level::split_level(d, fp.area, fp.perimeter);
        if let Some((_, frags)) = fragments(&fp, k, 4096) {
            let covered: f64 = frags.iter().map(|r| fp.area_in(r)).sum();
            prop_assert!((covered - fp.area).abs() <= 1e-9 * fp.area, "covered {covered} of {}", fp.area);
            for (i, a) in frags.iter().enumerate() {
                for b in &frags[i + 1..] {
                    prop_assert!(a.intersect(b).area() <= 1e-12 * fp.area);
                }
            }
            let ratio = total_area(&frags) / fp.area;
            let est = fragtex::lookup::level::estimated_error(k, fp.area, fp.perimeter);
            let bound = if is_convex(&q) { est } else { std::f64::consts::SQRT_2 * est };
            prop_assert!(ratio >= 1.0 - 1e-12);
            prop_assert!(ratio - 1.0 <= bound * (1.0 + 1e-9), "ratio {ratio} bound {bound}");
        }
    }

    /// The colour error against the exact integral stays within what delta
    /// allows: at most `2 delta` times the texture's contrast (1 here) in
    /// adaptive mode (the bound in `adaptive` is `sqrt 2 delta` plus a
    /// second-order term), and `3 delta` in strips mode, whose over-cover
    /// (`<= sqrt 2 delta`) adds to the truncation error at level k.
    #[test]
    fn error_within_what_delta_allows(q in quad_strategy(), d in prop::sample::select(vec![0.5, 0.2, 0.1, 0.05, 0.01])) {
        let t = small_photo();
        let e = exact(t.tree(), &q, REPEAT).unwrap()[0];
        let a = filter_footprint(&q, &t, d, &opts(Mode::Adaptive)).unwrap();
        prop_assert!(!a.coarsened);
        prop_assert!((f64::from(a.colour[0]) - e).abs() <= 2.0 * d, "adaptive {} exact {e}", a.colour[0]);
        let s = filter_footprint(&q, &t, d, &opts(Mode::Strips)).unwrap();
        if !s.coarsened {
            prop_assert!((f64::from(s.colour[0]) - e).abs() <= 3.0 * d, "strips {} exact {e}", s.colour[0]);
        }
    }

    /// Under repeat, moving a footprint by whole tiles changes nothing.
    #[test]
    fn whole_tile_translation_is_invariant(q in quad_strategy(), dx in -1000i32..1000, dy in -1000i32..1000) {
        let t = small_photo();
        let moved = q.map(|p| [p[0] + f64::from(dx), p[1] + f64::from(dy)]);
        for o in all_modes() {
            let a = filter_footprint(&q, &t, 0.05, &o).unwrap().colour[0];
            let b = filter_footprint(&moved, &t, 0.05, &o).unwrap().colour[0];
            prop_assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    /// Any finite quad gives a finite colour within the texture's range.
    #[test]
    fn finite_inputs_give_finite_bounded_results(
        c in prop::array::uniform8(-1e9f64..1e9),
        scale in prop::sample::select(vec![1e-12, 1e-6, 1e-3, 1.0, 1e3, 1e9]),
        d in prop::sample::select(vec![1e-6, 0.05, 10.0]),
    ) {
        let t = small_photo();
        let base = [c[0], c[1]];
        let q: Quad = [base, [base[0] + c[2] * scale * 1e-9, base[1] + c[3] * scale * 1e-9],
            [base[0] + c[4] * scale * 1e-9, base[1] + c[5] * scale * 1e-9],
            [base[0] + c[6] * scale * 1e-9, base[1] + c[7] * scale * 1e-9]];
        for o in all_modes() {
            let f = filter_footprint(&q, &t, d, &o).unwrap();
            prop_assert!(f.colour[0].is_finite() && (-1e-4..=1.0001).contains(&f.colour[0]), "{q:?}: {f:?}");
            match o.mode {
                // the outline crosses at most `budget` level-g rows, plus one
                // piece per edge and wrap piece
                Mode::Adaptive => prop_assert!(f.nodes_visited <= 8 * DEFAULT_BUDGET + 256
                    && f.outline_steps <= DEFAULT_BUDGET + 128),
                Mode::Descent => prop_assert!(f.nodes_visited <= 8 * DEFAULT_BUDGET + 256
                    && f.outline_steps == 0),
                // past the visit cap each of the <= 9 daughter classes of a
                // fragment costs one square
                Mode::Strips => prop_assert!(f.fragments <= DEFAULT_BUDGET
                    && f.nodes_visited <= (fragtex::lookup::filter::STRIPS_VISITS_PER_FRAGMENT + 9) * DEFAULT_BUDGET + 16384),
            }
        }
    }
}

// ---------------------------------------------------------------- wrap modes

#[test]
fn wrap_modes_match_the_exact_integral() {
    let t = small_photo();
    let quads = [
        rot([-0.1, 0.5], 0.5, 0.2, 0.3),
        rot([1.05, 1.1], 0.3, 0.4, 1.0),
        rot([-2.5, 3.5], 2.0, 1.5, 0.2),
        rot([0.5, -0.02], 0.02, 0.1, 0.0),
    ];
    for wrap in [
        [Wrap::Clamp; 2],
        [Wrap::Mirror; 2],
        [Wrap::Black; 2],
        [Wrap::Clamp, Wrap::Mirror],
        [Wrap::Black, Wrap::Repeat],
    ] {
        for q in &quads {
            let e = exact(t.tree(), q, wrap).unwrap()[0];
            let o = FilterOptions {
                wrap,
                ..FilterOptions::default()
            };
            let a = filter_footprint(q, &t, 0.01, &o).unwrap().colour[0];
            assert!(
                (f64::from(a) - e).abs() < 0.02,
                "{wrap:?} {q:?}: adaptive {a} vs {e}"
            );
            let o = FilterOptions {
                mode: Mode::Strips,
                ..o
            };
            let s = filter_footprint(q, &t, 0.01, &o).unwrap().colour[0];
            assert!(
                (f64::from(s) - e).abs() < 0.03,
                "{wrap:?} {q:?}: strips {s} vs {e}"
            );
        }
    }
}

#[test]
fn black_outside_counts_area_but_no_colour() {
    let t = grey(8, 8, |_, _| 1.0);
    // half the quad lies left of s = 0
    let q = [[-0.5, 0.25], [0.5, 0.25], [0.5, 0.75], [-0.5, 0.75]];
    let o = FilterOptions {
        wrap: [Wrap::Black, Wrap::Repeat],
        ..FilterOptions::default()
    };
    for mode in [Mode::Adaptive, Mode::Descent, Mode::Strips] {
        let c = filter_footprint(&q, &t, 0.05, &FilterOptions { mode, ..o })
            .unwrap()
            .colour[0];
        assert!((c - 0.5).abs() < 1e-6, "{mode:?}: {c}");
    }
}

#[test]
fn clamp_extends_edge_texels() {
    // left column 1, rest 0: far left of the tile, clamp gives 1
    let t = grey(8, 8, |x, _| if x == 0 { 1.0 } else { 0.0 });
    let q = rot([-50.0, 0.5], 3.0, 0.2, 0.1);
    for mode in [Mode::Adaptive, Mode::Descent, Mode::Strips] {
        let o = FilterOptions {
            wrap: [Wrap::Clamp, Wrap::Clamp],
            mode,
            ..FilterOptions::default()
        };
        let c = filter_footprint(&q, &t, 0.05, &o).unwrap().colour[0];
        assert!((c - 1.0).abs() < 1e-6, "{mode:?}: {c}");
    }
}

// ---------------------------------------------------------------- hard cases

#[test]
fn hard_case_zero_area_point_sample() {
    let t = grey(4, 4, |x, y| (x + 4 * y) as f32 / 16.0);
    // texel (2, 1) covers s in [0.5, 0.75), t in [0.25, 0.5)
    let q = [[0.6, 0.3]; 4];
    for o in all_modes() {
        let f = filter_footprint(&q, &t, 0.05, &o).unwrap();
        assert_eq!(f.kind, Kind::Point);
        assert!((f.colour[0] - 6.0 / 16.0).abs() < 1e-6, "{}", f.colour[0]);
    }
}

#[test]
fn hard_case_collinear_corners_line_sample() {
    let t = grey(4, 4, |x, _| x as f32 / 4.0);
    // a horizontal segment through row 0 from s = 0 to s = 1: mean of columns
    let q = [[0.0, 0.1], [0.5, 0.1], [1.0, 0.1], [0.25, 0.1]];
    for o in all_modes() {
        let f = filter_footprint(&q, &t, 0.05, &o).unwrap();
        assert_eq!(f.kind, Kind::Line);
        assert!((f.colour[0] - 0.375).abs() < 1e-4, "{}", f.colour[0]);
    }
}

#[test]
fn hard_case_bow_tie() {
    // left half 0, right half 1; bow-tie lobes: left triangle area 1/4 ... both lobes
    let t = grey(2, 1, |x, _| x as f32);
    // lobes: x in [0, 0.5] (left, black) and [0.5, 1] (right, white), equal areas
    let q = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
    for o in all_modes() {
        let f = filter_footprint(&q, &t, 0.05, &o).unwrap();
        assert!((f.area - 0.5).abs() < 1e-12);
        assert!((f.colour[0] - 0.5).abs() < 0.05, "{o:?}: {}", f.colour[0]);
    }
    let e = exact(t.tree(), &q, REPEAT).unwrap()[0];
    assert!((e - 0.5).abs() < 1e-12);
}

#[test]
fn hard_case_non_convex_quad() {
    let t = small_photo();
    let q = [[0.1, 0.1], [0.5, 0.3], [0.1, 0.5], [0.2, 0.3]];
    let e = exact(t.tree(), &q, REPEAT).unwrap()[0];
    for o in all_modes() {
        let c = filter_footprint(&q, &t, 0.02, &o).unwrap().colour[0];
        assert!((f64::from(c) - e).abs() < 0.04, "{o:?}: {c} vs {e}");
    }
}

#[test]
fn hard_case_clockwise_equals_counter_clockwise() {
    let t = small_photo();
    let q = rot([0.3, 0.7], 0.2, 0.05, 0.8);
    let r = [q[0], q[3], q[2], q[1]];
    for o in all_modes() {
        let a = filter_footprint(&q, &t, 0.05, &o).unwrap().colour[0];
        let b = filter_footprint(&r, &t, 0.05, &o).unwrap().colour[0];
        assert!((a - b).abs() < 1e-6);
    }
}

#[test]
fn hard_case_corners_1e9_apart() {
    let t = small_photo();
    let q = [[0.0, 0.0], [1e9, 0.0], [1e9, 1e9], [0.0, 1e9]];
    for o in all_modes() {
        let f = filter_footprint(&q, &t, 0.05, &o).unwrap();
        // the mean over ~10^18 whole tiles is the tile mean
        assert!((f.colour[0] - t.tree().mean()[0]).abs() < 1e-6, "{f:?}");
        // work depends on the shape, not the size: a few times the squares
        // formula (6) says the outline crosses at the level used
        let crossed = fragtex::lookup::level::crossed_squares(f.level_used, f.area.sqrt() * 4.0);
        assert!(f64::from(f.nodes_visited) <= 4.0 * crossed + 64.0, "{f:?}");
    }
}

#[test]
fn hard_case_quad_1e12_wide() {
    let t = grey(4, 4, |x, y| (x + 4 * y) as f32 / 16.0);
    let q = rot([0.6, 0.3], 1e-12, 1e-12, 0.3);
    for o in all_modes() {
        let f = filter_footprint(&q, &t, 0.05, &o).unwrap();
        assert_eq!(f.kind, Kind::Area);
        assert!((f.colour[0] - 6.0 / 16.0).abs() < 1e-6, "{}", f.colour[0]);
    }
}

#[test]
fn hard_case_coordinates_near_1e7() {
    // the same footprint near the origin and 10^7 tiles away agree, and a
    // footprint straddling a texel edge there still splits correctly
    let t = small_photo();
    let q = rot([0.3, 0.4], 0.01, 0.004, 0.5);
    let far = q.map(|p| [p[0] + 1e7, p[1] - 1e7]);
    for o in all_modes() {
        let a = filter_footprint(&q, &t, 0.05, &o).unwrap().colour[0];
        let b = filter_footprint(&far, &t, 0.05, &o).unwrap().colour[0];
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }
    let t2 = grey(2, 1, |x, _| x as f32);
    let q = rot([1e7 + 0.5, 0.5], 1e-6, 1e-6, 0.0);
    let c = filter_footprint(&q, &t2, 0.05, &FilterOptions::default())
        .unwrap()
        .colour[0];
    assert!((c - 0.5).abs() < 1e-3, "{c}");
}

#[test]
fn hard_case_non_finite_inputs_are_errors() {
    let t = small_photo();
    let good = rot([0.5, 0.5], 0.1, 0.1, 0.0);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut q = good;
        q[1][0] = bad;
        assert!(matches!(
            filter_footprint(&q, &t, 0.05, &FilterOptions::default()),
            Err(Error::NonFinite(_))
        ));
        assert!(filter_footprint(&good, &t, bad, &FilterOptions::default()).is_err());
    }
    assert!(filter_footprint(&good, &t, 0.0, &FilterOptions::default()).is_err());
    assert!(filter_footprint(&good, &t, -1.0, &FilterOptions::default()).is_err());
    let zero = FilterOptions {
        budget: 0,
        ..FilterOptions::default()
    };
    assert!(filter_footprint(&good, &t, 0.05, &zero).is_err());
}

/// Corners mixing ordinary values with subnormal, tiny and near-integer
/// ones (fuzzing's `nan-mirror-clamp-subnormal-slope`: an edge whose `dt`
/// is subnormal made its slope infinite and the outline NaN): every mode,
/// wrap and magnification on grey, RGBA and vector textures stays finite and
/// within the texels' range, or is an error.
#[test]
fn hard_case_subnormal_and_tiny_coordinates_stay_in_range() {
    let vals = [
        0.0,
        0.3,
        -0.3,
        4.19e-310,
        -4.19e-310,
        5e-324,
        1e-300,
        -1e-300,
        1e-200,
        1e-30,
        1e-12,
        0.300_000_016_763_806_33,
        14.6,
        -14.6,
        1.0,
        0.999_999_999_999_999_9,
        0.5,
        2.0,
        -1.0,
        1e-7,
    ];
    let grey: Vec<f32> = (0..13 * 9).map(|i| ((i * 7) % 11) as f32 / 10.0).collect();
    let rgba: Vec<f32> = (0..4 * 5 * 4).map(|i| ((i * 5) % 9) as f32 / 8.0).collect();
    let vector = VectorTexture::checker(3, [1.0, 1.0, 0.0, 0.0], [0.0; 4], 2)
        .with_polygon(&[[0.1, 0.1], [0.8, 0.3], [0.4, 0.9]], [0.25, 0.5, 0.0, 0.0]);
    let textures = [
        build_texture(&Texels::from_f32(&grey, 13, 9, 1, 13).unwrap(), None).unwrap(),
        build_texture(&Texels::from_f32(&rgba, 4, 5, 4, 16).unwrap(), None).unwrap(),
        Texture::new(build_vector_tree(&vector, 6, None).unwrap()),
    ];
    let wraps = [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror, Wrap::Black];
    let mut rng = fragtex::yardstick::reference::SplitMix(0x9e37_79b9_7f4a_7c15);
    let mut pick = |n: usize| (rng.next_u64() % n as u64) as usize;
    let mut looked = 0;
    for _ in 0..1000 {
        let q: Quad = std::array::from_fn(|_| [vals[pick(vals.len())], vals[pick(vals.len())]]);
        let delta = [1.5e-47, 0.05, 1e-10][pick(3)];
        let tex = &textures[pick(3)];
        let wrap = [wraps[pick(4)], wraps[pick(4)]];
        for mode in [Mode::Adaptive, Mode::Descent, Mode::Strips] {
            for magnification in [Magnification::Box, Magnification::Bilinear] {
                let o = FilterOptions {
                    wrap,
                    mode,
                    magnification,
                    ..FilterOptions::default()
                };
                if let Ok(f) = filter_footprint(&q, tex, delta, &o) {
                    looked += 1;
                    assert!(
                        f.colour
                            .iter()
                            .all(|c| c.is_finite() && (-1e-3..=1.0 + 1e-3).contains(c)),
                        "{q:?} delta {delta:e} {o:?}: {f:?}"
                    );
                }
            }
        }
    }
    assert!(looked > 2_500, "{looked} lookups succeeded");
}

/// Bow-ties whose crossing lies a hair (1e-62 and less) from a corner, and
/// corners a hair off an edge: fuzzing's `near-crossing-bow-tie-area` had
/// its crossing missed by the ratio test, was split as a simple quad into
/// overlapping triangles, and gave 0.498 where the footprint's mean is
/// 0.139. Every such quad's adaptive result now matches the descent
/// (1e-5) and point sampling of its outline (0.02: the sampling's noise).
#[test]
fn hard_case_near_degenerate_bow_ties_keep_their_area() {
    let t = grey(13, 9, |x, y| ((x * 7 + y * 13 * 7) % 11) as f32 / 10.0);
    let base = [0.0, 0.05, 0.3, 0.25, -0.25, 0.7];
    let hair = [0.0, 1e-62, -4.67e-62, 1e-312, 5e-315, 1e-17, -1e-9];
    let mut rng = fragtex::yardstick::reference::SplitMix(0x5eed_0015);
    let mut pick = |n: usize| (rng.next_u64() % n as u64) as usize;
    let mut quads: Vec<Quad> = vec![[
        [0.300_000_000_000_010_5, 4.667_308_284_293_609e-62],
        [1.039_778_002_35e-312, 1.039_777_937_573e-312],
        [0.0, 0.299_999_999_813_735_5],
        [0.05, 5.388_205_013e-315],
    ]];
    for _ in 0..600 {
        quads.push(std::array::from_fn(|_| {
            [
                base[pick(base.len())] + hair[pick(hair.len())],
                base[pick(base.len())] + hair[pick(hair.len())],
            ]
        }));
    }
    let mut compared = 0;
    for q in &quads {
        let Ok(fp) = Footprint::new(q) else { continue };
        if fp.kind != fragtex::lookup::quad::Kind::Area || fp.area < 1e-3 {
            continue;
        }
        let a = filter_footprint(q, &t, 0.01, &opts(Mode::Adaptive)).unwrap();
        let d = filter_footprint(q, &t, 0.01, &opts(Mode::Descent)).unwrap();
        let s = supersampled(t.tree(), q, REPEAT, 160, 1).unwrap()[0];
        assert!(
            (a.colour[0] - d.colour[0]).abs() < 1e-5,
            "{q:?}: adaptive {a:?} descent {d:?}"
        );
        assert!(
            (f64::from(a.colour[0]) - s).abs() < 0.02,
            "{q:?}: adaptive {} sampled {s} (area {})",
            a.colour[0],
            fp.area
        );
        compared += 1;
    }
    assert!(compared > 150, "{compared} quads compared");
}

/// A first corner a hair below a tile edge (-4.9e-63: its fraction of the
/// tile rounded to 1) put every cell index of the local frame one cell
/// off at the deep levels tiny footprints read: fuzzing's
/// `frac-rounds-to-one` read texel 0 for a footprint lying in the last
/// one. Footprints from 1e-59 to 1e-12 tiles (at 0; 1e-12 at 1 and -3)
/// whose first corner sits just
/// right of a tile edge in s and a hair below one in t lie in the texel
/// below-left of the corner: every mode gives that texel (as a square well
/// inside it does); 0.05-tile ones match point sampling of their outline.
#[test]
fn hard_case_first_corner_a_hair_below_a_tile_edge() {
    let t = grey(13, 9, |x, y| ((x * 7 + y * 13 * 7) % 11) as f32 / 10.0);
    let square = |c: [f64; 2], h: f64| -> Quad {
        [
            [c[0] - h, c[1] - h],
            [c[0] + h, c[1] - h],
            [c[0] + h, c[1] + h],
            [c[0] - h, c[1] + h],
        ]
    };
    let mut compared = 0;
    for hair in [-4.861_730_686_041_259e-63, -1e-300, -1e-17] {
        for edge in [0.0f64, 1.0, -3.0] {
            let inside = square([edge - 0.5 / 13.0, edge - 0.5 / 9.0], 1e-4);
            let texel = filter_footprint(&inside, &t, 0.01, &opts(Mode::Descent))
                .unwrap()
                .colour[0];
            for size in [1.2e-59, 1e-30, 1e-12, 0.05] {
                if size < 1e-15 && edge != 0.0 {
                    continue; // 1 - 1e-30 is 1: no footprint left
                }
                // corner 0 just right of the edge in s (where it is
                // representable), a hair below it in t; the rest below-left
                let a = [edge + 2.4e-310, edge + hair];
                let q: Quad = [
                    a,
                    [a[0] - size, a[1] - 0.3 * size],
                    [a[0] - 1.2 * size, a[1] - size],
                    [a[0] - 0.2 * size, a[1] - 0.9 * size],
                ];
                let want = if size < 1e-3 {
                    f64::from(texel)
                } else {
                    supersampled(t.tree(), &q, REPEAT, 160, 1).unwrap()[0]
                };
                for mode in [Mode::Adaptive, Mode::Descent, Mode::Strips] {
                    let f = filter_footprint(&q, &t, 0.01, &opts(mode)).unwrap();
                    assert!(
                        (f64::from(f.colour[0]) - want).abs() < 0.03,
                        "{q:?} {mode:?}: {} want {want}",
                        f.colour[0]
                    );
                }
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 24);
}

#[test]
fn hard_case_grazing_sliver_is_bounded_and_flagged() {
    // a horizon-like sliver: 3 texels wide, 40 tiles long, at a tiny delta;
    // a 1024^2 texture, so the texel level lies beyond the budget
    let t = photo(1024, 1024);
    let q = rot([0.3, 0.3], 40.0, 3.0 / 1024.0, 1.3);
    let f = filter_footprint(&q, &t, 1e-4, &FilterOptions::default()).unwrap();
    assert!(f.coarsened, "{f:?}");
    assert!(f.level_used < f.level);
    assert!(f.nodes_visited <= 8 * DEFAULT_BUDGET);
    let e = supersampled(t.tree(), &q, REPEAT, 2000, 3).unwrap()[0];
    assert!(
        (f64::from(f.colour[0]) - e).abs() < 0.02,
        "{} vs {e}",
        f.colour[0]
    );
    let s = filter_footprint(&q, &t, 1e-4, &opts(Mode::Strips)).unwrap();
    assert!(s.coarsened && s.fragments <= DEFAULT_BUDGET);
}

/// A budget smaller than any level's strip count: a footprint across the
/// origin crosses the grid line through 0 at every level, so it needs 2
/// strips even 2^60 tiles wide. With a budget of 1 the strips mode found no
/// level, took the tile mean (0.9375 where every mode else gives 1) and did
/// not flag it (CI's fuzzing, `fuzz/regressions/filter_extreme/`). It now
/// works with 2 strips at least, like the descent with its few squares.
#[test]
fn hard_case_budget_below_two_strips_still_integrates() {
    let t = small_photo();
    // a triangle across both axes' line through 0, under repeat
    let q = [
        [1.5e-5, 0.0],
        [-1.5e-5, -2e-3],
        [-1.5e-5, -1.5e-5],
        [-1.5e-5, -1.5e-5],
    ];
    let want = exact(t.tree(), &q, REPEAT).unwrap();
    for budget in [1, 2, 3] {
        let o = FilterOptions {
            budget,
            ..opts(Mode::Strips)
        };
        let f = filter_footprint(&q, &t, 1e-3, &o).unwrap();
        assert!(
            f.fragments >= 2 && f.family.is_some(),
            "budget {budget}: {f:?}"
        );
        // 3 delta: the strips' over-cover bound (texels in [0, 1]); a
        // coarsened set is flagged and covers area_ratio x the footprint,
        // so its mean is off by at most the share it adds
        let bound = if f.coarsened {
            assert!(f.level_used < f.level, "{f:?}");
            1.0 - 1.0 / f.area_ratio + 3e-3
        } else {
            3e-3
        };
        for k in 0..4 {
            assert!(
                (f64::from(f.colour[k]) - want[k]).abs() <= bound,
                "budget {budget}, channel {k}: {:?} vs {want:?}, {f:?}",
                f.colour
            );
        }
    }
}

#[test]
fn many_tiles_cost_what_few_tiles_cost() {
    // a square over 10 tiles and one over 10^6 tiles: the same work
    let t = small_photo();
    let few = rot([0.5, 0.5], 10f64.sqrt(), 10f64.sqrt(), 0.2);
    let many = rot([0.5, 0.5], 1000.0, 1000.0, 0.2);
    for o in all_modes() {
        // at level < 0 adaptive mode descends (whole tiles at once), so the
        // few-tile quad is measured on the same path; the outline path it
        // would take is cheaper still
        let path = if o.mode == Mode::Adaptive {
            opts(Mode::Descent)
        } else {
            o
        };
        let a = filter_footprint(&few, &t, 0.05, &path).unwrap();
        let b = filter_footprint(&many, &t, 0.05, &o).unwrap();
        assert_eq!(b.outline_steps, 0);
        // the same shape at 10^5 times the area: about the same work (the
        // grid's alignment with the corners differs, hence the factor 2)
        let work = |f: &fragtex::Filtered| f.nodes_visited;
        assert!(
            work(&b) <= 2 * work(&a),
            "{o:?}: {} vs {}",
            work(&b),
            work(&a)
        );
        assert!(b.daughter_fragments >= 999_000, "{}", b.daughter_fragments);
    }
}

// ---------------------------------------------------------------- magnification

#[test]
fn bilinear_magnification_is_smooth_and_exact_at_texel_centres() {
    let t = grey(4, 1, |x, _| [0.0, 1.0, 0.0, 1.0][x as usize]);
    let o = FilterOptions {
        magnification: Magnification::Bilinear,
        ..FilterOptions::default()
    };
    let at = |s: f64| {
        let q = rot([s, 0.5], 1e-4, 1e-4, 0.0);
        filter_footprint(&q, &t, 0.05, &o).unwrap().colour[0]
    };
    // texel centres: s = 0.125, 0.375 -> exactly the texel values
    assert!((at(0.125) - 0.0).abs() < 1e-3);
    assert!((at(0.375) - 1.0).abs() < 1e-3);
    // halfway between centres: the average
    assert!((at(0.25) - 0.5).abs() < 1e-3);
    // repeat wrap: between texel 3 (s = 0.875) and texel 0 (s = 1.125)
    assert!((at(1.0) - 0.5).abs() < 1e-3);
    // box mode is a step there
    let q = rot([0.24, 0.5], 1e-4, 1e-4, 0.0);
    assert_eq!(
        filter_footprint(&q, &t, 0.05, &FilterOptions::default())
            .unwrap()
            .colour[0],
        0.0
    );
    // continuity as footprints grow through the blend zone (2 to 4 texels)
    let mut prev: Option<f32> = None;
    for i in 0..=60 {
        let w = (0.5 + 0.1 * i as f64) / 4.0;
        let q = rot([0.3, 0.5], w, 1e-3, 0.0);
        let c = filter_footprint(&q, &t, 0.01, &o).unwrap().colour[0];
        if let Some(p) = prev {
            assert!((c - p).abs() < 0.06, "jump at width {w}: {p} -> {c}");
        }
        prev = Some(c);
    }
}

// ---------------------------------------------------------------- threads

#[test]
fn trees_are_shared_across_threads_without_locks() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Tree>();
    let t = std::sync::Arc::new(small_photo());
    let quads: Vec<Quad> = (0..200)
        .map(|i| rot([i as f64 * 0.013, i as f64 * 0.007], 0.02, 0.01, i as f64))
        .collect();
    let single: Vec<f32> = quads
        .iter()
        .map(|q| {
            filter_footprint(q, &t, 0.05, &FilterOptions::default())
                .unwrap()
                .colour[0]
        })
        .collect();
    let handles: Vec<_> = (0..4)
        .map(|_| {
            let t = t.clone();
            let quads = quads.clone();
            std::thread::spawn(move || {
                quads
                    .iter()
                    .map(|q| {
                        filter_footprint(q, &t, 0.05, &FilterOptions::default())
                            .unwrap()
                            .colour[0]
                    })
                    .collect::<Vec<f32>>()
            })
        })
        .collect();
    for h in handles {
        assert_eq!(h.join().unwrap(), single);
    }
}

#[test]
fn strips_family_choice_is_reported() {
    let t = small_photo();
    // long in s: strips across s (GX) follow it
    let q = rot([0.5, 0.5], 0.5, 0.02, 0.02);
    let f = filter_footprint(&q, &t, 0.1, &opts(Mode::Strips)).unwrap();
    let fp = Footprint::new(&q).unwrap();
    let gx = total_area(&strips(&fp, Family::Gx, f.level_used));
    let gz = total_area(&strips(&fp, Family::Gz, f.level_used));
    assert_eq!(
        f.family,
        Some(if gx <= gz { Family::Gx } else { Family::Gz })
    );
    assert!((f.area_ratio - gx.min(gz) / fp.area).abs() < 1e-12);
}

// ---------------------------------------------------------------- vector trees

mod vector_textures {
    use super::*;
    use fragtex::texture::vector::{VectorTexture, build_vector_tree, exact_integral};

    fn mean_of(tex: &VectorTexture, q: &Quad) -> f64 {
        let (sum, area) = exact_integral(tex, q);
        sum[0] / area
    }

    #[test]
    fn vector_checker_over_squares_and_quads_matches_analytic_values() {
        let white = [1.0, 0.0, 0.0, 0.0];
        let black = [0.0; 4];
        let tex = VectorTexture::checker(8, white, black, 1);
        let tree = Texture::new(build_vector_tree(&tex, 10, None).unwrap());
        // 64 uniform squares: every quad's integral is exact under the tree
        let cases: [Quad; 3] = [
            [[0.1, 0.0], [0.2, 0.0], [0.2, 0.1], [0.1, 0.1]],
            rot([0.31, 0.47], 0.2, 0.13, 0.6),
            [
                [0.125, 0.125],
                [0.375, 0.125],
                [0.125, 0.375],
                [0.125, 0.25],
            ],
        ];
        let analytic = [0.25, mean_of(&tex, &cases[1]), 0.5];
        for (q, want) in cases.iter().zip(analytic) {
            let got = filter_footprint(q, &tree, 0.001, &opts(Mode::Adaptive))
                .unwrap()
                .colour[0];
            assert!(
                (f64::from(got) - want).abs() < 1e-6,
                "{q:?}: {got} vs {want}"
            );
            // the strips over-cover by up to delta (0.1% here): within the bound
            let got = filter_footprint(q, &tree, 0.001, &opts(Mode::Strips))
                .unwrap()
                .colour[0];
            assert!(
                (f64::from(got) - want).abs() < 3e-3,
                "strips {q:?}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn vector_disc_over_squares_and_quads_matches_exact_area() {
        let tex = VectorTexture::disc([0.5, 0.5], 0.3, 2048, [1.0, 0.0, 0.0, 0.0], [0.0; 4], 1);
        let tree = Texture::new(build_vector_tree(&tex, 14, None).unwrap());
        // dyadic squares: the tree's means are exact there
        for (x, y, l) in [
            (0.25, 0.25, 0.25),
            (0.5, 0.5, 0.125),
            (0.75, 0.5, 0.0625),
            (0.0, 0.0, 1.0),
        ] {
            let q = [[x, y], [x + l, y], [x + l, y + l], [x, y + l]];
            let want = mean_of(&tex, &q);
            let got = filter_footprint(&q, &tree, 0.001, &FilterOptions::default())
                .unwrap()
                .colour[0];
            assert!(
                (f64::from(got) - want).abs() < 1e-6,
                "square {q:?}: {got} vs {want}"
            );
        }
        // a general quad: only full-depth cells cut by both outlines deviate
        let q = rot([0.62, 0.41], 0.21, 0.17, 0.45);
        let want = mean_of(&tex, &q);
        let got = filter_footprint(&q, &tree, 0.001, &FilterOptions::default())
            .unwrap()
            .colour[0];
        assert!((f64::from(got) - want).abs() < 1e-5, "{got} vs {want}");
    }
}
