//! Reading texture files: PNG/JPEG through `image`, OpenEXR through `exr`,
//! TIFF (OpenImageIO `maketx` `.tx` files included) through
//! [`crate::texture::tiff`], SVG through [`crate::texture::svg`]; packed
//! `.ftree` trees through [`crate::texture::packed`].
//!
//! 8- and 16-bit images are sRGB-encoded unless the caller says
//! [`ColourSpace::Linear`] (data and normal maps, and "values as stored", the
//! rule of OpenImageIO's TextureSystem); float images (EXR, float TIFF) are
//! always linear.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};
use crate::texture::Texture;
use crate::texture::colour::ColourSpace;
use crate::texture::raster::{Progress, Texels, build_texture};
use crate::texture::tiff::{is_tiff, read_tiff};

/// How to turn a file into a texture.
#[derive(Clone, Copy, Debug, Default)]
pub struct LoadOptions {
    /// Encoding of integer-coded images (ignored for float data).
    pub colour_space: ColourSpace,
    /// Depth for vector (SVG) textures; `None` uses [`crate::texture::vector::DEFAULT_DEPTH`].
    pub vector_depth: Option<u8>,
}

/// What a texture file says about itself beyond its texels.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FileMeta {
    /// The format read: `"png"`, `"jpeg"`, `"exr"`, `"tiff"`, `"svg"`,
    /// `"ftree"` (or `"image"` for other formats the `image` crate sniffs).
    pub format: &'static str,
    /// OpenImageIO's `wrapmodes` metadata, e.g. `"black,black"` or
    /// `"periodic,clamp"`: TIFF tag 33303 as `maketx` writes it, or an
    /// OpenEXR `wrapmodes` string attribute. `None` when the file has none
    /// (OpenImageIO then wraps black).
    pub wrap_modes: Option<String>,
}

fn decode_err(path: &Path, reason: impl std::fmt::Display) -> Error {
    Error::Decode {
        path: path.to_owned(),
        reason: reason.to_string(),
    }
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Refuse anything but a regular file: a scene naming `/dev/zero` or a FIFO
/// as a texture must not make the reader block or read without end.
fn check_regular(path: &Path) -> Result<()> {
    let io = |source| Error::Io {
        path: path.to_owned(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        )));
    }
    Ok(())
}

/// Read a raster image file into texels (not for SVG).
pub fn load_texels(path: &Path, space: ColourSpace) -> Result<Texels> {
    load_texels_with_meta(path, space).map(|(t, _)| t)
}

/// [`load_texels`] and what the file says about itself.
pub fn load_texels_with_meta(path: &Path, space: ColourSpace) -> Result<(Texels, FileMeta)> {
    check_regular(path)?;
    let io = |source| Error::Io {
        path: path.to_owned(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut magic = [0u8; 4];
    let n = read_up_to(&mut file, &mut magic).map_err(io)?;
    if is_tiff(&magic[..n]) {
        // A TIFF is read in place: only the first IFD's chunks (a `.tx`
        // file's full-resolution level), never its MIP levels.
        use std::io::Seek;
        file.rewind().map_err(io)?;
        let (texels, meta) = read_tiff(std::io::BufReader::new(file), path, space)?;
        return Ok((
            texels,
            FileMeta {
                format: "tiff",
                wrap_modes: meta.wrap_modes,
            },
        ));
    }
    let mut bytes = magic[..n].to_vec();
    file.read_to_end(&mut bytes).map_err(io)?;
    texels_from_bytes_with_meta(&bytes, path, space)
}

/// Fill `buf` as far as the stream goes; the count read.
fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// Decode an image file's content (PNG, JPEG, EXR, TIFF: by content, or
/// `.exr` in `path`, which also labels errors) into texels.
pub fn texels_from_bytes(bytes: &[u8], path: &Path, space: ColourSpace) -> Result<Texels> {
    texels_from_bytes_with_meta(bytes, path, space).map(|(t, _)| t)
}

/// [`texels_from_bytes`] and what the content says about itself.
pub fn texels_from_bytes_with_meta(
    bytes: &[u8],
    path: &Path,
    space: ColourSpace,
) -> Result<(Texels, FileMeta)> {
    if extension(path) == "exr" || bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        return load_exr(path, bytes);
    }
    if is_tiff(bytes) {
        let (texels, meta) = read_tiff(std::io::Cursor::new(bytes), path, space)?;
        return Ok((
            texels,
            FileMeta {
                format: "tiff",
                wrap_modes: meta.wrap_modes,
            },
        ));
    }
    let format = match image::guess_format(bytes) {
        Ok(image::ImageFormat::Png) => "png",
        Ok(image::ImageFormat::Jpeg) => "jpeg",
        _ => "image",
    };
    let img = image::load_from_memory(bytes).map_err(|e| decode_err(path, e))?;
    let (w, h) = (img.width(), img.height());
    use image::DynamicImage as D;
    match img {
        D::ImageLuma8(b) => Texels::from_u8(b.as_raw(), w, h, 1, w as usize, space),
        D::ImageLumaA8(b) => Texels::from_u8(b.as_raw(), w, h, 2, 2 * w as usize, space),
        D::ImageRgb8(b) => Texels::from_u8(b.as_raw(), w, h, 3, 3 * w as usize, space),
        D::ImageRgba8(b) => Texels::from_u8(b.as_raw(), w, h, 4, 4 * w as usize, space),
        D::ImageLuma16(b) => Texels::from_u16(b.as_raw(), w, h, 1, w as usize, space),
        D::ImageLumaA16(b) => Texels::from_u16(b.as_raw(), w, h, 2, 2 * w as usize, space),
        D::ImageRgb16(b) => Texels::from_u16(b.as_raw(), w, h, 3, 3 * w as usize, space),
        D::ImageRgba16(b) => Texels::from_u16(b.as_raw(), w, h, 4, 4 * w as usize, space),
        D::ImageRgb32F(b) => Texels::from_f32(b.as_raw(), w, h, 3, 3 * w as usize),
        D::ImageRgba32F(b) => Texels::from_f32(b.as_raw(), w, h, 4, 4 * w as usize),
        other => {
            let b = other.to_rgba32f();
            Texels::from_f32(b.as_raw(), w, h, 4, 4 * w as usize)
        }
    }
    .map_err(|e| decode_err(path, e))
    .map(|t| {
        (
            t,
            FileMeta {
                format,
                wrap_modes: None,
            },
        )
    })
}

/// Size `(width, height)` of the first layer of an OpenEXR file's content,
/// from its header alone: lets a caller refuse huge images before decoding
/// allocates for them. `None` if the header does not parse.
pub fn exr_dimensions(bytes: &[u8]) -> Option<(usize, usize)> {
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false).ok()?;
    let size = meta.headers.first()?.layer_size;
    Some((size.width(), size.height()))
}

fn load_exr(path: &Path, bytes: &[u8]) -> Result<(Texels, FileMeta)> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |res, _channels| {
                (
                    res.width(),
                    res.height(),
                    vec![0f32; res.width() * res.height() * 4],
                )
            },
            |(w, _h, px), pos, (r, g, b, a): (f32, f32, f32, f32)| {
                let i = (pos.y() * *w + pos.x()) * 4;
                px[i..i + 4].copy_from_slice(&[r, g, b, a]);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| decode_err(path, e))?;
    // OpenImageIO writes its `wrapmodes` as a string attribute of the header
    let wrap_modes = [&image.layer_data.attributes.other, &image.attributes.other]
        .into_iter()
        .find_map(|m| match m.get(&Text::from("wrapmodes")) {
            Some(AttributeValue::Text(t)) => Some(t.to_string()),
            _ => None,
        });
    let has_alpha = image.layer_data.channel_data.channels.3.is_some();
    let (w, h, px) = image.layer_data.channel_data.pixels;
    let (w32, h32) = (
        u32::try_from(w).map_err(|_| decode_err(path, "too wide"))?,
        u32::try_from(h).map_err(|_| decode_err(path, "too tall"))?,
    );
    let texels = if has_alpha {
        Texels::from_f32(&px, w32, h32, 4, 4 * w)
    } else {
        // an RGB file stays 3 channels (no made-up alpha), as OpenImageIO
        // reports it
        let rgb: Vec<f32> = px
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        Texels::from_f32(&rgb, w32, h32, 3, 3 * w)
    }
    .map_err(|e| decode_err(path, e))?;
    Ok((
        texels,
        FileMeta {
            format: "exr",
            wrap_modes,
        },
    ))
}

/// Read any supported texture file into a texture: raster images (PNG,
/// JPEG, EXR) as a tree with prefix tables ([`build_texture`]), SVG as a
/// vector tree, or open a packed tree (`.ftree`,
/// [`crate::texture::packed::open`]: memory-mapped, validated, `options`
/// unused since the tree is already built, with the tables the file
/// carries). Vector trees carry no prefix tables
/// ([`Texture::with_prefix_tables`] adds them).
pub fn load_texture(
    path: &Path,
    options: &LoadOptions,
    progress: Option<Progress<'_>>,
) -> Result<Texture> {
    load_texture_with_meta(path, options, progress).map(|(t, _)| t)
}

/// [`load_texture`] and what the file says about itself.
pub fn load_texture_with_meta(
    path: &Path,
    options: &LoadOptions,
    progress: Option<Progress<'_>>,
) -> Result<(Texture, FileMeta)> {
    check_regular(path)?;
    let meta = |format| FileMeta {
        format,
        wrap_modes: None,
    };
    if crate::texture::packed::is_packed_path(path) {
        return crate::texture::packed::open(path).map(|t| (t, meta("ftree")));
    }
    if extension(path) == "svg" {
        let depth = options
            .vector_depth
            .unwrap_or(crate::texture::vector::DEFAULT_DEPTH);
        return crate::texture::svg::load_svg_tree(path, depth, progress)
            .map(|t| (Texture::new(t), meta("svg")));
    }
    let (texels, meta) = load_texels_with_meta(path, options.colour_space)?;
    Ok((build_texture(&texels, progress)?, meta))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `name` in a fresh directory, removed when the guard drops.
    fn tmp(name: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::Builder::new()
            .prefix("fragtex-load-")
            .tempdir()
            .unwrap();
        let p = dir.path().join(name);
        (dir, p)
    }

    #[test]
    fn png_grey_and_rgba_read_back_in_linear() {
        let (_dir, p) = tmp("g.png");
        let img = image::GrayImage::from_fn(3, 2, |x, y| image::Luma([(x * 100 + y) as u8]));
        img.save(&p).unwrap();
        let t = load_texels(&p, ColourSpace::Linear).unwrap();
        assert_eq!((t.width(), t.height(), t.channels()), (3, 2, 1));
        assert_eq!(t.get(2, 1)[0], 201.0 / 255.0);
        let s = load_texels(&p, ColourSpace::Srgb).unwrap();
        assert!(
            (s.get(2, 1)[0] - crate::texture::colour::srgb_to_linear(201.0 / 255.0)).abs() < 1e-6
        );

        let (_dir, p) = tmp("c.png");
        let img = image::RgbaImage::from_fn(2, 2, |_, _| image::Rgba([255, 0, 0, 128]));
        img.save(&p).unwrap();
        let t = load_texels(&p, ColourSpace::Srgb).unwrap();
        let a = 128.0 / 255.0;
        assert_eq!(t.get(0, 0), [a, 0.0, 0.0, a]);
    }

    #[test]
    fn sixteen_bit_png() {
        let (_dir, p) = tmp("g16.png");
        let img = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(2, 1, |x, _| {
            image::Luma([x as u16 * 65535])
        });
        img.save(&p).unwrap();
        let t = load_texels(&p, ColourSpace::Linear).unwrap();
        assert_eq!(t.get(1, 0)[0], 1.0);
    }

    #[test]
    fn exr_round_trip() {
        let (_dir, p) = tmp("f.exr");
        exr::prelude::write_rgba_file(&p, 3, 2, |x, y| (x as f32 * 0.5, y as f32, 2.0f32, 1.0f32))
            .unwrap();
        let t = load_texels(&p, ColourSpace::Srgb).unwrap();
        assert_eq!(t.channels(), 4);
        assert_eq!(t.get(2, 1), [1.0, 1.0, 2.0, 1.0]);
    }

    #[test]
    fn svg_files_become_vector_trees() {
        let (_dir, p) = tmp("half.svg");
        std::fs::write(
            &p,
            r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 2 2"><rect x="0" y="0" width="1" height="2" fill="white"/></svg>"#,
        )
        .unwrap();
        let t = load_texture(
            &p,
            &LoadOptions {
                vector_depth: Some(6),
                ..LoadOptions::default()
            },
            None,
        )
        .unwrap()
        .into_tree();
        assert_eq!(t.source(), &crate::texture::tree::Source::Vector);
        assert_eq!(t.depth(), 6);
        // the left half is opaque white: mean alpha 1/2
        assert!((t.mean()[3] - 0.5).abs() < 1e-6, "{:?}", t.mean());
    }

    #[test]
    fn devices_and_directories_are_refused() {
        for p in ["/dev/zero", "/tmp"] {
            let e = load_texture(Path::new(p), &LoadOptions::default(), None).unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
        }
        let e = load_texels(Path::new("/dev/zero"), ColourSpace::Srgb).unwrap_err();
        assert!(matches!(e, Error::Io { .. }), "{e}");
    }

    #[test]
    fn missing_and_garbage_files_are_clear_errors() {
        let e = load_texels(Path::new("/nonexistent/x.png"), ColourSpace::Srgb).unwrap_err();
        assert!(matches!(e, Error::Io { .. }), "{e}");
        let (_dir, p) = tmp("junk.png");
        std::fs::write(&p, b"not a png").unwrap();
        let e = load_texels(&p, ColourSpace::Srgb).unwrap_err();
        assert!(matches!(e, Error::Decode { .. }), "{e}");
        let (_dir, p) = tmp("junk.exr");
        std::fs::write(&p, [0x76, 0x2f, 0x31, 0x01, 0, 0]).unwrap();
        assert!(matches!(
            load_texels(&p, ColourSpace::Srgb),
            Err(Error::Decode { .. })
        ));
    }
}
