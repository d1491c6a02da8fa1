//! Colour encodings: sRGB decoding and alpha premultiplication.
//!
//! All averaging in fragtex happens on linear-light values with premultiplied
//! alpha, the only representation in which an area-weighted mean of colours is
//! the colour a box filter would see. Inputs are converted once, when a tree is
//! built.

/// How stored code values relate to light.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ColourSpace {
    /// Code values are sRGB-encoded (the usual 8-bit image): decode to linear.
    #[default]
    Srgb,
    /// Code values are already linear, or are data (normal maps, masks): take
    /// them as they are (`code / max`).
    Linear,
}

/// sRGB transfer function, encoded value in `[0, 1]` to linear light.
#[inline]
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light to sRGB-encoded value in `[0, 1]` (for writing images).
#[inline]
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.0031308 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Convert one pixel of `channels` straight-alpha values, each already scaled
/// to `[0, 1]` (or any float for linear HDR data), into linear premultiplied.
/// Alpha (the last channel of 2- and 4-channel pixels) is never decoded.
#[inline]
pub fn to_linear_premultiplied(px: &mut [f32], space: ColourSpace) {
    let n = px.len();
    let has_alpha = n == 2 || n == 4;
    let colour = if has_alpha { n - 1 } else { n };
    if space == ColourSpace::Srgb {
        for v in &mut px[..colour] {
            *v = srgb_to_linear(*v);
        }
    }
    if has_alpha {
        let a = px[n - 1];
        for v in &mut px[..colour] {
            *v *= a;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trip_and_known_values() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        // mid-grey code 128/255 is about 21.6% linear light
        assert!((srgb_to_linear(128.0 / 255.0) - 0.2158605).abs() < 1e-5);
        for i in 0..=255 {
            let v = i as f32 / 255.0;
            assert!((linear_to_srgb(srgb_to_linear(v)) - v).abs() < 1e-5);
        }
    }

    #[test]
    fn premultiplies_but_never_decodes_alpha() {
        let mut px = [1.0, 0.5];
        to_linear_premultiplied(&mut px, ColourSpace::Srgb);
        assert_eq!(px, [0.5, 0.5]);
        let mut px = [0.5, 0.5, 0.5];
        to_linear_premultiplied(&mut px, ColourSpace::Linear);
        assert_eq!(px, [0.5, 0.5, 0.5]);
    }
}
