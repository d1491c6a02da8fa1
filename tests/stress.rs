//! Concurrency: 8 threads x 10^6 random lookups on one shared tree, in
//! memory and packed (memory-mapped), give exactly the single-threaded
//! results, bit for bit.

mod common;

use std::sync::Arc;

use fragtex::packed::{self, Encoding};
use fragtex::yardstick::reference::SplitMix;
use fragtex::{FilterOptions, Quad, Texture, Wrap, filter_footprint};

const THREADS: usize = 8;
const LOOKUPS: usize = 1_000_000;
/// Distinct quads; each thread walks all of them from its own start and
/// stride, so threads hit the same squares at different times.
const QUADS: usize = 1 << 14;

/// Small footprints (1/32 of a texel to one texel of the 64^2
/// texture, some across texel and tile edges) anywhere in a few tiles,
/// with every wrap mode.
fn quads() -> Vec<(Quad, FilterOptions)> {
    let wraps = [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror, Wrap::Black];
    let mut rng = SplitMix(2024);
    (0..QUADS)
        .map(|i| {
            let c = [rng.next_f64() * 3.0 - 1.0, rng.next_f64() * 3.0 - 1.0];
            let size = (rng.next_f64() * 5.0 - 11.0).exp2();
            let e1 = [size, size * (rng.next_f64() - 0.5)];
            let e2 = [size * (rng.next_f64() - 0.5), size * (0.5 + rng.next_f64())];
            let q = common::parallelogram(c, e1, e2);
            let o = FilterOptions {
                wrap: [wraps[i % 4], wraps[(i / 4) % 4]],
                ..FilterOptions::default()
            };
            (q, o)
        })
        .collect()
}

fn bits(tree: &Texture, q: &Quad, o: &FilterOptions) -> [u32; 4] {
    filter_footprint(q, tree, 0.05, o)
        .expect("finite quad")
        .colour
        .map(f32::to_bits)
}

fn hammer(tree: Arc<Texture>, work: Arc<Vec<(Quad, FilterOptions)>>, want: Arc<Vec<[u32; 4]>>) {
    let handles: Vec<_> = (0..THREADS)
        .map(|t| {
            let (tree, work, want) = (tree.clone(), work.clone(), want.clone());
            std::thread::spawn(move || {
                // an odd stride visits every quad, in a thread-specific order
                let stride = 2 * t + 1;
                let mut i = t * 977;
                let mut mismatches = 0usize;
                for _ in 0..LOOKUPS {
                    i = (i + stride) % QUADS;
                    let (q, o) = &work[i];
                    mismatches += usize::from(bits(&tree, q, o) != want[i]);
                }
                mismatches
            })
        })
        .collect();
    let bad: Vec<usize> = handles
        .into_iter()
        .map(|h| h.join().expect("no panic"))
        .collect();
    assert!(
        bad.iter().all(|&b| b == 0),
        "mismatches per thread: {bad:?}"
    );
}

#[test]
fn eight_threads_match_single_threaded_results() {
    let tree = common::photo(64, 64);
    let work = quads();
    let want: Vec<[u32; 4]> = work.iter().map(|(q, o)| bits(&tree, q, o)).collect();
    let (work, want) = (Arc::new(work), Arc::new(want));

    hammer(Arc::new(tree.clone()), work.clone(), want.clone());

    let path = std::env::temp_dir().join(format!("fragtex-stress-{}.ftree", std::process::id()));
    packed::save(&tree, Encoding::Linear, &path).unwrap();
    let mapped = packed::open(&path).unwrap();
    assert!(mapped.tree().is_mapped());
    hammer(Arc::new(mapped), work, want);
    std::fs::remove_file(&path).unwrap();
}
