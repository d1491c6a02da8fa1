//! Renders load their textures through the process's bounded texture
//! cache: a second render of a scene reuses them, and a cap that forces
//! eviction changes no pixel. Its own test binary: the cache's cap and
//! resident count are the process's.

use std::path::Path;

use fragtex::texture::cache::{MIN_MAX_BYTES, TextureCache};
use fragtex_render::{RenderOptions, render};

#[test]
fn renders_are_bit_identical_with_and_without_eviction() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes/horizon_zoneplate.usda");
    let scene = fragtex_render::scene::usd::load(&path).unwrap();
    let opts = RenderOptions {
        width: 256,
        height: 192,
        ..RenderOptions::default()
    };
    let cache = TextureCache::global();
    let (a, _) = render(&scene, &opts, None).unwrap();
    let first = cache.stats();
    assert_eq!((first.misses, first.textures), (1, 1), "{first:?}");
    // the zone plate's tree and tables are about 8.6 MB: past a 4 MiB cap
    cache.set_max_bytes(MIN_MAX_BYTES).unwrap();
    let (b, _) = render(&scene, &opts, None).unwrap();
    let second = cache.stats();
    assert_eq!(second.misses, 1, "loaded once: {second:?}");
    assert!(second.hits > first.hits, "{second:?}");
    assert!(second.evictions > first.evictions, "{second:?}");
    assert!(cache.trim() <= MIN_MAX_BYTES);
    let bits = |v: &[[f32; 4]]| v.iter().map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    assert!(
        bits(&a.pixels) == bits(&b.pixels),
        "eviction changed pixels"
    );
}
