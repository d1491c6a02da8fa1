//! Conversions between the C values and the Rust API's: enums, options,
//! colours, paths, derivatives. Nothing here is visible from C.

use std::path::PathBuf;

use fragtex_core::{ColourSpace, FilterOptions, Magnification, Mode, Weighting, Wrap};

use crate::error::{Fail, FragtexStatus};
use crate::lookup::FragtexFilterOptions;

/// Float texels must be finite: report the first offender precisely.
pub(crate) fn check_finite_rows(
    data: &[f32],
    width: u32,
    height: u32,
    channels: u32,
    stride: usize,
) -> Result<(), Fail> {
    let row = width as usize * channels as usize;
    for y in 0..height as usize {
        let r = &data[y * stride..y * stride + row];
        if let Some(i) = r.iter().position(|v| !v.is_finite()) {
            return Err(Fail::new(
                FragtexStatus::FragtexErrNonFinite,
                format!(
                    "pixel ({}, {y}) channel {} is {}",
                    i / channels as usize,
                    i % channels as usize,
                    r[i]
                ),
            ));
        }
    }
    Ok(())
}

pub(crate) fn colour_space(v: u32) -> Result<ColourSpace, Fail> {
    match v {
        0 => Ok(ColourSpace::Srgb),
        1 => Ok(ColourSpace::Linear),
        _ => Err(Fail::invalid(format!(
            "colour space {v} (0 sRGB, 1 linear)"
        ))),
    }
}

/// A `FragtexColourRule` as the texture system's colour space.
pub(crate) fn colour_rule(v: u32) -> Result<ColourSpace, Fail> {
    match v {
        0 => Ok(ColourSpace::Linear),
        1 => Ok(ColourSpace::Srgb),
        _ => Err(Fail::invalid(format!(
            "colour rule {v} (0 as stored, 1 sRGB)"
        ))),
    }
}

/// A `FragtexTextureWrap` (OpenImageIO's numbering); `None` is the file's.
pub(crate) fn texture_wrap(v: u32, what: &str) -> Result<Option<Wrap>, Fail> {
    match v {
        0 => Ok(None),
        1 => Ok(Some(Wrap::Black)),
        2 => Ok(Some(Wrap::Clamp)),
        3 => Ok(Some(Wrap::Repeat)),
        4 => Ok(Some(Wrap::Mirror)),
        _ => Err(Fail::invalid(format!(
            "{what} {v} (0 default, 1 black, 2 clamp, 3 periodic, 4 mirror)"
        ))),
    }
}

pub(crate) fn vector_depth(v: u32) -> Result<Option<u8>, Fail> {
    match v {
        0 => Ok(None),
        1..=255 => Ok(Some(v as u8)),
        _ => Err(Fail::invalid(format!(
            "vector depth {v} (0 default, 1..255)"
        ))),
    }
}

#[cfg(unix)]
pub(crate) fn path_from_bytes(b: &[u8]) -> Result<PathBuf, Fail> {
    use std::os::unix::ffi::OsStrExt;
    Ok(PathBuf::from(std::ffi::OsStr::from_bytes(b)))
}

#[cfg(not(unix))]
pub(crate) fn path_from_bytes(b: &[u8]) -> Result<PathBuf, Fail> {
    std::str::from_utf8(b)
        .map(PathBuf::from)
        .map_err(|_| Fail::invalid("path is not UTF-8"))
}

fn wrap(v: u32, axis: &str) -> Result<Wrap, Fail> {
    match v {
        0 => Ok(Wrap::Repeat),
        1 => Ok(Wrap::Clamp),
        2 => Ok(Wrap::Mirror),
        3 => Ok(Wrap::Black),
        _ => Err(Fail::invalid(format!(
            "{axis} {v} (0 repeat, 1 clamp, 2 mirror, 3 black)"
        ))),
    }
}

pub(crate) fn filter_options(o: &FragtexFilterOptions) -> Result<FilterOptions, Fail> {
    let d = FilterOptions::default();
    Ok(FilterOptions {
        wrap: [wrap(o.wrap_s, "wrap_s")?, wrap(o.wrap_t, "wrap_t")?],
        mode: match o.mode {
            0 => Mode::Adaptive,
            1 => Mode::Strips,
            2 => Mode::Descent,
            v => {
                return Err(Fail::invalid(format!(
                    "mode {v} (0 adaptive, 1 strips, 2 descent)"
                )));
            }
        },
        magnification: match o.magnification {
            0 => Magnification::Box,
            1 => Magnification::Bilinear,
            v => {
                return Err(Fail::invalid(format!(
                    "magnification {v} (0 box, 1 bilinear)"
                )));
            }
        },
        budget: if o.budget == 0 { d.budget } else { o.budget },
        weighting: weighting(o.weighting, Weighting::Uniform)?,
    })
}

/// A `FragtexWeighting`: 0 is the struct's default `default`.
pub(crate) fn weighting(v: u32, default: Weighting) -> Result<Weighting, Fail> {
    match v {
        0 => Ok(default),
        1 => Ok(Weighting::Uniform),
        2 => Ok(Weighting::Projective),
        _ => Err(Fail::invalid(format!(
            "weighting {v} (0 default, 1 uniform, 2 projective)"
        ))),
    }
}

/// The tree's channels as 4 floats RGBA: grey `g` gives `(g, g, g, 1)`,
/// grey+alpha `(g, a)` gives `(g, g, g, a)`, RGB gives `(r, g, b, 1)`.
pub(crate) fn to_rgba(c: [f32; 4], channels: u8) -> [f32; 4] {
    match channels {
        1 => [c[0], c[0], c[0], 1.0],
        2 => [c[0], c[0], c[0], c[1]],
        3 => [c[0], c[1], c[2], 1.0],
        _ => c,
    }
}

/// The parallelogram footprint of an OpenImageIO-style lookup, corners in
/// order around: `p - hx - hy, p + hx - hy, p + hx + hy, p - hx + hy`.
pub(crate) fn derivatives_quad(
    s: f64,
    t: f64,
    dsdx: f64,
    dtdx: f64,
    dsdy: f64,
    dtdy: f64,
) -> [[f64; 2]; 4] {
    let (hxs, hxt) = (0.5 * dsdx, 0.5 * dtdx);
    let (hys, hyt) = (0.5 * dsdy, 0.5 * dtdy);
    [
        [s - hxs - hys, t - hxt - hyt],
        [s + hxs - hys, t + hxt - hyt],
        [s + hxs + hys, t + hxt + hyt],
        [s - hxs + hys, t - hxt + hyt],
    ]
}
