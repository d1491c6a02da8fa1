//! `filter_footprint_shared` over rows of pixel quads gives
//! `filter_footprint`'s colours, and does reuse sides: perspective grids of
//! corners (the shape a corner-ray renderer makes), grey and RGB, repeat
//! and mirror wraps, both weightings, near and far from the origin, across tile edges; and
//! exactly `filter_footprint`'s where nothing can be shared.

use fragtex::yardstick::reference::SplitMix;
use fragtex::{
    FilterOptions, Quad, SharedSides, Texels, Texture, Weighting, Wrap, build_texture,
    filter_footprint, filter_footprint_shared,
};

fn texture(n: u32, channels: u32, seed: u64) -> Texture {
    let mut rng = SplitMix(seed);
    let mut v = Vec::new();
    for y in 0..n {
        for x in 0..n {
            let plate = (0.02 * f64::from(x * x + y * y)).cos();
            for _ in 0..channels {
                v.push((0.5 + 0.3 * plate + 0.2 * rng.next_f64()) as f32);
            }
        }
    }
    let t = Texels::from_linear_premultiplied(v, n, n, channels).unwrap();
    build_texture(&t, None).unwrap()
}

/// The corners of a `w x h` pixel grid seen on a plane in perspective: a
/// homography with `ω` growing down the image (the horizon above it),
/// rotated in the texture plane by `angle` and offset by `far` tiles.
fn grid(w: usize, h: usize, angle: f64, roll: f64, far: f64, scale: f64) -> Vec<Vec<[f64; 2]>> {
    (0..=h)
        .map(|j| {
            (0..=w)
                .map(|i| {
                    let (x, y) = (i as f64 - w as f64 / 2.0, j as f64 + 2.0);
                    // a rolled camera: the horizon not along the rows
                    let (x, y) = (
                        x * roll.cos() - y * roll.sin() * 0.1,
                        y + x * roll.sin() * 0.1,
                    );
                    let depth = 40.0 / y;
                    let (u, v) = (x * depth * scale, depth * depth * scale);
                    let (c, s) = (angle.cos(), angle.sin());
                    [far + c * u - s * v, 0.5 * far + s * u + c * v]
                })
                .collect()
        })
        .collect()
}

fn quads(g: &[Vec<[f64; 2]>]) -> Vec<Vec<Quad>> {
    (0..g.len() - 1)
        .map(|j| {
            (0..g[j].len() - 1)
                .map(|i| [g[j][i], g[j][i + 1], g[j + 1][i + 1], g[j + 1][i]])
                .collect()
        })
        .collect()
}

#[test]
fn rows_of_pixels_share_sides_and_keep_their_colours() {
    let textures = [texture(64, 1, 1), texture(128, 3, 2)];
    let mut reused_total = 0;
    let mut lookups = 0;
    let mut worst: f64 = 0.0;
    let mut by_camera = [0; 4];
    for (n, tex) in textures.iter().enumerate() {
        for (m, (angle, roll, far)) in [
            (0.35, 0.0, 0.0),
            (1.1, 0.2, 3.7),
            (-0.6, -0.1, 1.0e5),
            (2.5, 0.0, -17.25),
        ]
        .into_iter()
        .enumerate()
        {
            for (wrap, weighting) in [
                (Wrap::Repeat, Weighting::Projective),
                (Wrap::Mirror, Weighting::Projective),
                (Wrap::Repeat, Weighting::Uniform),
            ] {
                for delta in [0.05, 0.5] {
                    let o = FilterOptions {
                        wrap: [wrap; 2],
                        weighting,
                        ..FilterOptions::default()
                    };
                    let g = grid(24, 12, angle, roll, far, 0.002 * (1 + n + m) as f64);
                    for row in quads(&g) {
                        let mut sides = SharedSides::new();
                        for q in &row {
                            let alone = filter_footprint(q, tex, delta, &o).unwrap();
                            let with =
                                filter_footprint_shared(q, tex, delta, &o, &mut sides).unwrap();
                            lookups += 1;
                            for c in 0..4 {
                                let (a, b) =
                                    (f64::from(alone.colour[c]), f64::from(with.colour[c]));
                                // f32 colours: a few units in the last place
                                let d = (a - b).abs() / a.abs().max(1e-3);
                                worst = worst.max(d);
                                assert!(
                                    d <= 4.0 * f64::from(f32::EPSILON),
                                    "{q:?} {wrap:?} {weighting:?} delta {delta}: {alone:?} vs {with:?}"
                                );
                            }
                            assert!(with.outline_steps <= alone.outline_steps + 6);
                        }
                        reused_total += sides.reused_pieces();
                        by_camera[m] += sides.reused_pieces();
                    }
                }
            }
        }
    }
    // sharing does happen, for every camera (the rolled ones' band lines
    // cross the shared side at different heights: the split is moved),
    // though not for the short pieces of many thin bands
    assert!(
        reused_total * 4 > lookups && by_camera.iter().all(|&r| r > 100),
        "{reused_total} pieces reused over {lookups} lookups, by camera {by_camera:?}"
    );
    eprintln!(
        "{lookups} lookups, {reused_total} pieces reused, worst relative difference {worst:e}"
    );
}

/// Quads in no row order, and the wraps that do not share,
/// give `filter_footprint`'s colours bit for bit.
#[test]
fn unshared_lookups_are_filter_footprints_own() {
    let tex = texture(64, 3, 3);
    let g = grid(16, 8, 0.7, 0.0, 2.0, 0.004);
    let mut all: Vec<Quad> = quads(&g).into_iter().flatten().collect();
    // a shuffle: no quad follows its left neighbour
    let mut rng = SplitMix(9);
    for i in (1..all.len()).rev() {
        let j = (rng.next_f64() * (i + 1) as f64) as usize;
        all.swap(i, j);
    }
    all.retain(|q| q.iter().all(|p| p[0].is_finite()));
    for (wrap, weighting, shuffled) in [
        (Wrap::Repeat, Weighting::Projective, true),
        (Wrap::Clamp, Weighting::Projective, false),
        (Wrap::Black, Weighting::Projective, false),
        (Wrap::Clamp, Weighting::Uniform, false),
    ] {
        let o = FilterOptions {
            wrap: [wrap; 2],
            weighting,
            ..FilterOptions::default()
        };
        let list: Vec<Quad> = if shuffled {
            all.clone()
        } else {
            quads(&g).into_iter().flatten().collect()
        };
        let mut sides = SharedSides::new();
        for (k, q) in list.iter().enumerate() {
            if shuffled && k > 0 && list[k - 1][1] == q[0] {
                continue; // a neighbour after all: may share
            }
            let alone = filter_footprint(q, &tex, 0.05, &o).unwrap();
            let with = filter_footprint_shared(q, &tex, 0.05, &o, &mut sides).unwrap();
            assert_eq!(
                alone.colour.map(f32::to_bits),
                with.colour.map(f32::to_bits),
                "{q:?} {wrap:?} {weighting:?}"
            );
        }
        assert_eq!(sides.reused_pieces(), 0, "{wrap:?} {weighting:?}");
    }
}
