//! Every scene under `examples/scenes/` renders as meant from a fresh clone:
//! its textures are shipped and read (no fallback colour), or, for the
//! textures too large to ship, the render stops with the command that makes
//! them. The shipped horizon textures are exactly `shared/docs/horizon.md`'s.

use std::path::{Path, PathBuf};

use fragtex_render::{RenderOptions, render};

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes")
}

fn scenes() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "usda"))
        .collect();
    v.sort();
    v
}

/// The texture a scene needs that is made on demand (`fragtex:makeWith`),
/// if any.
fn made_on_demand(p: &Path) -> Option<&'static str> {
    match p.file_name()?.to_str()? {
        "horizon_big_png.usda" => Some("big.png"),
        "horizon_big_ftree.usda" | "horizon_big_terrain.usda" => Some("big.ftree"),
        _ => None,
    }
}

#[test]
fn every_example_scene_renders_with_its_textures() {
    let all = scenes();
    assert!(all.len() >= 8, "{all:?}");
    for path in all {
        let name = path.display();
        let scene =
            fragtex_render::scene::usd::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let opts = RenderOptions {
            width: 32,
            height: 24,
            ..RenderOptions::default()
        };
        let missing =
            made_on_demand(&path).is_some_and(|f| !scenes_dir().join("textures").join(f).exists());
        match (render(&scene, &opts, None), missing) {
            (Ok((img, stats)), false) => {
                let unread: Vec<_> = stats
                    .warnings
                    .iter()
                    .filter(|w| w.contains("can't be read"))
                    .collect();
                assert!(unread.is_empty(), "{name}: {unread:?}");
                assert_eq!((img.width, img.height), (32, 24));
                assert!(img.pixels.iter().flatten().all(|v| v.is_finite()), "{name}");
            }
            (Err(e), true) => assert!(
                e.contains("make it with: cargo run --release --example big_texture"),
                "{name}: {e}"
            ),
            (Ok(_), true) => panic!("{name}: rendered without its texture"),
            (Err(e), false) => panic!("{name}: {e}"),
        }
    }
}

fn grey_png(name: &str) -> image::GrayImage {
    image::open(scenes_dir().join("textures").join(name))
        .unwrap()
        .into_luma8()
}

#[test]
fn shipped_horizon_textures_follow_horizon_md() {
    let checker = grey_png("checker.png");
    let zone = grey_png("zoneplate.png");
    assert_eq!(checker.dimensions(), (1024, 1024));
    assert_eq!(zone.dimensions(), (1024, 1024));
    for t in 0..1024u32 {
        for s in 0..1024u32 {
            let want = if ((s >> 7) + (t >> 7)) % 2 == 0 {
                255
            } else {
                0
            };
            assert_eq!(checker.get_pixel(s, t).0[0], want, "checker ({s}, {t})");
            let dx = f64::from(s) + 0.5 - 512.0;
            let dy = f64::from(t) + 0.5 - 512.0;
            let v = 0.5 + 0.5 * (std::f64::consts::PI * (dx * dx + dy * dy) / 1024.0).cos();
            assert_eq!(
                zone.get_pixel(s, t).0[0],
                (255.0 * v).round() as u8,
                "zoneplate ({s}, {t})"
            );
        }
    }
}
