//! Generate the horizon benchmark textures exactly as
//! `shared/docs/horizon.md` defines them (1024 x 1024, 8-bit, linear data):
//! `checker.png`, `zoneplate.png` (greyscale) and `geomcheck.png` (RGB), plus
//! the small textures of the other example scenes (`foliage.usda`'s leaf
//! card, sky and cobblestones among them).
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
    foliage_textures(&dir)?;
    println!("wrote textures to {}", dir.display());
    Ok(())
}

/// The small textures of `foliage.usda`: a leaf-cluster card with a cutout
/// alpha, a lat-long sky for the dome light, and a cobblestone albedo with
/// its tangent-space normal map (OpenGL convention: green is `+t`, up in
/// the texture).
fn foliage_textures(dir: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    use std::f64::consts::{PI, TAU};
    // leaves: 9 pointed ellipses around a stem, alpha 255 inside, 0 outside
    // (sRGB colour; alpha straight)
    const L: u32 = 256;
    let leaves: Vec<(f64, f64, f64, f64)> = (0..9)
        .map(|k| {
            let a = -1.2 + 2.4 * f64::from(k) / 8.0;
            let r = 0.22 + 0.05 * f64::from((k * 7) % 3);
            (
                0.5 + 0.5 * r * a.sin(),
                0.18 + r * a.cos().abs() + 0.12 * f64::from(k % 2),
                a,
                r,
            )
        })
        .collect();
    image::RgbaImage::from_fn(L, L, |x, y| {
        let (u, v) = (
            (f64::from(x) + 0.5) / f64::from(L),
            1.0 - (f64::from(y) + 0.5) / f64::from(L),
        );
        let stem = (u - 0.5).abs() < 0.012 && v < 0.6;
        for (k, &(cx, cy, a, r)) in leaves.iter().enumerate() {
            // leaf frame: along the leaf axis (angle a from +t), across it
            let (du, dv) = (u - cx, v - cy);
            let along = du * a.sin() + dv * a.cos();
            let across = du * a.cos() - dv * a.sin();
            let len = 0.55 * r;
            let t = along / len;
            if t.abs() < 1.0 {
                let half = 0.38 * len * (1.0 - t * t).powf(0.8);
                if across.abs() < half {
                    let vein = across.abs() < 0.008;
                    let shade = 0.75 + 0.25 * (1.0 - across.abs() / half);
                    let g = [
                        (40.0, 120.0, 30.0),
                        (70.0, 150.0, 40.0),
                        (55.0, 105.0, 25.0),
                    ][k % 3];
                    let f = if vein { 1.25 } else { shade };
                    return image::Rgba([
                        (g.0 * f).min(255.0) as u8,
                        (g.1 * f).min(255.0) as u8,
                        (g.2 * f).min(255.0) as u8,
                        255,
                    ]);
                }
            }
        }
        if stem {
            return image::Rgba([70, 60, 30, 255]);
        }
        image::Rgba([60, 110, 40, 0])
    })
    .save(dir.join("leaf.png"))?;
    // sky: a lat-long map (2N x N), OpenEXR orientation: row 0 is the +Y
    // pole; blue above the horizon, hazy at it, a warm sun disk, brown
    // ground below
    const W: u32 = 512;
    let sun = {
        let (lon, lat) = (1.6f64, 0.45f64);
        [lat.cos() * lon.sin(), lat.sin(), lat.cos() * lon.cos()]
    };
    image::RgbImage::from_fn(W, W / 2, |x, y| {
        let lon = PI * (1.0 - 2.0 * (f64::from(x) + 0.5) / f64::from(W));
        let lat = PI * (0.5 - (f64::from(y) + 0.5) / f64::from(W / 2));
        let d = [lat.cos() * lon.sin(), lat.sin(), lat.cos() * lon.cos()];
        let c = if lat >= 0.0 {
            let h = (1.0 - lat / (0.5 * PI)).powi(3);
            let mut c = [0.25 + 0.55 * h, 0.45 + 0.45 * h, 0.85 + 0.12 * h];
            // soft clouds: a few bands in longitude
            let cloud = ((3.0 * lon).sin() * (5.0 * lat + 1.0).sin())
                .max(0.0)
                .powi(4)
                * (1.0 - h * 0.5);
            for v in &mut c {
                *v += 0.3 * cloud;
            }
            let cos_sun = d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2];
            if cos_sun > 0.9985 {
                c = [1.0, 0.97, 0.85];
            }
            c
        } else {
            let g = 0.35 + 0.1 * (-lat / (0.5 * PI));
            [0.45 * g + 0.1, 0.38 * g + 0.08, 0.28 * g + 0.05]
        };
        image::Rgb(c.map(|v| (255.0 * v.clamp(0.0, 1.0)).round() as u8))
    })
    .save(dir.join("sky.png"))?;
    // cobblestones: a tileable Voronoi pattern of 8 x 8 jittered cells,
    // each a rounded stone; height h(s, t) in [0, 1] rises from 0 in the
    // mortar to 1 a little inside each cell's border
    const S: u32 = 256;
    let cell = |i: i64, j: i64| {
        let (i, j) = (i.rem_euclid(8), j.rem_euclid(8));
        let mut z = ((i * 73_856_093) ^ (j * 19_349_663)) as u64 ^ 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((x ^ (x >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        (0.2 + 0.6 * next(), 0.2 + 0.6 * next(), next())
    };
    // (height, a per-stone tint in [0, 1])
    let stone_at = |s: f64, t: f64| {
        let (gs, gt) = (8.0 * s, 8.0 * t);
        let (ci, cj) = (gs.floor() as i64, gt.floor() as i64);
        let (mut d1, mut d2, mut tint) = (f64::INFINITY, f64::INFINITY, 0.0);
        for dj in -1..=1 {
            for di in -1..=1 {
                let (ox, oy, k) = cell(ci + di, cj + dj);
                let (px, py) = ((ci + di) as f64 + ox, (cj + dj) as f64 + oy);
                let d = ((gs - px).powi(2) + (gt - py).powi(2)).sqrt();
                if d < d1 {
                    d2 = d1;
                    d1 = d;
                    tint = k;
                } else if d < d2 {
                    d2 = d;
                }
            }
        }
        let edge = 0.5 * (d2 - d1);
        let h = (edge / 0.12).min(1.0);
        ((h * (2.0 - h)).sqrt() * (1.0 - 0.25 * d1 * d1), tint)
    };
    let height = |s: f64, t: f64| stone_at(s, t).0;
    let texel = |x: u32, y: u32| {
        (
            (f64::from(x) + 0.5) / f64::from(S),
            1.0 - (f64::from(y) + 0.5) / f64::from(S),
        )
    };
    image::RgbImage::from_fn(S, S, |x, y| {
        let (s, t) = texel(x, y);
        let (h, tint) = stone_at(s, t);
        let base = if h > 0.05 {
            [0.52 + 0.18 * tint, 0.48 + 0.12 * tint, 0.42 + 0.06 * tint]
        } else {
            [0.22, 0.2, 0.16]
        };
        let f = 0.75 + 0.25 * h;
        image::Rgb(base.map(|v| (255.0 * (v * f)).round() as u8))
    })
    .save(dir.join("stones.png"))?;
    // normal = normalize(-dh/ds, -dh/dt, 1 / depth), central differences in
    // texel steps; encoded (n + 1) / 2 (raw, not sRGB)
    let depth = 0.035;
    image::RgbImage::from_fn(S, S, |x, y| {
        let (s, t) = texel(x, y);
        let e = 1.0 / f64::from(S);
        let ds = (height(s + e, t) - height(s - e, t)) / (2.0 * e);
        let dt = (height(s, t + e) - height(s, t - e)) / (2.0 * e);
        let n = [-ds * depth, -dt * depth, 1.0];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        image::Rgb(n.map(|v| (255.0 * (0.5 + 0.5 * v / len)).round() as u8))
    })
    .save(dir.join("stones_normal.png"))?;
    let _ = TAU;
    Ok(())
}
