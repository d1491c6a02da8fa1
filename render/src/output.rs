//! Writing rendered images: PNG (8 or 16 bit, sRGB-encoded, RGB) and
//! OpenEXR (linear float RGBA), chosen by the file extension.
//!
//! Pixels are the renderer's ([`crate::frame::Image`]): row-major, top row
//! first, linear RGB premultiplied by coverage, alpha = coverage. PNG keeps
//! the premultiplied RGB (the image over black) and drops alpha; EXR keeps
//! all four channels as they are.

use std::path::Path;

use fragtex::texture::colour::linear_to_srgb;

/// Write `pixels` (`width x height`, see the module docs) to `path`:
/// `.png` (`png_bits` 8 or 16) or `.exr` (case-insensitive). Errors name the
/// file: unknown extension, bad bit depth, a buffer that isn't
/// `width * height` pixels, or the encoder's own error.
pub fn write_image(
    pixels: &[[f32; 4]],
    width: u32,
    height: u32,
    path: &Path,
    png_bits: u8,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext != "png" && ext != "exr" {
        return Err(err(&"output must be .png or .exr"));
    }
    if ext == "png" && png_bits != 8 && png_bits != 16 {
        return Err(err(&format!("PNG bits must be 8 or 16, got {png_bits}")));
    }
    if width == 0 || height == 0 || pixels.len() as u64 != u64::from(width) * u64::from(height) {
        return Err(err(&format!(
            "{} pixels do not make a {width}x{height} image",
            pixels.len()
        )));
    }
    let (w, h) = (width as usize, height as usize);
    if ext == "exr" {
        exr::prelude::write_rgba_file(path, w, h, |x, y| {
            let p = pixels[y * w + x];
            (p[0], p[1], p[2], p[3])
        })
        .map_err(|e| err(&e))
    } else if png_bits == 16 {
        let buf: Vec<u16> = pixels
            .iter()
            .flat_map(|p| [p[0], p[1], p[2]])
            .map(|v| (linear_to_srgb(v) * 65535.0).round() as u16)
            .collect();
        let im = image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(width, height, buf)
            .ok_or_else(|| err(&"buffer size"))?;
        im.save(path).map_err(|e| err(&e))
    } else {
        let buf: Vec<u8> = pixels
            .iter()
            .flat_map(|p| [p[0], p[1], p[2]])
            .map(|v| (linear_to_srgb(v) * 255.0).round() as u8)
            .collect();
        let im =
            image::RgbImage::from_raw(width, height, buf).ok_or_else(|| err(&"buffer size"))?;
        im.save(path).map_err(|e| err(&e))
    }
}
