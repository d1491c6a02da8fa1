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
    files_load_once_and_reload_when_rewritten();
    eight_threads_under_a_small_cap_match_the_uncapped_run();
    let _ = std::fs::remove_dir_all(dir());
}
