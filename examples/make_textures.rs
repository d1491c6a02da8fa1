//! Generate the horizon benchmark textures exactly as
//! `shared/docs/horizon.md` defines them (1024 x 1024, 8-bit, linear data):
//! `checker.png`, `zoneplate.png` (greyscale) and `geomcheck.png` (RGB), plus
//! the small textures of the other example scenes.
//!
//! ```text
//! cargo run --release --example make_textures [OUT_DIR]   # default examples/scenes/textures
//! ```

use std::path::PathBuf;

const N: u32 = 1024;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("examples/scenes/textures"));
    std::fs::create_dir_all(&dir)?;
    // checker: 128 x 128 squares, texel (0, 0) white
    image::GrayImage::from_fn(N, N, |s, t| {
        image::Luma([if ((s >> 7) + (t >> 7)) % 2 == 0 {
            255
        } else {
            0
        }])
    })
    .save(dir.join("checker.png"))?;
    // zoneplate: 0.5 + 0.5 cos(pi r^2 / 1024), r from the texel centre to (512, 512)
    image::GrayImage::from_fn(N, N, |s, t| {
        let dx = f64::from(s) + 0.5 - 512.0;
        let dy = f64::from(t) + 0.5 - 512.0;
        let v = 0.5 + 0.5 * (std::f64::consts::PI * (dx * dx + dy * dy) / 1024.0).cos();
        image::Luma([(255.0 * v).round() as u8])
    })
    .save(dir.join("zoneplate.png"))?;
    // geomcheck: R = s & 255, G = t & 255, B = (s >> 8) + 16 (t >> 8)
    image::RgbImage::from_fn(N, N, |s, t| {
        image::Rgb([
            (s & 255) as u8,
            (t & 255) as u8,
            ((s >> 8) + 16 * (t >> 8)) as u8,
        ])
    })
    .save(dir.join("geomcheck.png"))?;
    // a small colour grid for the sphere/cylinder/mesh scene (sRGB)
    image::RgbImage::from_fn(256, 256, |s, t| {
        let (i, j) = (s / 32, t / 32);
        let base = [(i * 32) as u8, (j * 32) as u8, 160];
        if (i + j) % 2 == 0 {
            image::Rgb(base)
        } else {
            image::Rgb([255, 255, 255])
        }
    })
    .save(dir.join("grid.png"))?;
    println!("wrote textures to {}", dir.display());
    Ok(())
}
