//! The study's textures, as pure functions of texel position (8-bit code
//! values, read as linear data: code / 255), and the vector checker as SVG
//! text. Writing them to files is the caller's job.

use fragtex::texture::vector::{VectorTexture, regular_polygon};

/// A study texture.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StudyTexture {
    /// `../shared/docs/horizon.md` checker: 8 x 8 squares of `size / 8`
    /// texels, texel (0, 0) white.
    Checker,
    /// The same checker as an SVG (vector) texture.
    CheckerSvg,
    /// `horizon.md` zoneplate: `0.5 + 0.5 cos(pi r^2 / size)`, `r` from the
    /// texel centre to the texture centre (for `size = 1024` exactly the
    /// shared definition).
    Zoneplate,
    /// Photo-like: smooth gradients plus hashed noise-like detail, no flat
    /// regions (the formula of `benches/common::photo`, 8-bit).
    Photo,
}

impl StudyTexture {
    pub const ALL: [StudyTexture; 4] = [
        StudyTexture::Checker,
        StudyTexture::CheckerSvg,
        StudyTexture::Zoneplate,
        StudyTexture::Photo,
    ];

    pub fn slug(self) -> &'static str {
        match self {
            StudyTexture::Checker => "checker",
            StudyTexture::CheckerSvg => "checker_svg",
            StudyTexture::Zoneplate => "zoneplate",
            StudyTexture::Photo => "photo",
        }
    }

    pub fn from_slug(s: &str) -> Option<StudyTexture> {
        StudyTexture::ALL.into_iter().find(|t| t.slug() == s)
    }

    /// File extension of the texture file.
    pub fn extension(self) -> &'static str {
        if self == StudyTexture::CheckerSvg {
            "svg"
        } else {
            "png"
        }
    }

    /// Raster code value of texel (column `s`, row `t`) of a `size x size`
    /// texture (the SVG checker rasterised exactly, for the reference hosts
    /// that can't read SVG).
    pub fn code(self, s: u32, t: u32, size: u32) -> u8 {
        match self {
            StudyTexture::Checker | StudyTexture::CheckerSvg => {
                let sq = (size / 8).max(1);
                if ((s / sq) + (t / sq)).is_multiple_of(2) {
                    255
                } else {
                    0
                }
            }
            StudyTexture::Zoneplate => {
                let c = f64::from(size) * 0.5;
                let dx = f64::from(s) + 0.5 - c;
                let dy = f64::from(t) + 0.5 - c;
                let v = 0.5
                    + 0.5 * (std::f64::consts::PI * (dx * dx + dy * dy) / f64::from(size)).cos();
                (255.0 * v).round() as u8
            }
            StudyTexture::Photo => {
                let (u, v) = (s as f32 / size as f32, t as f32 / size as f32);
                let hash =
                    ((s.wrapping_mul(73856093) ^ t.wrapping_mul(19349663)) % 1000) as f32 / 1000.0;
                let x =
                    (0.4 + 0.3 * (6.0 * u).sin() * (4.0 * v).cos() + 0.3 * hash).clamp(0.0, 1.0);
                (255.0 * x).round() as u8
            }
        }
    }

    /// All texels, row-major, top row first.
    pub fn codes(self, size: u32) -> Vec<u8> {
        (0..size)
            .flat_map(|t| (0..size).map(move |s| self.code(s, t, size)))
            .collect()
    }
}

/// The checker as SVG: 8 x 8 unit squares in a `0 0 8 8` view box, black
/// background, white where `(i + j)` is even (square (0, 0) white).
pub fn checker_svg(size_px: u32) -> String {
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{size_px}\" height=\"{size_px}\" viewBox=\"0 0 8 8\">\n<rect x=\"0\" y=\"0\" width=\"8\" height=\"8\" fill=\"#000000\"/>\n"
    );
    for j in 0..8 {
        for i in 0..8 {
            if (i + j) % 2 == 0 {
                s.push_str(&format!(
                    "<rect x=\"{i}\" y=\"{j}\" width=\"1\" height=\"1\" fill=\"#ffffff\"/>\n"
                ));
            }
        }
    }
    s.push_str("</svg>\n");
    s
}

/// The vector texture of the memory table and the depth scaling: the
/// checker, a grey 256-gon disc of radius 0.3 and a dark slanted triangle
/// (`benches/common::vector_texture`): curved and slanted edges, so its tree
/// grows with depth (the plain checker's edges fall on level-3 square
/// borders, and its tree stops there).
pub fn vector_texture() -> VectorTexture {
    VectorTexture::checker(8, [1.0, 0.0, 0.0, 0.0], [0.0; 4], 1)
        .with_polygon(&regular_polygon([0.5, 0.5], 0.3, 256), [0.5, 0.0, 0.0, 0.0])
        .with_polygon(
            &[[0.05, 0.9], [0.95, 0.6], [0.9, 0.75]],
            [0.25, 0.0, 0.0, 0.0],
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_definitions() {
        assert_eq!(StudyTexture::Checker.code(0, 0, 1024), 255);
        assert_eq!(StudyTexture::Checker.code(128, 0, 1024), 0);
        assert_eq!(StudyTexture::Checker.code(128, 128, 1024), 255);
        // zoneplate at the centre texel: r^2 = 0.5 -> cos(pi/2048) ~ 1
        assert_eq!(StudyTexture::Zoneplate.code(511, 511, 1024), 255);
        assert!(checker_svg(64).matches("#ffffff").count() == 32);
        for t in StudyTexture::ALL {
            assert_eq!(StudyTexture::from_slug(t.slug()), Some(t));
        }
    }
}
