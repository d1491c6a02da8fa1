//! TIFF input through the `tiff` crate, including OpenImageIO `maketx`
//! `.tx` textures: tiled, one IFD per MIP level, deflate/LZW/JPEG
//! compressed, 8/16/32-bit integer, half or float samples.
//!
//! Only the first IFD is read: in a `.tx` file it is the full-resolution
//! level, which is the texture (fragtex's tree holds every coarser level
//! already, exactly); the smaller MIP levels are never decoded.
//!
//! Values are returned as OpenImageIO's TextureSystem returns them: integer
//! codes over their maximum (`code / 255`, `code / 65535`), floats as stored,
//! with [`ColourSpace::Srgb`] decoding integer colour channels from sRGB when
//! asked. Alpha follows the file's `ExtraSamples`: associated (what `maketx`
//! writes, 1) and unspecified (0) samples are taken as stored, already
//! premultiplied; unassociated alpha (2) is premultiplied here, as
//! OpenImageIO's reader does, so no texel is ever premultiplied twice.

use std::io::{Read, Seek};
use std::path::Path;

use tiff::ColorType;
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;

use crate::error::{Error, Result};
use crate::texture::colour::{ColourSpace, srgb_to_linear};
use crate::texture::raster::Texels;
use crate::texture::tree::MAX_GRID_SIDE;

/// TIFF private tag 33303 (Pixar) where `maketx` stores the wrap modes,
/// e.g. `"black,black"` or `"periodic,clamp"`.
const TAG_WRAP_MODES: u16 = 33303;

/// Largest decoded first level accepted (bytes of samples as stored): an
/// 16K x 16K RGBA float level. The `tiff` crate's default (256 MiB) refuses
/// an 8K RGBA float texture.
const MAX_DECODED_BYTES: usize = 1 << 32;

/// What the first IFD of a TIFF file holds besides its texels.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TiffMeta {
    /// The `wrapmodes` string `maketx` writes (tag 33303), if present.
    pub wrap_modes: Option<String>,
    /// IFDs in the file (the MIP levels of a `.tx`; 1 for a plain TIFF).
    pub levels: u32,
    /// Tile size `(width, height)` of a tiled file, `None` for strips.
    pub tile: Option<(u32, u32)>,
    /// Bits per sample and whether they are floating point.
    pub bits: u8,
    pub float: bool,
}

/// Whether `bytes` start with a TIFF or BigTIFF signature (either byte order).
pub fn is_tiff(bytes: &[u8]) -> bool {
    matches!(
        bytes.get(..4),
        Some([b'I', b'I', 42, 0] | [b'M', b'M', 0, 42] | [b'I', b'I', 43, 0] | [b'M', b'M', 0, 43])
    )
}

/// Size `(width, height)` of a TIFF's first image from its header alone
/// (lets a caller refuse huge images before decoding allocates for them);
/// `None` if the header does not parse.
pub fn tiff_dimensions(bytes: &[u8]) -> Option<(u32, u32)> {
    Decoder::new(std::io::Cursor::new(bytes))
        .ok()?
        .dimensions()
        .ok()
}

fn decode_err(path: &Path, reason: impl std::fmt::Display) -> Error {
    Error::Decode {
        path: path.to_owned(),
        reason: reason.to_string(),
    }
}

/// How one sample type maps to `[0, 1]` (integers) or stays as stored (floats).
enum Samples {
    U8(Vec<u8>),
    U16(Vec<u16>),
    U32(Vec<u32>),
    I8(Vec<i8>),
    I16(Vec<i16>),
    F32(Vec<f32>),
    F64(Vec<f64>),
}

impl Samples {
    fn len(&self) -> usize {
        match self {
            Samples::U8(v) => v.len(),
            Samples::U16(v) => v.len(),
            Samples::U32(v) => v.len(),
            Samples::I8(v) => v.len(),
            Samples::I16(v) => v.len(),
            Samples::F32(v) => v.len(),
            Samples::F64(v) => v.len(),
        }
    }

    fn is_float(&self) -> bool {
        matches!(self, Samples::F32(_) | Samples::F64(_))
    }

    /// Sample `i` as OpenImageIO returns it: unsigned codes / max, signed
    /// codes / max clamped to -1, floats as stored.
    #[inline]
    fn get(&self, i: usize) -> f32 {
        match self {
            Samples::U8(v) => f32::from(v[i]) / 255.0,
            Samples::U16(v) => f32::from(v[i]) / 65535.0,
            Samples::U32(v) => (f64::from(v[i]) / f64::from(u32::MAX)) as f32,
            Samples::I8(v) => (f32::from(v[i]) / 127.0).max(-1.0),
            Samples::I16(v) => (f32::from(v[i]) / 32767.0).max(-1.0),
            Samples::F32(v) => v[i],
            Samples::F64(v) => v[i] as f32,
        }
    }
}

fn samples(r: DecodingResult, path: &Path) -> Result<Samples> {
    Ok(match r {
        DecodingResult::U8(v) => Samples::U8(v),
        DecodingResult::U16(v) => Samples::U16(v),
        DecodingResult::U32(v) => Samples::U32(v),
        DecodingResult::I8(v) => Samples::I8(v),
        DecodingResult::I16(v) => Samples::I16(v),
        DecodingResult::F16(v) => Samples::F32(v.into_iter().map(|h| h.to_f32()).collect()),
        DecodingResult::F32(v) => Samples::F32(v),
        DecodingResult::F64(v) => Samples::F64(v),
        _ => {
            return Err(decode_err(
                path,
                "unsupported TIFF sample type (64-bit or 32-bit signed integers)",
            ));
        }
    })
}

/// Channels and bits of a colour type fragtex can hold (1 to 4 samples of
/// grey or RGB, with or without alpha).
fn layout(ct: ColorType, path: &Path) -> Result<(u32, u8)> {
    let (n, bits) = match ct {
        ColorType::Gray(b) => (1, b),
        ColorType::GrayA(b) => (2, b),
        ColorType::RGB(b) => (3, b),
        ColorType::RGBA(b) => (4, b),
        ColorType::Multiband {
            bit_depth,
            num_samples,
        } => (u32::from(num_samples), bit_depth),
        other => {
            return Err(decode_err(
                path,
                format!(
                    "TIFF colour type {other:?} not supported (grey or RGB, with or without alpha)"
                ),
            ));
        }
    };
    if !(1..=4).contains(&n) {
        return Err(decode_err(
            path,
            format!("{n} channels per texel (1 to 4 supported)"),
        ));
    }
    if !matches!(bits, 8 | 16 | 32 | 64) {
        return Err(decode_err(
            path,
            format!("{bits}-bit TIFF samples (8, 16, 32 or 64 supported)"),
        ));
    }
    Ok((n, bits))
}

/// Decode the first IFD of a TIFF stream into texels (linear premultiplied,
/// per the module rules) and its metadata. `path` labels errors.
pub fn read_tiff<R: Read + Seek>(
    reader: R,
    path: &Path,
    space: ColourSpace,
) -> Result<(Texels, TiffMeta)> {
    let err = |e: tiff::TiffError| decode_err(path, e);
    let mut limits = Limits::default();
    limits.decoding_buffer_size = MAX_DECODED_BYTES;
    let mut d = Decoder::new(reader).map_err(err)?.with_limits(limits);
    let (width, height) = d.dimensions().map_err(err)?;
    if width == 0 || height == 0 || width > MAX_GRID_SIDE || height > MAX_GRID_SIDE {
        return Err(decode_err(
            path,
            format!("image {width} x {height} outside 1..={MAX_GRID_SIDE} on a side"),
        ));
    }
    let (channels, bits) = layout(d.colortype().map_err(err)?, path)?;
    let orientation = d
        .find_tag_unsigned::<u16>(Tag::Orientation)
        .map_err(err)?
        .unwrap_or(1);
    if orientation != 1 {
        return Err(decode_err(
            path,
            format!(
                "TIFF orientation {orientation} not supported (only 1: row 0 at the top, column 0 at the left)"
            ),
        ));
    }
    // 0 = WhiteIsZero: grey codes count down from white.
    let white_is_zero = d
        .find_tag_unsigned::<u16>(Tag::PhotometricInterpretation)
        .map_err(err)?
        == Some(0);
    let planar = d
        .find_tag_unsigned::<u16>(Tag::PlanarConfiguration)
        .map_err(err)?
        .unwrap_or(1)
        == 2;
    let extra = d
        .find_tag_unsigned_vec::<u16>(Tag::ExtraSamples)
        .map_err(err)?
        .unwrap_or_default();
    // Alpha is the last channel of 2- and 4-channel texels; only an
    // unassociated one (ExtraSamples = 2) still needs premultiplying.
    let has_alpha = channels == 2 || channels == 4;
    let straight_alpha = has_alpha && extra.last() == Some(&2);
    let wrap_modes = d
        .find_tag(Tag::Unknown(TAG_WRAP_MODES))
        .ok()
        .flatten()
        .and_then(|v| v.into_string().ok())
        .map(|s| s.trim_end_matches('\0').to_owned());
    let tile = match d.get_chunk_type() {
        tiff::decoder::ChunkType::Tile => Some(d.chunk_dimensions()),
        tiff::decoder::ChunkType::Strip => None,
    };

    let mut buf = DecodingResult::U8(Vec::new());
    let layout = d.read_image_to_buffer(&mut buf).map_err(err)?;
    let s = samples(buf, path)?;
    let n = width as usize * height as usize * channels as usize;
    if s.len() < n {
        // planar files too large for the limit come back as one plane
        return Err(decode_err(
            path,
            format!(
                "decoded {} of {} samples ({} bytes expected)",
                s.len(),
                n,
                layout.complete_len
            ),
        ));
    }
    let mut levels = 1;
    while d.more_images() {
        if d.next_image().is_err() {
            break;
        }
        levels += 1;
    }

    let c = channels as usize;
    let plane = width as usize * height as usize;
    let decode_colour = space == ColourSpace::Srgb && !s.is_float();
    let mut out = Vec::with_capacity(n);
    for p in 0..plane {
        let mut px = [0.0f32; 4];
        for (k, v) in px.iter_mut().enumerate().take(c) {
            let i = if planar { k * plane + p } else { p * c + k };
            *v = s.get(i);
            if white_is_zero && !s.is_float() && !(has_alpha && k == c - 1) {
                *v = 1.0 - *v;
            }
        }
        to_premultiplied(&mut px[..c], has_alpha, straight_alpha, decode_colour);
        out.extend_from_slice(&px[..c]);
    }
    let texels = Texels::from_linear_premultiplied(out, width, height, channels)
        .map_err(|e| decode_err(path, e))?;
    Ok((
        texels,
        TiffMeta {
            wrap_modes,
            levels,
            tile,
            bits,
            float: s.is_float(),
        },
    ))
}

/// One texel as read (`[0, 1]` codes or floats) to linear premultiplied:
/// sRGB-decode the colour channels if asked (of the straight colour, so an
/// associated texel is divided by its alpha first), premultiply unless the
/// file already did.
#[inline]
fn to_premultiplied(px: &mut [f32], has_alpha: bool, straight: bool, decode: bool) {
    let n = px.len();
    let colour = if has_alpha { n - 1 } else { n };
    let a = if has_alpha { px[n - 1] } else { 1.0 };
    if decode {
        if has_alpha && !straight {
            if a > 0.0 {
                for v in &mut px[..colour] {
                    *v = srgb_to_linear((*v / a).min(1.0)) * a;
                }
            }
        } else {
            for v in &mut px[..colour] {
                *v = srgb_to_linear(*v);
            }
        }
    }
    if straight {
        for v in &mut px[..colour] {
            *v *= a;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;
    use tiff::encoder::{TiffEncoder, colortype};
    use tiff::tags::ExtraSamples;

    fn gradient_u8(w: u32, h: u32, c: u32) -> Vec<u8> {
        (0..w * h * c).map(|i| (i * 7 % 256) as u8).collect()
    }

    #[test]
    fn signatures() {
        let mut bytes = Cursor::new(Vec::new());
        TiffEncoder::new(&mut bytes)
            .unwrap()
            .write_image::<colortype::Gray8>(3, 2, &[0u8; 6])
            .unwrap();
        assert_eq!(tiff_dimensions(bytes.get_ref()), Some((3, 2)));
        assert_eq!(tiff_dimensions(b"II*\0"), None);
        assert!(is_tiff(b"II*\0rest"));
        assert!(is_tiff(b"MM\0*"));
        assert!(is_tiff(b"II+\0"));
        assert!(!is_tiff(b"\x89PNG"));
        assert!(!is_tiff(b"II"));
    }

    #[test]
    fn rgb8_strips_as_stored_and_srgb() {
        let (w, h) = (5, 3);
        let px = gradient_u8(w, h, 3);
        let mut bytes = Cursor::new(Vec::new());
        TiffEncoder::new(&mut bytes)
            .unwrap()
            .write_image::<colortype::RGB8>(w, h, &px)
            .unwrap();
        let p = Path::new("mem.tif");
        let (t, meta) = read_tiff(Cursor::new(bytes.get_ref()), p, ColourSpace::Linear).unwrap();
        assert_eq!((t.width(), t.height(), t.channels()), (5, 3, 3));
        assert_eq!(meta.levels, 1);
        assert_eq!(meta.tile, None);
        assert_eq!(meta.wrap_modes, None);
        for y in 0..h {
            for x in 0..w {
                let i = ((y * w + x) * 3) as usize;
                let g = t.get(x, y);
                for k in 0..3 {
                    assert_eq!(g[k], f32::from(px[i + k]) / 255.0);
                }
            }
        }
        let (s, _) = read_tiff(Cursor::new(bytes.get_ref()), p, ColourSpace::Srgb).unwrap();
        let v = f32::from(px[3 * 7 + 1]) / 255.0;
        assert!((s.get(2, 1)[1] - srgb_to_linear(v)).abs() < 1e-6);
    }

    #[test]
    fn sixteen_bit_and_float_grey() {
        let (w, h) = (4, 2);
        let px16: Vec<u16> = (0..w * h).map(|i| (i * 9000) as u16).collect();
        let mut bytes = Cursor::new(Vec::new());
        TiffEncoder::new(&mut bytes)
            .unwrap()
            .write_image::<colortype::Gray16>(w, h, &px16)
            .unwrap();
        let (t, meta) = read_tiff(
            Cursor::new(bytes.get_ref()),
            Path::new("g16.tif"),
            ColourSpace::Srgb,
        )
        .unwrap();
        assert_eq!((meta.bits, meta.float), (16, false));
        assert_eq!(t.channels(), 1);
        assert!((t.get(3, 1)[0] - srgb_to_linear(7.0 * 9000.0 / 65535.0)).abs() < 1e-6);

        let pxf: Vec<f32> = (0..w * h).map(|i| i as f32 * 0.75 - 1.0).collect();
        let mut bytes = Cursor::new(Vec::new());
        TiffEncoder::new(&mut bytes)
            .unwrap()
            .write_image::<colortype::Gray32Float>(w, h, &pxf)
            .unwrap();
        // floats are linear whatever the colour rule: as stored, negatives too
        let (t, meta) = read_tiff(
            Cursor::new(bytes.get_ref()),
            Path::new("gf.tif"),
            ColourSpace::Srgb,
        )
        .unwrap();
        assert_eq!((meta.bits, meta.float), (32, true));
        assert_eq!(t.get(0, 0)[0], -1.0);
        assert_eq!(t.get(3, 1)[0], 7.0 * 0.75 - 1.0);
    }

    fn rgba_file(extra: Option<ExtraSamples>) -> Vec<u8> {
        let px = [255u8, 128, 0, 128, 10, 20, 30, 0];
        let mut bytes = Cursor::new(Vec::new());
        {
            let mut enc = TiffEncoder::new(&mut bytes).unwrap();
            let mut img = enc.new_image::<colortype::RGBA8>(2, 1).unwrap();
            // the encoder writes no ExtraSamples for RGBA8: say what the
            // fourth sample is, as maketx does
            if let Some(e) = extra {
                img.encoder()
                    .write_tag(Tag::ExtraSamples, e.to_u16())
                    .unwrap();
            }
            img.write_data(&px).unwrap();
        }
        bytes.into_inner()
    }

    #[test]
    fn associated_alpha_is_not_premultiplied_twice() {
        let p = Path::new("rgba.tif");
        let (t, _) = read_tiff(
            Cursor::new(rgba_file(Some(ExtraSamples::AssociatedAlpha))),
            p,
            ColourSpace::Linear,
        )
        .unwrap();
        assert_eq!(t.get(0, 0), [1.0, 128.0 / 255.0, 0.0, 128.0 / 255.0]);
        let (t, _) = read_tiff(
            Cursor::new(rgba_file(Some(ExtraSamples::UnassociatedAlpha))),
            p,
            ColourSpace::Linear,
        )
        .unwrap();
        let a = 128.0 / 255.0;
        assert_eq!(t.get(0, 0), [a, a * a, 0.0, a]);
        // a transparent straight texel premultiplies to 0
        assert_eq!(t.get(1, 0), [0.0; 4]);
        // associated + sRGB: decode the straight colour, premultiply again
        let (t, _) = read_tiff(
            Cursor::new(rgba_file(Some(ExtraSamples::AssociatedAlpha))),
            p,
            ColourSpace::Srgb,
        )
        .unwrap();
        assert!((t.get(0, 0)[0] - a).abs() < 1e-6, "{:?}", t.get(0, 0));
        assert!((t.get(0, 0)[1] - a).abs() < 1e-6, "{:?}", t.get(0, 0));
    }

    #[test]
    fn first_ifd_of_many_and_wrap_tag() {
        let mut bytes = Cursor::new(Vec::new());
        {
            let mut enc = TiffEncoder::new(&mut bytes).unwrap();
            let mut img = enc.new_image::<colortype::Gray8>(4, 4).unwrap();
            img.encoder()
                .write_tag(Tag::Unknown(TAG_WRAP_MODES), "periodic,clamp")
                .unwrap();
            img.write_data(&[200u8; 16]).unwrap();
            enc.write_image::<colortype::Gray8>(2, 2, &[7u8; 4])
                .unwrap();
            enc.write_image::<colortype::Gray8>(1, 1, &[9u8; 1])
                .unwrap();
        }
        let (t, meta) = read_tiff(
            Cursor::new(bytes.get_ref()),
            Path::new("mip.tif"),
            ColourSpace::Linear,
        )
        .unwrap();
        assert_eq!((t.width(), t.height()), (4, 4));
        assert_eq!(t.get(3, 3)[0], 200.0 / 255.0);
        assert_eq!(meta.levels, 3);
        assert_eq!(meta.wrap_modes.as_deref(), Some("periodic,clamp"));
    }

    #[test]
    fn garbage_and_truncated_files_are_errors() {
        let p = Path::new("bad.tif");
        assert!(matches!(
            read_tiff(
                Cursor::new(b"II*\0\x08\0\0\0garbage".to_vec()),
                p,
                ColourSpace::Linear
            ),
            Err(Error::Decode { .. })
        ));
        let mut good = rgba_file(None);
        good.truncate(good.len() / 2);
        assert!(read_tiff(Cursor::new(good), p, ColourSpace::Linear).is_err());
    }
}
