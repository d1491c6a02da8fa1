//! The bounded texture cache (`fragtex::texture::cache`). Its own test
//! binary: the cache counts the process's file-backed resident pages, so
//! no other test may map files meanwhile; the tests run one after another
//! inside one `#[test]`.

mod common;

#[path = "../benches/common/load.rs"]
mod load;

use std::path::PathBuf;
use std::sync::Arc;

use fragtex::load::LoadOptions;
use fragtex::texture::cache::{CacheOptions, MIN_MAX_BYTES, TextureCache};
use fragtex::{FilterOptions, filter_footprint};

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("fragtex-cache-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cache(max_bytes: u64) -> TextureCache {
    TextureCache::new(CacheOptions {
        max_bytes,
        ..CacheOptions::default()
    })
    .unwrap()
}

/// A cap below the minimum is an error that states the minimum.
fn too_small_a_cap_is_an_error() {
    let e = TextureCache::new(CacheOptions {
        max_bytes: MIN_MAX_BYTES - 1,
        ..CacheOptions::default()
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("minimum 4 MiB"), "{e}");
    let c = cache(MIN_MAX_BYTES);
    assert!(c.set_max_bytes(1000).is_err());
    assert_eq!(c.max_bytes(), MIN_MAX_BYTES);
}

/// One load per file, shared after; a rewritten file is loaded again; an
/// image file is built once and spilled to a mapped file; errors are not
/// cached.
fn files_load_once_and_reload_when_rewritten() {
    let d = dir();
    let png = d.join("a.png");
    image::GrayImage::from_fn(40, 30, |x, y| image::Luma([(x * 6 + y) as u8]))
        .save(&png)
        .unwrap();
    let c = cache(64 << 20);
    let o = LoadOptions::default();
    let a = c.get(&png, &o).unwrap();
    let b = c.get(&png, &o).unwrap();
    assert!(Arc::ptr_eq(&a, &b));
    assert!(
        a.tree().is_mapped(),
        "built textures are spilled and mapped"
    );
    let s = c.stats();
    assert_eq!((s.hits, s.misses, s.textures, s.pinned), (1, 1, 1, 0));
    // the same lookup as on the texture built in memory
    let mem = fragtex::load::load_texture(&png, &o, None).unwrap();
    let q = common::parallelogram([0.4, 0.6], [0.05, 0.01], [0.0, 0.03]);
    let f = |t: &fragtex::Texture| {
        filter_footprint(&q, t, 0.05, &FilterOptions::default())
            .unwrap()
            .colour
    };
    assert_eq!(f(&a), f(&mem));
    // rewritten (another size: the length changes)
    std::thread::sleep(std::time::Duration::from_millis(10));
    image::GrayImage::from_fn(20, 30, |_, _| image::Luma([7]))
        .save(&png)
        .unwrap();
    let r = c.get(&png, &o).unwrap();
    assert_eq!(r.tree().width(), 20);
    assert_eq!(a.tree().width(), 40, "textures handed out stay valid");
    c.invalidate(&png);
    let again = c.get(&png, &o).unwrap();
    assert!(!Arc::ptr_eq(&r, &again));
    assert_eq!(c.stats().misses, 3);
    // a missing file is an error, every time
    let missing = d.join("missing.png");
    assert!(c.get(&missing, &o).is_err());
    assert!(c.get(&missing, &o).is_err());
}

/// The process's open-thread setting: 1 unless set, 0 kept as "all
/// cores", capped at 64; a `.ftree` file the cache loads on 4 threads is
/// the texture the file holds, and a damaged one fails as on 1 thread.
fn open_threads_apply_to_cache_loads() {
    use fragtex::packed;
    assert_eq!(packed::open_threads(), 1, "the library's default");
    assert_eq!(packed::open_thread_count(), 1);
    packed::set_open_threads(0);
    assert_eq!(packed::open_threads(), 0);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    assert_eq!(packed::open_thread_count(), cores.min(64));
    packed::set_open_threads(1000);
    assert_eq!(packed::open_threads(), packed::MAX_OPEN_THREADS);
    assert_eq!(packed::open_thread_count(), 64);
    let d = dir();
    let texture = common::grey(700, 500, |x, y| ((x * 7 + y * 13) % 101) as f32 / 100.0);
    assert!(texture.tree().is_dense() && texture.prefix_tables().is_some());
    let (good, bad) = (d.join("threads.ftree"), d.join("threads-bad.ftree"));
    packed::save(&texture, packed::Encoding::Linear, &good).unwrap();
    let mut bytes = std::fs::read(&good).unwrap();
    let n = bytes.len();
    bytes[n / 3] ^= 0x20;
    bytes[n - 9] ^= 0x20;
    std::fs::write(&bad, &bytes).unwrap();
    let mut errors = Vec::new();
    for threads in [4, 1] {
        packed::set_open_threads(threads);
        let c = cache(64 << 20);
        let t = c.get(&good, &LoadOptions::default()).unwrap();
        assert!(t.tree().is_mapped());
        let q = common::parallelogram([0.3, 0.7], [0.2, 0.03], [0.01, 0.1]);
        let f = |t: &fragtex::Texture| filter_footprint(&q, t, 0.05, &FilterOptions::default());
        assert_eq!(f(&t).unwrap(), f(&texture).unwrap(), "{threads} threads");
        errors.push(
            c.get(&bad, &LoadOptions::default())
                .unwrap_err()
                .to_string(),
        );
    }
    assert_eq!(errors[0], errors[1]);
    assert!(errors[0].contains("checksum mismatch"), "{}", errors[0]);
    assert_eq!(packed::open_threads(), 1);
}

/// The small load test: 8 threads, 12 RGB textures of 256^2 (19 MB of
/// files) under a 4 MiB cap. Every result equals the uncapped
/// single-threaded one, the cache evicts, and trimming brings the resident
/// texture bytes back under the cap.
fn eight_threads_under_a_small_cap_match_the_uncapped_run() {
    let (horizon, _) = common::horizon_quads(8);
    let l = load::Load {
        textures: 48,
        size: 256,
        cap_bytes: 2 * MIN_MAX_BYTES,
        threads: 8,
        lookups: 24_000,
        dir: dir(),
    };
    let r = load::run(&l, &horizon);
    assert_eq!(r.mismatches, 0, "{r:?}");
    assert!(r.file_bytes > 4 * l.cap_bytes, "{r:?}");
    assert!(r.stats.evictions > 0, "{r:?}");
    assert_eq!(r.stats.textures, 48, "{r:?}");
    assert_eq!(r.stats.misses, 48, "{r:?}");
    assert!(r.resident_after_trim <= l.cap_bytes, "{r:?}");
    // sampled by the trims: within the cap plus what lookups fault in
    // between two trims, far below the 19 MB the files hold
    assert!(r.stats.peak_resident_bytes <= 2 * l.cap_bytes, "{r:?}");
    eprintln!("{r:?}");
}

#[test]
fn texture_cache() {
    too_small_a_cap_is_an_error();
    open_threads_apply_to_cache_loads();
    files_load_once_and_reload_when_rewritten();
    eight_threads_under_a_small_cap_match_the_uncapped_run();
    let _ = std::fs::remove_dir_all(dir());
}
