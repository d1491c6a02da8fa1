//! A large procedural raster texture for the memory demonstration of
//! `docs/benchmarks.md`: an 8-bit grey zone plate (reaching the texel Nyquist
//! limit at the edge, like the horizon scene's) plus hashed noise, so that
//! almost no 2 x 2 block is uniform and the tree is dense (about 4/3 N^2
//! nodes).
//!
//! ```text
//! cargo run --release --example big_texture -- SIZE OUT.png     # the image
//! cargo run --release --example big_texture -- SIZE OUT.ftree   # its tree, packed
//! ```
//!
//! The `.ftree` route builds the tree straight from the texel function
//! (`raster::build_tree_from_fn`, linear `code / 255` like `fragtex pack
//! --raw` of the PNG), so the texels are never held in memory, then its
//! prefix tables; the result is byte-identical to `fragtex pack --raw
//! OUT.png -o OUT.ftree`.

use std::path::PathBuf;

/// Texel `(x, y)` of the `n x n` texture, as an 8-bit code.
fn code(x: u32, y: u32, n: u32) -> u8 {
    let c = f64::from(n) / 2.0;
    let (dx, dy) = (f64::from(x) + 0.5 - c, f64::from(y) + 0.5 - c);
    let plate = 0.5 + 0.4 * (std::f64::consts::PI * (dx * dx + dy * dy) / f64::from(n)).cos();
    // splitmix64 of the texel index: uniform noise in [-0.1, 0.1)
    let mut z = (u64::from(y) << 32 | u64::from(x)).wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    let noise = (z >> 11) as f64 / (1u64 << 53) as f64 * 0.2 - 0.1;
    ((plate + noise).clamp(0.0, 1.0) * 255.0).round() as u8
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [size, out] = args.as_slice() else {
        return Err("usage: big_texture SIZE OUT.{png,ftree}".into());
    };
    let n: u32 = size.parse()?;
    let out = PathBuf::from(out);
    let t0 = std::time::Instant::now();
    if fragtex::packed::is_packed_path(&out) {
        let tree = fragtex::texture::raster::build_tree_from_fn(
            n,
            n,
            1,
            |x, y| [f32::from(code(x, y, n)) / 255.0, 0.0, 0.0, 0.0],
            None,
        )?;
        let texture = fragtex::Texture::new(tree)
            .with_prefix_tables(fragtex::texture::prefix_tables::DEFAULT_PREFIX_BYTES);
        fragtex::packed::save(&texture, fragtex::packed::Encoding::Linear, &out)?;
        eprintln!(
            "{n} x {n}: {} layout, {} bytes (tree and tables) in {:.1} s -> {}",
            if texture.tree().is_dense() {
                "dense"
            } else {
                "record"
            },
            texture.bytes(),
            t0.elapsed().as_secs_f64(),
            out.display()
        );
    } else {
        let img = image::GrayImage::from_fn(n, n, |x, y| image::Luma([code(x, y, n)]));
        img.save(&out)?;
        eprintln!(
            "{n} x {n} PNG in {:.1} s -> {}",
            t0.elapsed().as_secs_f64(),
            out.display()
        );
    }
    Ok(())
}
