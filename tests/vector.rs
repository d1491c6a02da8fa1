//! Vector texture trees: exact means, uniform structure, fill rules,
//! compositing, the `exact_integral` yardstick, SVG input, bad input.

use fragtex::texture::tree::NodeRef;
use fragtex::texture::vector::{
    FillRule, Shape, VectorTexture, build_vector_tree, exact_integral, regular_polygon,
};
use fragtex::{Error, Tree};

type Pt = [f64; 2];

// ---------------------------------------------------------------------------
// independent helpers (f64 Sutherland-Hodgman against convex polygons)
// ---------------------------------------------------------------------------

fn area(p: &[Pt]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| p[i][0] * p[(i + 1) % n][1] - p[(i + 1) % n][0] * p[i][1])
        .sum::<f64>()
        / 2.0
}

/// Clip `subject` by the convex polygon `clip` (either orientation).
fn clip_convex(subject: &[Pt], clip: &[Pt]) -> Vec<Pt> {
    let sign = area(clip).signum();
    let mut out = subject.to_vec();
    for i in 0..clip.len() {
        let (a, b) = (clip[i], clip[(i + 1) % clip.len()]);
        let side = |p: Pt| sign * ((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]));
        let input = std::mem::take(&mut out);
        for j in 0..input.len() {
            let (p, q) = (input[j], input[(j + 1) % input.len()]);
            let (sp, sq) = (side(p), side(q));
            if sp >= 0.0 {
                out.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                let t = sp / (sp - sq);
                out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
    }
    out
}

fn rect(s0: f64, t0: f64, s1: f64, t1: f64) -> Vec<Pt> {
    vec![[s0, t0], [s1, t0], [s1, t1], [s0, t1]]
}

/// Every node of a tree with its unit rectangle.
fn all_nodes(tree: &Tree) -> Vec<(NodeRef, [f64; 4])> {
    let mut out = Vec::new();
    let mut stack = vec![tree.root()];
    while let Some(n) = stack.pop() {
        if n.rect.is_empty() {
            continue;
        }
        out.push((n, tree.unit_rect(&n.rect)));
        if let Some(c) = tree.children(&n) {
            stack.extend(c);
        }
    }
    out
}

/// Checker colour-a coverage of a rectangle, analytically.
fn checker_a_fraction(n: u32, r: [f64; 4]) -> f64 {
    let h = 1.0 / f64::from(n);
    let mut a = 0.0;
    for j in 0..n {
        for i in 0..n {
            if (i + j) % 2 == 0 {
                let w = (r[2].min(f64::from(i + 1) * h) - r[0].max(f64::from(i) * h)).max(0.0);
                let v = (r[3].min(f64::from(j + 1) * h) - r[1].max(f64::from(j) * h)).max(0.0);
                a += w * v;
            }
        }
    }
    a / ((r[2] - r[0]) * (r[3] - r[1]))
}

/// Deterministic pseudo-random numbers in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

const WHITE: [f32; 4] = [1.0, 0.0, 0.0, 0.0];
const BLACK: [f32; 4] = [0.0; 4];

// ---------------------------------------------------------------------------
// checker
// ---------------------------------------------------------------------------

#[test]
fn checker_every_node_mean_is_analytic_and_squares_are_uniform_leaves() {
    let tex = VectorTexture::checker(8, WHITE, BLACK, 1);
    let tree = build_vector_tree(&tex, 10, None).unwrap();
    assert_eq!(
        (tree.width(), tree.height(), tree.depth()),
        (1024, 1024, 10)
    );
    // root, 4 + 16 mixed, 64 uniform squares at level 3
    assert_eq!(tree.node_count(), 1 + 4 + 16 + 64);
    assert_eq!(tree.leaf_count(), 64);
    for (n, r) in all_nodes(&tree) {
        let want = checker_a_fraction(8, r);
        let got = f64::from(tree.node(n.index).mean[0]);
        assert!(
            (got - want).abs() < 1e-7,
            "node {} level {} {r:?}: {got} vs {want}",
            n.index,
            n.level
        );
        if tree.node(n.index).is_leaf() {
            assert_eq!(n.level, 3);
            assert!(want == 0.0 || want == 1.0);
        }
    }
    // square (0, 0) is colour a
    assert_eq!(tree.point(0.01, 0.01)[0], 1.0);
    assert_eq!(tree.point(0.13, 0.01)[0], 0.0);
}

#[test]
fn checker_with_odd_size_has_exact_means_at_full_depth() {
    // n = 3: square edges at thirds are not dyadic, so every level is mixed
    // along them; means still exact
    let tex = VectorTexture::checker(3, WHITE, BLACK, 1);
    let tree = build_vector_tree(&tex, 7, None).unwrap();
    for (n, r) in all_nodes(&tree) {
        let want = checker_a_fraction(3, r);
        let got = f64::from(tree.node(n.index).mean[0]);
        assert!(
            (got - want).abs() < 1e-6,
            "level {} {r:?}: {got} vs {want}",
            n.level
        );
    }
    // memory ~ outline length: 4 lines of length 1 at 2^7 cells, not 4^7
    assert!(tree.node_count() < 6000, "{}", tree.node_count());
}

// ---------------------------------------------------------------------------
// disc
// ---------------------------------------------------------------------------

#[test]
fn disc_root_and_node_means_match_the_exact_polygon() {
    let (c, r, n) = ([0.5, 0.5], 0.4, 4096u32);
    let tex = VectorTexture::disc(c, r, n, WHITE, BLACK, 1);
    let tree = build_vector_tree(&tex, 10, None).unwrap();
    let poly = regular_polygon(c, r, n);
    let poly_area = 0.5 * f64::from(n) * r * r * (std::f64::consts::TAU / f64::from(n)).sin();
    assert!((area(&poly) - poly_area).abs() < 1e-12);
    let root = f64::from(tree.mean()[0]);
    assert!((root - poly_area).abs() < 1e-6, "{root} vs {poly_area}");
    assert!((root - std::f64::consts::PI * r * r).abs() < 1e-6);
    let mut rng = Lcg(7);
    let nodes = all_nodes(&tree);
    let mut mixed_checked = 0;
    for _ in 0..300 {
        let (nr, ur) = nodes[(rng.next() * nodes.len() as f64) as usize];
        let sq = rect(ur[0], ur[1], ur[2], ur[3]);
        let want = area(&clip_convex(&poly, &sq)) / area(&sq);
        let got = f64::from(tree.node(nr.index).mean[0]);
        assert!(
            (got - want).abs() < 1e-6,
            "level {} {ur:?}: {got} vs {want}",
            nr.level
        );
        mixed_checked += usize::from(want > 0.0 && want < 1.0);
    }
    assert!(mixed_checked > 100);
    // uniform leaves are exactly inside or outside
    for (nr, ur) in &nodes {
        let nd = tree.node(nr.index);
        if nd.is_leaf() && nr.level < 10 {
            assert!(nd.mean[0] == 0.0 || nd.mean[0] == 1.0, "{ur:?}");
        }
    }
}

#[test]
fn memory_grows_with_outline_not_area() {
    let tex = VectorTexture::disc([0.5, 0.5], 0.4, 4096, WHITE, BLACK, 1);
    let mut counts = Vec::new();
    for depth in [12u8, 16] {
        let t0 = std::time::Instant::now();
        let tree = build_vector_tree(&tex, depth, None).unwrap();
        let dt = t0.elapsed();
        println!(
            "disc r=0.4 depth {depth}: {} nodes, {} bytes ({:.1} MB), built in {:.3} s",
            tree.node_count(),
            tree.bytes(),
            tree.bytes() as f64 / 1e6,
            dt.as_secs_f64()
        );
        assert!((f64::from(tree.mean()[0]) - std::f64::consts::PI * 0.16).abs() < 1e-5);
        counts.push(tree.node_count() as f64);
    }
    // ~2x per level over 4 levels is 16x; 4^4 = 256 would mean area growth
    let ratio = counts[1] / counts[0];
    assert!((14.0..18.0).contains(&ratio), "ratio {ratio}");
    // about 5 nodes per outline length measured in finest squares
    let per = counts[1] / (std::f64::consts::TAU * 0.4 * 65536.0);
    assert!((3.0..8.0).contains(&per), "{per}");
}

#[test]
#[ignore = "depth 20 takes seconds and ~300 MB; run with --ignored (or the vector_memory example)"]
fn memory_at_depth_20() {
    let tex = VectorTexture::disc([0.5, 0.5], 0.4, 4096, WHITE, BLACK, 1);
    let t0 = std::time::Instant::now();
    let tree = build_vector_tree(&tex, 20, None).unwrap();
    println!(
        "disc r=0.4 depth 20: {} nodes, {} bytes, built in {:.2} s",
        tree.node_count(),
        tree.bytes(),
        t0.elapsed().as_secs_f64()
    );
    assert!((f64::from(tree.mean()[0]) - std::f64::consts::PI * 0.16).abs() < 1e-5);
    assert!(tree.node_count() < 20_000_000);
}

// ---------------------------------------------------------------------------
// exact_integral
// ---------------------------------------------------------------------------

#[test]
fn exact_integral_on_squares_and_quads() {
    let checker = VectorTexture::checker(8, WHITE, BLACK, 1);
    // squares: analytic
    for r in [
        [0.0, 0.0, 1.0, 1.0],
        [0.1, 0.2, 0.6, 0.45],
        [0.125, 0.25, 0.375, 0.5],
        [0.3, 0.3, 0.31, 0.9],
    ] {
        let (sum, a) = exact_integral(&checker, &rect(r[0], r[1], r[2], r[3]));
        let ar = (r[2] - r[0]) * (r[3] - r[1]);
        assert!((a - ar).abs() < 1e-12);
        let want = checker_a_fraction(8, r) * ar;
        assert!((sum[0] - want).abs() < 1e-9, "{r:?}: {} vs {want}", sum[0]);
    }
    // quads: clip against every square independently
    let quads: [Vec<Pt>; 3] = [
        vec![[0.1, 0.1], [0.8, 0.2], [0.9, 0.9], [0.2, 0.7]],
        vec![[0.5, 0.05], [0.95, 0.5], [0.5, 0.95], [0.05, 0.5]],
        vec![[0.33, 0.41], [0.37, 0.40], [0.38, 0.47], [0.31, 0.46]],
    ];
    for q in &quads {
        let mut want = 0.0;
        for j in 0..8 {
            for i in 0..8 {
                if (i + j) % 2 == 0 {
                    let h = 0.125;
                    want += area(&clip_convex(
                        q,
                        &rect(
                            i as f64 * h,
                            j as f64 * h,
                            (i + 1) as f64 * h,
                            (j + 1) as f64 * h,
                        ),
                    ))
                    .abs();
                }
            }
        }
        let (sum, a) = exact_integral(&checker, q);
        assert!((a - area(q).abs()).abs() < 1e-12);
        assert!((sum[0] - want).abs() < 1e-9, "{q:?}: {} vs {want}", sum[0]);
    }
    // disc: the polygon's clipped area
    let (c, r, n) = ([0.45, 0.55], 0.3, 1000);
    let disc = VectorTexture::disc(c, r, n, [0.25, 1.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0], 2);
    let poly = regular_polygon(c, r, n);
    for q in &quads {
        let inside = area(&clip_convex(&poly, q));
        let (sum, a) = exact_integral(&disc, q);
        // grey+alpha: inside (0.25, 1) over background (0.5, 0) replaces it
        let want_grey = 0.25 * inside + 0.5 * (a - inside);
        let want_alpha = inside;
        assert!(
            (sum[0] - want_grey).abs() < 1e-9,
            "{} vs {want_grey}",
            sum[0]
        );
        assert!((sum[1] - want_alpha).abs() < 1e-9);
    }
    // the whole tile
    let (sum, a) = exact_integral(&disc, &rect(0.0, 0.0, 1.0, 1.0));
    assert!((a - 1.0).abs() < 1e-15);
    assert!((sum[1] - area(&poly)).abs() < 1e-12);
    // a polygon partly outside the tile only counts inside it
    let (_, a) = exact_integral(&disc, &rect(-1.0, 0.5, 0.5, 3.0));
    assert!((a - 0.25).abs() < 1e-12);
}

#[test]
fn exact_integral_rejects_bad_polygons_without_panicking() {
    let tex = VectorTexture::checker(4, WHITE, BLACK, 1);
    assert_eq!(
        exact_integral(&tex, &[[0.0, 0.0], [f64::NAN, 0.5], [1.0, 1.0]]),
        ([0.0; 4], 0.0)
    );
    assert_eq!(
        exact_integral(&tex, &[[0.0, 0.0], [1.0, 1.0]]),
        ([0.0; 4], 0.0)
    );
    assert_eq!(
        exact_integral(&tex, &[[0.0, 0.0], [1e300, 0.0], [1.0, 1.0]]),
        ([0.0; 4], 0.0)
    );
    let (_, a) = exact_integral(&tex, &[[0.2, 0.2], [0.4, 0.4], [0.6, 0.6]]);
    assert_eq!(a, 0.0);
}

// ---------------------------------------------------------------------------
// fill rules and compositing
/// Finest cells crossed by thousands of pieces, some crossing each other:
/// a disc of 100k vertices and a tilted square in one even-odd shape, at
/// depth 3. The sweep's crossing search once tested all pairs of a cell's
/// pieces (fuzzing's `slow-huge-circle-8s`: 7.9 s at depth 6); it now tests
/// only pieces whose `t` ranges overlap, and the leaves must stay exact:
/// each full-depth mean is |A ∩ cell| + |B ∩ cell| - 2 |A ∩ B ∩ cell|.
#[test]
fn leaves_crossed_by_thousands_of_pieces_stay_exact() {
    let a = regular_polygon([0.45, 0.5], 0.3, 100_000);
    let b = vec![[0.5, 0.1], [0.95, 0.45], [0.6, 0.9], [0.15, 0.55]];
    let tex = VectorTexture::new(1, BLACK).with_shape(Shape::new(
        vec![a.clone(), b.clone()],
        FillRule::EvenOdd,
        WHITE,
    ));
    let depth = 3;
    let tree = build_vector_tree(&tex, depth, None).unwrap();
    let cells = 1u32 << depth;
    let side = 1.0 / f64::from(cells);
    let mut mixed = 0;
    for y in 0..cells {
        for x in 0..cells {
            let (s0, t0) = (f64::from(x) * side, f64::from(y) * side);
            let sq = rect(s0, t0, s0 + side, t0 + side);
            let ia = area(&clip_convex(&a, &sq));
            let ib = area(&clip_convex(&b, &sq));
            let iab = area(&clip_convex(&clip_convex(&a, &sq), &b));
            let want = (ia + ib - 2.0 * iab) / area(&sq);
            let got = f64::from(tree.cell(x, y)[0]);
            assert!(
                (got - want).abs() < 1e-6,
                "cell ({x}, {y}): {got} vs {want}"
            );
            mixed += usize::from(want > 1e-3 && want < 1.0 - 1e-3);
        }
    }
    // the two outlines cross in some cells, and many cells are partly covered
    assert!(mixed >= 20, "{mixed}");
}

// ---------------------------------------------------------------------------

#[test]
fn even_odd_ring_and_nonzero() {
    let (c, n) = ([0.5, 0.5], 2048);
    let outer = regular_polygon(c, 0.4, n);
    let inner = regular_polygon(c, 0.2, n);
    let (ao, ai) = (area(&outer), area(&inner));
    let mut reversed = inner.clone();
    reversed.reverse();
    let cases = [
        (FillRule::EvenOdd, inner.clone(), ao - ai),
        (FillRule::NonZero, inner.clone(), ao),
        (FillRule::NonZero, reversed.clone(), ao - ai),
        (FillRule::EvenOdd, reversed, ao - ai),
    ];
    for (rule, hole, want) in cases {
        let tex = VectorTexture::new(1, BLACK).with_shape(Shape::new(
            vec![outer.clone(), hole],
            rule,
            WHITE,
        ));
        let tree = build_vector_tree(&tex, 9, None).unwrap();
        let got = f64::from(tree.mean()[0]);
        assert!((got - want).abs() < 1e-6, "{rule:?}: {got} vs {want}");
        let (sum, _) = exact_integral(&tex, &rect(0.0, 0.0, 1.0, 1.0));
        assert!((sum[0] - want).abs() < 1e-9);
        let centre = tree.point(0.5, 0.5)[0];
        assert_eq!(centre, if (want - ao).abs() < 1e-9 { 1.0 } else { 0.0 });
        assert_eq!(tree.point(0.5, 0.19)[0], 1.0, "in the ring");
        assert_eq!(tree.point(0.02, 0.02)[0], 0.0);
    }
}

/// The {5/2} pentagram (self-overlapping) and its outline as a 10-gon.
fn pentagram(c: Pt, r: f64) -> (Vec<Pt>, Vec<Pt>, f64, f64) {
    use std::f64::consts::PI;
    let tip = |k: usize| {
        let a = -PI / 2.0 + 2.0 * PI * k as f64 / 5.0;
        [c[0] + r * a.cos(), c[1] + r * a.sin()]
    };
    let star: Vec<Pt> = (0..5).map(|k| tip((2 * k) % 5)).collect();
    let ri = r * (2.0 * PI / 5.0).cos() / (PI / 5.0).cos();
    let inner = |k: usize| {
        let a = -PI / 2.0 + 2.0 * PI * k as f64 / 5.0 + PI / 5.0;
        [c[0] + ri * a.cos(), c[1] + ri * a.sin()]
    };
    let outline: Vec<Pt> = (0..5).flat_map(|k| [tip(k), inner(k)]).collect();
    let pentagon = 2.5 * ri * ri * (2.0 * PI / 5.0).sin();
    let side = 2.0 * ri * (PI / 5.0).sin();
    let tips = 5.0 * 0.5 * side * (r - ri * (PI / 5.0).cos());
    (star, outline, pentagon + tips, tips)
}

#[test]
fn self_overlapping_star_nonzero_and_even_odd() {
    let (star, outline, full, tips) = pentagram([0.5, 0.52], 0.45);
    assert!((area(&outline).abs() - full).abs() < 1e-12);
    for (rule, want) in [(FillRule::NonZero, full), (FillRule::EvenOdd, tips)] {
        let tex =
            VectorTexture::new(1, BLACK).with_shape(Shape::new(vec![star.clone()], rule, WHITE));
        let tree = build_vector_tree(&tex, 9, None).unwrap();
        let got = f64::from(tree.mean()[0]);
        assert!((got - want).abs() < 1e-6, "{rule:?}: {got} vs {want}");
        let (sum, _) = exact_integral(&tex, &rect(0.0, 0.0, 1.0, 1.0));
        assert!((sum[0] - want).abs() < 1e-9, "{rule:?} exact: {}", sum[0]);
        assert_eq!(
            tree.point(0.5, 0.52)[0],
            if rule == FillRule::NonZero { 1.0 } else { 0.0 }
        );
    }
    // Under nonzero the star's inner edges are invisible: its tree is the
    // tree of its outline drawn as a simple 10-gon, node for node.
    let a = build_vector_tree(
        &VectorTexture::new(1, BLACK).with_polygon(&star, WHITE),
        9,
        None,
    )
    .unwrap();
    let b = build_vector_tree(
        &VectorTexture::new(1, BLACK).with_polygon(&outline, WHITE),
        9,
        None,
    )
    .unwrap();
    let e = build_vector_tree(
        &VectorTexture::new(1, BLACK).with_shape(Shape::new(
            vec![star.clone()],
            FillRule::EvenOdd,
            WHITE,
        )),
        9,
        None,
    )
    .unwrap();
    assert_eq!(a.node_count(), b.node_count());
    assert!(
        e.node_count() > a.node_count() + 500,
        "{} vs {}",
        e.node_count(),
        a.node_count()
    );
    for (x, y) in a.nodes().zip(b.nodes()) {
        assert_eq!(x.first_child, y.first_child);
        assert!((x.mean[0] - y.mean[0]).abs() < 1e-6);
    }
}

#[test]
fn edges_between_equal_colours_are_invisible() {
    // two triangles of one colour sharing a diagonal make a square: the
    // shared edge is not visible, so the tree is the square's
    let c = [0.2, 0.4, 0.6, 1.0];
    let (p, q, r, s) = ([0.2, 0.3], [0.7, 0.3], [0.7, 0.8], [0.2, 0.8]);
    let two = VectorTexture::new(4, [0.0; 4])
        .with_polygon(&[p, q, r], c)
        .with_polygon(&[p, r, s], c);
    let one = VectorTexture::new(4, [0.0; 4]).with_polygon(&[p, q, r, s], c);
    let (a, b) = (
        build_vector_tree(&two, 9, None).unwrap(),
        build_vector_tree(&one, 9, None).unwrap(),
    );
    assert_eq!(a.node_count(), b.node_count());
    assert!(a.nodes().eq(b.nodes()));
}

#[test]
fn overlapping_alpha_shapes_composite_in_painters_order() {
    // opaque black background, half-transparent red then blue (premultiplied)
    let bg = [0.0, 0.0, 0.0, 1.0];
    let red = [0.5, 0.0, 0.0, 0.5];
    let blue = [0.0, 0.0, 0.5, 0.5];
    let a = rect(0.125, 0.125, 0.625, 0.625);
    let b = rect(0.375, 0.375, 0.875, 0.875);
    let tex = VectorTexture::new(4, bg)
        .with_polygon(&a, red)
        .with_polygon(&b, blue);
    let tree = build_vector_tree(&tex, 8, None).unwrap();
    // red over black, blue over black, blue over (red over black)
    let only_a = [0.5, 0.0, 0.0, 1.0];
    let only_b = [0.0, 0.0, 0.5, 1.0];
    let both = [0.25, 0.0, 0.5, 1.0];
    assert_eq!(tree.point(0.2, 0.2), only_a);
    assert_eq!(tree.point(0.8, 0.8), only_b);
    assert_eq!(tree.point(0.5, 0.5), both);
    assert_eq!(tree.point(0.05, 0.9), bg);
    let (aa, ab, ov) = (0.25 - 0.0625, 0.25 - 0.0625, 0.0625);
    let rest = 1.0 - aa - ab - ov;
    for ch in 0..4 {
        let want = aa * only_a[ch] as f64
            + ab * only_b[ch] as f64
            + ov * both[ch] as f64
            + rest * bg[ch] as f64;
        assert!(
            (f64::from(tree.mean()[ch]) - want).abs() < 1e-7,
            "channel {ch}"
        );
    }
    // the other order gives red over blue in the overlap
    let swapped = VectorTexture::new(4, bg)
        .with_polygon(&b, blue)
        .with_polygon(&a, red);
    let t2 = build_vector_tree(&swapped, 8, None).unwrap();
    assert_eq!(t2.point(0.5, 0.5), [0.5, 0.0, 0.25, 1.0]);
    // dyadic rectangles: every square is uniform at level 3, no deeper
    assert!(all_nodes(&tree).iter().all(|(n, _)| n.level <= 3));
}

#[test]
fn opaque_shapes_hide_what_is_below_and_rgb_replaces() {
    // a disc fully under an opaque square: its outline is not visible, so
    // the tree is the square's alone
    let disc = regular_polygon([0.4, 0.4], 0.1, 256);
    let square = rect(0.25, 0.25, 0.75, 0.75);
    let hidden = VectorTexture::new(3, [0.0, 0.0, 1.0, 0.0])
        .with_polygon(&disc, [1.0, 0.0, 0.0, 0.0])
        .with_polygon(&square, [0.0, 1.0, 0.0, 0.0]);
    let t = build_vector_tree(&hidden, 10, None).unwrap();
    let only = build_vector_tree(
        &VectorTexture::new(3, [0.0, 0.0, 1.0, 0.0]).with_polygon(&square, [0.0, 1.0, 0.0, 0.0]),
        10,
        None,
    )
    .unwrap();
    assert_eq!(t.node_count(), only.node_count());
    assert_eq!(t.node_count(), 1 + 4 + 16);
    assert_eq!(t.mean(), [0.0, 0.25, 0.75, 0.0]);
    // the disc on top: RGB replaces
    let on_top = VectorTexture::new(3, [0.0, 0.0, 1.0, 0.0])
        .with_polygon(&square, [0.0, 1.0, 0.0, 0.0])
        .with_polygon(&disc, [1.0, 0.0, 0.0, 0.0]);
    let t = build_vector_tree(&on_top, 10, None).unwrap();
    assert_eq!(t.point(0.4, 0.4), [1.0, 0.0, 0.0, 0.0]);
    let ad = area(&disc);
    let m = t.mean();
    assert!((f64::from(m[0]) - ad).abs() < 1e-6);
    assert!((f64::from(m[1]) - (0.25 - ad)).abs() < 1e-6);
    assert!((f64::from(m[2]) - 0.75).abs() < 1e-6);
}

#[test]
fn shapes_outside_the_tile_are_clipped() {
    // covers s < 0.3 everywhere, extending far beyond the tile
    let tex = VectorTexture::new(1, BLACK).with_polygon(&rect(-5.0, -2.0, 0.3, 7.0), WHITE);
    let tree = build_vector_tree(&tex, 6, None).unwrap();
    assert!((f64::from(tree.mean()[0]) - 0.3).abs() < 1e-7);
    // a shape wholly left of the tile, or wholly around it
    let left = VectorTexture::new(1, BLACK).with_polygon(&rect(-2.0, 0.2, -1.0, 0.7), WHITE);
    assert_eq!(build_vector_tree(&left, 6, None).unwrap().node_count(), 1);
    let around = VectorTexture::new(1, BLACK).with_polygon(&rect(-2.0, -2.0, 3.0, 3.0), WHITE);
    let t = build_vector_tree(&around, 6, None).unwrap();
    assert_eq!((t.node_count(), t.mean()[0]), (1, 1.0));
}

// ---------------------------------------------------------------------------
// tree vs yardstick at random nodes
// ---------------------------------------------------------------------------

#[test]
fn node_means_match_exact_integral_at_random_nodes() {
    let (star, _, _, _) = pentagram([0.6, 0.45], 0.35);
    let mut tex = VectorTexture::checker(5, [0.2, 0.1, 0.0, 1.0], [0.7, 0.9, 0.3, 1.0], 4);
    tex.push(Shape::new(
        vec![regular_polygon([0.35, 0.6], 0.27, 300)],
        FillRule::NonZero,
        [0.1, 0.0, 0.4, 0.5],
    ));
    tex.push(Shape::new(
        vec![star],
        FillRule::EvenOdd,
        [0.3, 0.3, 0.0, 0.6],
    ));
    tex.push(Shape::polygon(
        &[[0.05, 0.93], [0.93, 0.07], [0.98, 0.12], [0.1, 0.98]],
        [0.0, 0.2, 0.2, 0.25],
    ));
    let tree = build_vector_tree(&tex, 9, None).unwrap();
    let nodes = all_nodes(&tree);
    let mut rng = Lcg(42);
    for i in 0..80 {
        let (n, r) = if i == 0 {
            nodes[0]
        } else {
            nodes[(rng.next() * nodes.len() as f64) as usize]
        };
        let (sum, a) = exact_integral(&tex, &rect(r[0], r[1], r[2], r[3]));
        let m = tree.node(n.index).mean;
        for ch in 0..4 {
            let want = sum[ch] / a;
            assert!(
                (f64::from(m[ch]) - want).abs() < 2e-6,
                "level {} {r:?} ch {ch}: {} vs {want}",
                n.level,
                m[ch]
            );
        }
    }
}

// ---------------------------------------------------------------------------
// progress and bad input
// ---------------------------------------------------------------------------

#[test]
fn progress_reports_and_cancels() {
    let tex = VectorTexture::disc([0.5, 0.5], 0.4, 512, WHITE, BLACK, 1);
    let mut seen = Vec::new();
    let mut p = |f: f64| {
        seen.push(f);
        true
    };
    build_vector_tree(&tex, 14, Some(&mut p)).unwrap();
    assert!(seen.len() > 3);
    assert!(seen.windows(2).all(|w| w[0] <= w[1]));
    assert!(seen.iter().all(|f| (0.0..=1.0).contains(f)));
    assert_eq!(*seen.last().unwrap(), 1.0);
    let mut stop = |_f: f64| false;
    assert!(matches!(
        build_vector_tree(&tex, 14, Some(&mut stop)),
        Err(Error::Cancelled)
    ));
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let good = VectorTexture::disc([0.5, 0.5], 0.3, 64, WHITE, BLACK, 1);
    assert!(matches!(
        build_vector_tree(&good, 0, None),
        Err(Error::InvalidArgument(_))
    ));
    assert!(matches!(
        build_vector_tree(&good, 99, None),
        Err(Error::InvalidArgument(_))
    ));
    assert!(matches!(
        build_vector_tree(&good, 25, None),
        Err(Error::InvalidArgument(_))
    ));
    let mut c0 = good.clone();
    c0.channels = 0;
    assert!(matches!(
        build_vector_tree(&c0, 5, None),
        Err(Error::InvalidArgument(_))
    ));
    c0.channels = 5;
    assert!(matches!(
        build_vector_tree(&c0, 5, None),
        Err(Error::InvalidArgument(_))
    ));
    let nan = VectorTexture::new(1, BLACK)
        .with_polygon(&[[0.1, 0.1], [f64::NAN, 0.5], [0.9, 0.9]], WHITE);
    assert!(matches!(
        build_vector_tree(&nan, 5, None),
        Err(Error::InvalidShapes(_))
    ));
    let inf = VectorTexture::new(1, BLACK)
        .with_polygon(&[[0.1, 0.1], [f64::INFINITY, 0.5], [0.9, 0.9]], WHITE);
    assert!(matches!(
        build_vector_tree(&inf, 5, None),
        Err(Error::InvalidShapes(_))
    ));
    let far =
        VectorTexture::new(1, BLACK).with_polygon(&[[0.1, 0.1], [1e7, 0.5], [0.9, 0.9]], WHITE);
    assert!(matches!(
        build_vector_tree(&far, 5, None),
        Err(Error::InvalidShapes(_))
    ));
    let bad_colour = VectorTexture::new(1, [f32::NAN; 4]);
    assert!(matches!(
        build_vector_tree(&bad_colour, 5, None),
        Err(Error::InvalidShapes(_))
    ));
    let bad_alpha = VectorTexture::new(2, [0.5, 1.5, 0.0, 0.0]);
    assert!(matches!(
        build_vector_tree(&bad_alpha, 5, None),
        Err(Error::InvalidShapes(_))
    ));
    // degenerate shapes are fine: nothing drawn
    let degenerate = VectorTexture::new(1, BLACK)
        .with_polygon(&[], WHITE)
        .with_polygon(&[[0.5, 0.5]], WHITE)
        .with_polygon(&[[0.5, 0.5], [0.5, 0.5], [0.5, 0.5]], WHITE)
        .with_polygon(&[[0.1, 0.1], [0.9, 0.9]], WHITE);
    let t = build_vector_tree(&degenerate, 5, None).unwrap();
    assert_eq!((t.node_count(), t.mean()[0]), (1, 0.0));
    // an empty texture is one leaf
    let t = build_vector_tree(&VectorTexture::new(4, [0.1, 0.2, 0.3, 1.0]), 12, None).unwrap();
    assert_eq!((t.node_count(), t.mean()), (1, [0.1, 0.2, 0.3, 1.0]));
}

#[test]
fn depth_one_and_constructor_edge_cases() {
    let tex = VectorTexture::disc([0.5, 0.5], 0.4, 2, WHITE, BLACK, 1); // raised to a triangle
    let t = build_vector_tree(&tex, 1, None).unwrap();
    assert_eq!(t.node_count(), 5);
    let tri = regular_polygon([0.5, 0.5], 0.4, 3);
    assert!((f64::from(t.mean()[0]) - area(&tri)).abs() < 1e-7);
    let c = VectorTexture::checker(0, WHITE, BLACK, 1);
    assert_eq!(build_vector_tree(&c, 4, None).unwrap().node_count(), 1);
}

// ---------------------------------------------------------------------------
// SVG
// ---------------------------------------------------------------------------

const SVG: &str = r##"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="200" viewBox="0 0 100 100">
  <rect id="r" x="0" y="0" width="50" height="25" fill="#ff0000"/>
  <circle id="c" cx="75" cy="75" r="20" fill="#00ff00" fill-opacity="0.5"/>
  <path id="hole" fill-rule="evenodd" fill="#0000ff" d="M10 40 H40 V70 H10 Z M20 50 H30 V60 H20 Z"/>
  <g transform="translate(60 10) scale(2)"><rect id="t" width="10" height="5" fill="#ffffff"/></g>
</svg>"##;

#[test]
fn svg_shapes_map_onto_the_unit_square() {
    let (tex, warnings) = fragtex::texture::svg::parse_svg(SVG.as_bytes()).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(tex.channels, 4);
    assert_eq!(tex.shapes.len(), 4);
    let tree = build_vector_tree(&tex, 10, None).unwrap();
    let circle = std::f64::consts::PI * 0.2 * 0.2;
    let (rect_a, hole_a, t_a) = (0.5 * 0.25, 0.09 - 0.01, 0.2 * 0.1);
    let want = [
        rect_a + t_a,
        0.5 * circle + t_a,
        hole_a + t_a,
        rect_a + 0.5 * circle + hole_a + t_a,
    ];
    let m = tree.mean();
    for ch in 0..4 {
        // circles are four cubic arcs: area up to ~2.5e-4 relative above the true circle
        assert!(
            (f64::from(m[ch]) - want[ch]).abs() < 5e-5,
            "channel {ch}: {} vs {}",
            m[ch],
            want[ch]
        );
    }
    // against the yardstick, exactly (same polygons)
    let (sum, _) = exact_integral(&tex, &rect(0.0, 0.0, 1.0, 1.0));
    for ch in 0..4 {
        assert!((f64::from(m[ch]) - sum[ch]).abs() < 1e-6);
    }
    assert_eq!(tree.point(0.2, 0.1), [1.0, 0.0, 0.0, 1.0]);
    assert_eq!(tree.point(0.25, 0.55), [0.0; 4], "inside the even-odd hole");
    assert_eq!(tree.point(0.15, 0.45), [0.0, 0.0, 1.0, 1.0]);
    assert_eq!(tree.point(0.7, 0.15), [1.0; 4], "transformed group");
    assert_eq!(tree.point(0.75, 0.75), [0.0, 0.5, 0.0, 0.5]);
}

#[test]
fn svg_strokes_clips_gradients_and_warnings() {
    let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100">
      <defs>
        <linearGradient id="g"><stop offset="0" stop-color="#000000"/><stop offset="1" stop-color="#ffffff"/></linearGradient>
        <clipPath id="cp"><circle cx="50" cy="50" r="30"/></clipPath>
      </defs>
      <line x1="10" y1="95" x2="90" y2="95" stroke="#ffffff" stroke-width="4"/>
      <g clip-path="url(#cp)"><rect x="0" y="0" width="100" height="50" fill="#ffffff"/></g>
      <rect id="grad" x="0" y="0" width="10" height="10" fill="url(#g)"/>
    </svg>"##;
    let (tex, warnings) = fragtex::texture::svg::parse_svg(svg.as_bytes()).unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("gradient") && w.contains("'grad'")),
        "{warnings:?}"
    );
    assert_eq!(tex.shapes.len(), 3);
    // the stroke: 80 x 4 (butt caps)
    let (s, _) = exact_integral(&tex, &rect(0.0, 0.9, 1.0, 1.0));
    assert!((s[3] - 0.8 * 0.04).abs() < 1e-6, "{}", s[3]);
    // the clipped rect: the upper half of the circle (SVG circles are four
    // cubic arcs, up to 2.7e-4 of the radius outside the true circle)
    let (s, _) = exact_integral(&tex, &rect(0.15, 0.15, 0.85, 0.5));
    let half = 0.5 * std::f64::consts::PI * 0.09;
    assert!((s[3] / half - 1.0).abs() < 5e-4, "{} vs {half}", s[3]);
    // the gradient: mean of black and white in linear light, opaque
    let (s, a) = exact_integral(&tex, &rect(0.0, 0.0, 0.1, 0.1));
    assert!((s[0] / a - 0.5).abs() < 1e-6 && (s[3] / a - 1.0).abs() < 1e-9);
}

/// Hostile sizes. An arc of radius 9e35 user units is refused before
/// `usvg` expands it into 1.5 M curve pieces (`svg_arcs`; the fuzzing
/// inputs `slow-huge-circle-8s` and `oom-huge-circle.svg`), naming the
/// element, also when it is gzip-compressed or set from CSS. Cubics, which
/// `usvg` keeps as they are, meet fragtex's own cap: past 2^20 flattened
/// points in a document the rest become chords, with a warning.
#[test]
fn svg_huge_arcs_are_refused_and_huge_curves_capped() {
    let head = r#"<svg xmlns="http://www.w3.org/2000/svg" width="256" height="256">"#;
    for body in [
        r#"<circle cx="64" cy="64" r="9e35"/>"#,
        r#"<path d="M 10 10 A 5e20 5e20 0 0 1 20 20 Z"/>"#,
        r#"<style>.big { r: 1e30 }</style><circle class="big" cx="1" cy="1"/>"#,
    ] {
        let svg = format!("{head}{body}</svg>");
        match fragtex::texture::svg::parse_svg(svg.as_bytes()) {
            Err(Error::Decode { reason, .. }) => {
                assert!(reason.contains("is beyond 1e9"), "{body}: {reason}")
            }
            other => panic!("{body}: {other:?}"),
        }
    }
    // the same circle, gzip-compressed
    let svg = format!(r#"{head}<circle cx="64" cy="64" r="9e35"/></svg>"#);
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    std::io::Write::write_all(&mut gz, svg.as_bytes()).unwrap();
    let gz = gz.finish().unwrap();
    assert!(matches!(
        fragtex::texture::svg::parse_svg(&gz),
        Err(Error::Decode { .. })
    ));
    // 3000 cubics bulging 200 tiles out: about 700 points each at depth 6
    let mut d = String::from("M 0 0");
    for i in 0..3000 {
        let x = f64::from(i % 256);
        d.push_str(&format!(" C {x} 51200 {x} -51200 {} 128", x + 1.0));
    }
    let svg = format!(r#"{head}<path d="{d} Z"/></svg>"#);
    let (tex, warnings) = fragtex::texture::svg::parse_svg_for_depth(svg.as_bytes(), 6).unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("the rest are drawn as chords")),
        "{warnings:?}"
    );
    let points: usize = tex
        .shapes
        .iter()
        .flat_map(|s| &s.contours)
        .map(Vec::len)
        .sum();
    assert!(points <= (1 << 20) + 3001, "{points}");
}

#[test]
fn svg_errors() {
    assert!(matches!(
        fragtex::texture::svg::parse_svg(b"<svg"),
        Err(Error::Decode { .. })
    ));
    assert!(matches!(
        fragtex::texture::svg::parse_svg(b"not svg at all"),
        Err(Error::Decode { .. })
    ));
    let missing = std::path::Path::new("/nonexistent/x.svg");
    assert!(matches!(
        fragtex::texture::svg::load_svg_tree(missing, 8, None),
        Err(Error::Io { .. })
    ));
    let dir = tempfile::Builder::new()
        .prefix("fragtex-vector-")
        .tempdir()
        .unwrap();
    let junk = dir.path().join("junk.svg");
    std::fs::write(&junk, b"<svg><rect").unwrap();
    match fragtex::texture::svg::load_svg_tree(&junk, 8, None) {
        Err(Error::Decode { path, .. }) => assert_eq!(path, junk),
        other => panic!("{other:?}"),
    }
    let good = dir.path().join("good.svg");
    std::fs::write(&good, SVG).unwrap();
    let t = fragtex::texture::svg::load_svg_tree(&good, 9, None).unwrap();
    assert_eq!(t.width(), 512);
    assert!(matches!(
        fragtex::texture::svg::load_svg_tree(&good, 0, None),
        Err(Error::InvalidArgument(_))
    ));
}

// ---------------------------------------------------------------------------
// randomized stress: degenerate and self-intersecting geometry
// ---------------------------------------------------------------------------

/// Random textures whose vertices sit on a 1/16 grid (edges along node
/// sides, vertices on node corners, crossings at node centres, shared and
/// collinear edges) or anywhere, self-intersecting, both rules, with alpha.
fn random_texture(rng: &mut Lcg, snapped: bool) -> VectorTexture {
    let mut tex = VectorTexture::new(4, [rng.next() as f32 * 0.2, 0.0, 0.1, 1.0]);
    let coord = |rng: &mut Lcg| {
        let v = rng.next() * 1.2 - 0.1;
        if snapped {
            (v * 16.0).round() / 16.0
        } else {
            v
        }
    };
    for _ in 0..(3 + (rng.next() * 5.0) as usize) {
        let contours = (0..1 + (rng.next() * 2.0) as usize)
            .map(|_| {
                (0..3 + (rng.next() * 6.0) as usize)
                    .map(|_| [coord(rng), coord(rng)])
                    .collect()
            })
            .collect();
        let rule = if rng.next() < 0.5 {
            FillRule::NonZero
        } else {
            FillRule::EvenOdd
        };
        let a = if rng.next() < 0.3 {
            1.0
        } else {
            rng.next() as f32
        };
        let colour = [
            rng.next() as f32 * a,
            rng.next() as f32 * a,
            rng.next() as f32 * a,
            a,
        ];
        tex.push(Shape::new(contours, rule, colour));
    }
    // two abutting squares of one colour share an edge
    let c = [0.3, 0.6, 0.2, 1.0];
    tex.push(Shape::polygon(&rect(0.25, 0.5, 0.5, 0.75), c));
    tex.push(Shape::polygon(&rect(0.5, 0.5, 0.75, 0.75), c));
    tex
}

#[test]
fn random_degenerate_textures_match_the_yardstick() {
    let mut rng = Lcg(2024);
    for case in 0..8 {
        let tex = random_texture(&mut rng, case % 2 == 0);
        let depth = 6;
        let tree = build_vector_tree(&tex, depth, None).unwrap();
        let nodes = all_nodes(&tree);
        for i in 0..40 {
            let (n, r) = if i == 0 {
                nodes[0]
            } else {
                nodes[(rng.next() * nodes.len() as f64) as usize]
            };
            let nd = tree.node(n.index);
            let (sum, a) = exact_integral(&tex, &rect(r[0], r[1], r[2], r[3]));
            for (ch, (m, s)) in nd.mean.iter().zip(sum).enumerate() {
                let want = s / a;
                assert!(
                    (f64::from(*m) - want).abs() < 2e-6,
                    "case {case} level {} {r:?} ch {ch}: {m} vs {want}",
                    n.level
                );
            }
            // a uniform leaf above full depth is uniform: its quarters agree
            if nd.is_leaf() && n.level < depth {
                let (mx, my) = (0.5 * (r[0] + r[2]), 0.5 * (r[1] + r[3]));
                for q in [
                    [r[0], r[1], mx, my],
                    [mx, r[1], r[2], my],
                    [r[0], my, mx, r[3]],
                    [mx, my, r[2], r[3]],
                ] {
                    let (s, qa) = exact_integral(&tex, &rect(q[0], q[1], q[2], q[3]));
                    for (v, m) in s.iter().zip(nd.mean) {
                        assert!(
                            (v / qa - f64::from(m)).abs() < 2e-6,
                            "case {case} leaf {r:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn svg_unsupported_features_are_never_silent() {
    let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" width="100" height="100">
      <defs>
        <pattern id="pat" width="10" height="10" patternUnits="userSpaceOnUse"><rect width="5" height="5" fill="red"/></pattern>
        <mask id="m"><rect width="50" height="50" fill="white"/></mask>
      </defs>
      <text id="label" x="10" y="50" font-size="20">Hi</text>
      <rect id="pr" width="20" height="20" fill="url(#pat)"/>
      <image x="0" y="0" width="10" height="10" xlink:href="data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU5ErkJggg=="/>
      <g id="masked" mask="url(#m)"><rect width="30" height="30" fill="blue"/></g>
      <g id="half" opacity="0.5"><rect width="30" height="30" fill="blue"/><rect x="10" width="30" height="30" fill="blue"/></g>
      <rect id="far" x="1e12" width="10" height="10" fill="blue"/>
    </svg>"##;
    let (tex, warnings) = fragtex::texture::svg::parse_svg(svg.as_bytes()).unwrap();
    let has = |a: &str, b: &str| warnings.iter().any(|w| w.contains(a) && w.contains(b));
    assert!(has("text", "'label'"), "{warnings:?}");
    assert!(has("pattern", "'pat'"), "{warnings:?}");
    assert!(has("image", "skipped"), "{warnings:?}");
    assert!(has("mask", "'masked'"), "{warnings:?}");
    assert!(has("opacity", "'half'"), "{warnings:?}");
    assert!(has("beyond", "'far'"), "{warnings:?}");
    // drawn: the masked rect (unmasked) and the two half-opacity rects
    assert_eq!(tex.shapes.len(), 3);
    assert!(
        tex.shapes
            .iter()
            .skip(1)
            .all(|s| (s.colour[3] - 0.5).abs() < 1e-6)
    );
}
