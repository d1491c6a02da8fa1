//! Lookups per second of `filter_footprint` by footprint class x delta x
//! mode, on a 1024^2 photo-like raster texture and a vector texture (depth
//! 12), the textures of `examples/accuracy.rs`.
//!
//! ```text
//! cargo bench --bench lookup                          # everything (~7 min)
//! cargo bench --bench lookup -- 'photo/aniso_16'      # one class
//! cargo bench --bench lookup -- 'adaptive/0.05'       # one mode and delta
//! ```
//!
//! Each benchmark cycles through 64 quads of its class (random rotation
//! and position from a fixed seed), one lookup per iteration; criterion
//! reports the time per lookup and, as throughput, lookups per second.
//! The classes are those of `examples/accuracy.rs` (which also measures the
//! error against the exact integral); keep the two in step.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use fragtex::reference::SplitMix;
use fragtex::vector::{VectorTexture, build_vector_tree, regular_polygon};
use fragtex::{FilterOptions, Mode, Quad, Texels, Tree, build_tree, filter_footprint};

const DELTAS: [f64; 5] = [0.5, 0.2, 0.1, 0.05, 0.01];
const MODES: [(Mode, &str); 2] = [(Mode::Adaptive, "adaptive"), (Mode::Strips, "strips")];
/// One texel of a 1024^2 texture, in tile units.
const TEXEL: f64 = 1.0 / 1024.0;
/// Quads per class, cycled through.
const QUADS: usize = 64;

/// Grey tree from a function of texel (column, row), values taken as linear.
fn grey(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> Tree {
    let data = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| f(x, y))
        .collect();
    build_tree(
        &Texels::from_linear_premultiplied(data, w, h, 1).expect("texels"),
        None,
    )
    .expect("tree")
}

/// The photo-like texture of `tests/common/mod.rs`.
fn photo(w: u32, h: u32) -> Tree {
    grey(w, h, |x, y| {
        let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
        let hash = ((x.wrapping_mul(73856093) ^ y.wrapping_mul(19349663)) % 1000) as f32 / 1000.0;
        (0.4 + 0.3 * (6.0 * u).sin() * (4.0 * v).cos() + 0.3 * hash).clamp(0.0, 1.0)
    })
}

/// The vector texture of `examples/accuracy.rs`: the horizon checker's
/// 8 x 8 squares, a grey 256-gon disc and a dark grey slanted triangle.
fn vector_texture() -> VectorTexture {
    VectorTexture::checker(8, [1.0, 0.0, 0.0, 0.0], [0.0; 4], 1)
        .with_polygon(&regular_polygon([0.5, 0.5], 0.3, 256), [0.5, 0.0, 0.0, 0.0])
        .with_polygon(
            &[[0.05, 0.9], [0.95, 0.6], [0.9, 0.75]],
            [0.25, 0.0, 0.0, 0.0],
        )
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Class {
    SmallIso,
    LargeIso,
    Aniso4,
    Aniso16,
    Aniso256,
    Sliver,
    Tiles1e4,
}

impl Class {
    const ALL: [Class; 7] = [
        Class::SmallIso,
        Class::LargeIso,
        Class::Aniso4,
        Class::Aniso16,
        Class::Aniso256,
        Class::Sliver,
        Class::Tiles1e4,
    ];

    fn slug(self) -> &'static str {
        match self {
            Class::SmallIso => "small_iso",
            Class::LargeIso => "large_iso",
            Class::Aniso4 => "aniso_4",
            Class::Aniso16 => "aniso_16",
            Class::Aniso256 => "aniso_256",
            Class::Sliver => "sliver",
            Class::Tiles1e4 => "tiles_1e4",
        }
    }

    /// Corners around the origin before rotation (tile units); the same
    /// shapes as `examples/accuracy.rs`.
    fn shape(self) -> Quad {
        let rect = |w: f64, h: f64| {
            [
                [-w / 2.0, -h / 2.0],
                [w / 2.0, -h / 2.0],
                [w / 2.0, h / 2.0],
                [-w / 2.0, h / 2.0],
            ]
        };
        let t = TEXEL;
        match self {
            // ~2 texels across
            Class::SmallIso => rect(2.0 * t, 2.0 * t),
            // ~200 texels across
            Class::LargeIso => rect(200.0 * t, 200.0 * t),
            Class::Aniso4 => rect(8.0 * t, 2.0 * t),
            Class::Aniso16 => rect(32.0 * t, 2.0 * t),
            Class::Aniso256 => rect(512.0 * t, 2.0 * t),
            // horizon-like: long, thin, tapering 2 -> 6 texels over 400
            Class::Sliver => [
                [-200.0 * t, -t],
                [200.0 * t, -3.0 * t],
                [200.0 * t, 3.0 * t],
                [-200.0 * t, t],
            ],
            // 100 x 100 tiles
            Class::Tiles1e4 => rect(100.0, 100.0),
        }
    }

    /// `n` quads: random rotation, random position in a random tile of
    /// `[-4, 4)^2`, from a fixed seed (same stream as the example).
    fn quads(self, n: usize) -> Vec<Quad> {
        let mut rng = SplitMix(0xF8A6_7E40 ^ (self as u64).wrapping_mul(0x9E37_79B9));
        let shape = self.shape();
        (0..n)
            .map(|_| {
                let ang = rng.next_f64() * std::f64::consts::TAU;
                let (s, c) = ang.sin_cos();
                let cx = rng.next_f64() + (rng.next_f64() * 8.0).floor() - 4.0;
                let cy = rng.next_f64() + (rng.next_f64() * 8.0).floor() - 4.0;
                shape.map(|p| [cx + c * p[0] - s * p[1], cy + s * p[0] + c * p[1]])
            })
            .collect()
    }
}

fn bench_texture(c: &mut Criterion, name: &str, tree: &Tree) {
    for class in Class::ALL {
        let quads = class.quads(QUADS);
        let mut g = c.benchmark_group(format!("{name}/{}", class.slug()));
        g.throughput(Throughput::Elements(1));
        for (mode, mode_name) in MODES {
            let o = FilterOptions {
                mode,
                ..FilterOptions::default()
            };
            for delta in DELTAS {
                g.bench_with_input(BenchmarkId::new(mode_name, delta), &delta, |b, &delta| {
                    let mut i = 0usize;
                    b.iter(|| {
                        let q = &quads[i % QUADS];
                        i = i.wrapping_add(1);
                        filter_footprint(black_box(q), tree, black_box(delta), &o).expect("lookup")
                    });
                });
            }
        }
        g.finish();
    }
}

fn lookup(c: &mut Criterion) {
    let photo = photo(1024, 1024);
    bench_texture(c, "photo", &photo);
    let vector = build_vector_tree(&vector_texture(), 12, None).expect("vector tree");
    bench_texture(c, "vector", &vector);
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(1200))
        .sample_size(10)
}

criterion_group! {
    name = benches;
    config = config();
    targets = lookup
}
criterion_main!(benches);
