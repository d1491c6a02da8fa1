//! Memory of the texture representations the study compares: pure size
//! arithmetic over a tree and the texture's dimensions.

use fragtex::Texture;

/// Bytes of one texture in each representation.
#[derive(Clone, Debug, PartialEq)]
pub struct Footprint {
    pub texture: String,
    /// `W x H` texels (for a vector texture: `2^depth` on a side, the
    /// raster it resolves).
    pub width: u64,
    pub height: u64,
    pub channels: u64,
    /// The fragtex texture: tree nodes plus prefix tables
    /// ([`Texture::bytes`]).
    pub tree: u64,
    /// The image as stored: 8 bits per channel.
    pub raw8: u64,
    /// A MIP pyramid of 8-bit texels (every level, down to 1 x 1), as
    /// OpenImageIO's `.tx` holds it uncompressed.
    pub mip8: u64,
    /// The same pyramid in float RGBA (16 bytes a texel), as this crate's
    /// [`fragtex::yardstick::mip::Mip`] baseline holds it.
    pub mip_f32: u64,
    /// A summed-area table: `(W+1) x (H+1)` sums of 8 bytes per channel
    /// (u64: u32 overflows past 4096^2 texels of 8-bit data).
    pub sat: u64,
}

/// Texels over all MIP levels of a `w x h` image (each level halves, at
/// least 1, down to 1 x 1), as [`fragtex::yardstick::mip::Mip::from_tree`] builds them.
pub fn mip_texels(w: u64, h: u64) -> u64 {
    let (mut w, mut h, mut n) = (w.max(1), h.max(1), 0);
    loop {
        n += w * h;
        if w == 1 && h == 1 {
            return n;
        }
        w = (w / 2).max(1);
        h = (h / 2).max(1);
    }
}

/// The footprint of `tree`, a `w x h` texture of `channels` channels.
pub fn footprint(texture: &str, tree: &Texture, w: u64, h: u64, channels: u64) -> Footprint {
    let m = mip_texels(w, h);
    Footprint {
        texture: texture.to_string(),
        width: w,
        height: h,
        channels,
        tree: tree.bytes() as u64,
        raw8: w * h * channels,
        mip8: m * channels,
        mip_f32: m * 16,
        sat: (w + 1) * (h + 1) * channels * 8,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pyramid_is_four_thirds() {
        assert_eq!(mip_texels(1, 1), 1);
        assert_eq!(mip_texels(4, 4), 16 + 4 + 1);
        assert_eq!(mip_texels(4, 1), 4 + 2 + 1);
        let n = mip_texels(1024, 1024) as f64;
        assert!((n / (1024.0 * 1024.0) - 4.0 / 3.0).abs() < 1e-5);
    }
}
