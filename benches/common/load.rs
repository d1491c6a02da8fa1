//! The texture cache's load test, shared by `tests/cache.rs` (small) and
//! `benches/cache_load.rs` (full): many generated RGB textures packed to
//! `.ftree` files, lookups from several threads through one capped
//! [`TextureCache`], every result compared bit for bit with an uncapped
//! single-threaded run.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use fragtex::load::LoadOptions;
use fragtex::packed::{self, Encoding};
use fragtex::texture::cache::{CacheOptions, CacheStats, TextureCache};
use fragtex::yardstick::reference::SplitMix;
use fragtex::{FilterOptions, Quad, Texels, build_texture, filter_footprint};

/// What to run.
#[derive(Clone, Debug)]
pub struct Load {
    pub textures: usize,
    /// Side of each (square) texture, texels.
    pub size: u32,
    pub cap_bytes: u64,
    pub threads: usize,
    pub lookups: usize,
    pub dir: PathBuf,
}

/// What it gave.
#[derive(Clone, Debug)]
pub struct Report {
    pub mismatches: usize,
    pub stats: CacheStats,
    /// Resident texture bytes after a final trim.
    pub resident_after_trim: u64,
    pub generate_s: f64,
    pub reference_s: f64,
    pub capped_s: f64,
    /// Bytes of all the texture files.
    pub file_bytes: u64,
}

/// 8-bit RGB code of texel `(x, y)` of texture `seed`: a zone plate of its
/// own frequency plus hashed noise per channel (detail at every scale).
fn code(seed: u64, x: u32, y: u32, n: u32, c: u32) -> u8 {
    let half = f64::from(n) / 2.0;
    let (dx, dy) = (f64::from(x) + 0.5 - half, f64::from(y) + 0.5 - half);
    let k = 0.5 + (seed % 7) as f64 / 4.0;
    let plate = 0.5 + 0.35 * (k * std::f64::consts::PI * (dx * dx + dy * dy) / f64::from(n)).cos();
    let mut z = (u64::from(y) << 32 | u64::from(x))
        ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ u64::from(c).wrapping_mul(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    let noise = (z >> 11) as f64 / (1u64 << 53) as f64 * 0.3 - 0.15;
    ((plate + noise).clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Texture `i`'s file.
pub fn texture_path(dir: &Path, i: usize, size: u32) -> PathBuf {
    dir.join(format!("load-{size}-{i}.ftree"))
}

/// Write the textures that are not there yet; their total bytes.
pub fn generate(load: &Load) -> u64 {
    std::fs::create_dir_all(&load.dir).expect("load test directory");
    let n = load.size;
    let mut total = 0;
    for i in 0..load.textures {
        let path = texture_path(&load.dir, i, n);
        if !path.exists() {
            let codes: Vec<u8> = (0..n)
                .flat_map(|y| (0..n).flat_map(move |x| (0..3).map(move |c| (x, y, c))))
                .map(|(x, y, c)| code(i as u64, x, y, n, c))
                .collect();
            let texels = Texels::from_u8(
                &codes,
                n,
                n,
                3,
                3 * n as usize,
                fragtex::ColourSpace::Linear,
            )
            .expect("texels");
            let t = build_texture(&texels, None).expect("texture");
            packed::save(&t, Encoding::Linear, &path).expect("save");
        }
        total += std::fs::metadata(&path).map_or(0, |m| m.len());
    }
    total
}

/// Lookup `j`: which texture, which footprint. Half come from the horizon
/// scene's pixel quads, half are random anisotropic parallelograms (axes
/// 2^-11 to 2^-3 of the tile, aspect up to 16, any angle, anywhere in the
/// tile).
pub fn work(load: &Load, horizon: &[Quad]) -> Vec<(usize, Quad)> {
    let mut rng = SplitMix(0x10AD);
    (0..load.lookups)
        .map(|j| {
            let t = (rng.next_u64() % load.textures as u64) as usize;
            let q = if j % 2 == 0 {
                horizon[(rng.next_u64() % horizon.len() as u64) as usize]
            } else {
                let c = [rng.next_f64(), rng.next_f64()];
                let major = (-11.0 + 8.0 * rng.next_f64()).exp2();
                let minor = major / (1.0 + 15.0 * rng.next_f64());
                let a = std::f64::consts::PI * rng.next_f64();
                let (u, v) = ([a.cos(), a.sin()], [-a.sin(), a.cos()]);
                let p = |s: f64, r: f64| {
                    [
                        c[0] + s * major * u[0] + r * minor * v[0],
                        c[1] + s * major * u[1] + r * minor * v[1],
                    ]
                };
                [p(-0.5, -0.5), p(0.5, -0.5), p(0.5, 0.5), p(-0.5, 0.5)]
            };
            (t, q)
        })
        .collect()
}

fn bits(c: [f32; 4]) -> [u32; 4] {
    c.map(f32::to_bits)
}

/// Generate, run the reference and the capped run, compare.
pub fn run(load: &Load, horizon: &[Quad]) -> Report {
    let t0 = Instant::now();
    let file_bytes = generate(load);
    let generate_s = t0.elapsed().as_secs_f64();
    let items = work(load, horizon);
    let o = FilterOptions::default();
    let delta = 0.05;

    // reference: one thread, no cache, texture by texture
    let t0 = Instant::now();
    let mut want = vec![[0u32; 4]; items.len()];
    for t in 0..load.textures {
        let tex = packed::open(&texture_path(&load.dir, t, load.size)).expect("open");
        for (j, (ti, q)) in items.iter().enumerate() {
            if *ti == t {
                want[j] = bits(filter_footprint(q, &tex, delta, &o).expect("lookup").colour);
            }
        }
    }
    let reference_s = t0.elapsed().as_secs_f64();

    // capped: every thread asks the cache for each lookup's texture by name
    let cache = TextureCache::new(CacheOptions {
        max_bytes: load.cap_bytes,
        ..CacheOptions::default()
    })
    .expect("cache");
    let (items, want) = (Arc::new(items), Arc::new(want));
    let t0 = Instant::now();
    let handles: Vec<_> = (0..load.threads)
        .map(|k| {
            let (items, want, cache, load) =
                (items.clone(), want.clone(), cache.clone(), load.clone());
            std::thread::spawn(move || {
                let opts = LoadOptions::default();
                let mut bad = 0;
                for j in (k..items.len()).step_by(load.threads) {
                    let (t, q) = &items[j];
                    let path = texture_path(&load.dir, *t, load.size);
                    let tex = cache.get(&path, &opts).expect("cached texture");
                    let got = filter_footprint(q, &tex, delta, &o).expect("lookup");
                    bad += usize::from(bits(got.colour) != want[j]);
                }
                bad
            })
        })
        .collect();
    let mismatches = handles
        .into_iter()
        .map(|h| h.join().expect("no thread panics"))
        .sum();
    let capped_s = t0.elapsed().as_secs_f64();
    let resident_after_trim = cache.trim();
    Report {
        mismatches,
        stats: cache.stats(),
        resident_after_trim,
        generate_s,
        reference_s,
        capped_s,
        file_bytes,
    }
}
