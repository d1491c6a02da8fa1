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

mod common;

use common::{Class, DELTAS, photo, vector_texture};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use fragtex::texture::vector::build_vector_tree;
use fragtex::{FilterOptions, Mode, Texture, filter_footprint};

const MODES: [(Mode, &str); 3] = [
    (Mode::Adaptive, "adaptive"),
    (Mode::Descent, "descent"),
    (Mode::Strips, "strips"),
];
/// Quads per class, cycled through.
const QUADS: usize = 64;

fn bench_texture(c: &mut Criterion, name: &str, tree: &Texture) {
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
    let vector = Texture::new(build_vector_tree(&vector_texture(), 12, None).expect("vector tree"));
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
