//! Textures and footprint classes shared by `benches/lookup.rs`,
//! `examples/accuracy.rs` and `tests/common` (included there by path), so
//! the bench, the accuracy table and the tests use the same textures and
//! quads.
#![allow(dead_code)]

use fragtex::texture::vector::{VectorTexture, regular_polygon};
use fragtex::yardstick::reference::SplitMix;
use fragtex::{Quad, Texels, Texture, build_texture};

/// The value after `--name` in `args`, if there is one and it parses (the
/// bench commands' argument reading).
pub fn opt_arg<T: std::str::FromStr>(args: &[String], name: &str) -> Option<T> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
}

/// [`opt_arg`], else `default`.
pub fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    opt_arg(args, name).unwrap_or(default)
}

/// A `/proc/self/status` memory line (`VmHWM:` peak, `VmRSS:` now) in MB;
/// NaN where the kernel does not report it.
pub fn status_mb(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// One texel of a 1024^2 texture, in tile units.
pub const TEXEL: f64 = 1.0 / 1024.0;
/// The deltas every table and bench sweeps.
pub const DELTAS: [f64; 5] = [0.5, 0.2, 0.1, 0.05, 0.01];

/// Grey texture (tree and prefix tables) from a function of texel (column,
/// row), values taken as linear.
pub fn grey(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> Texture {
    let data = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| f(x, y))
        .collect();
    build_texture(
        &Texels::from_linear_premultiplied(data, w, h, 1).expect("texels"),
        None,
    )
    .expect("tree")
}

/// The photo-like texture of `tests/common/mod.rs`: smooth gradients plus
/// noise-like detail, no flat regions.
pub fn photo(w: u32, h: u32) -> Texture {
    grey(w, h, |x, y| {
        let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
        let hash = ((x.wrapping_mul(73856093) ^ y.wrapping_mul(19349663)) % 1000) as f32 / 1000.0;
        (0.4 + 0.3 * (6.0 * u).sin() * (4.0 * v).cos() + 0.3 * hash).clamp(0.0, 1.0)
    })
}

/// The vector texture: the horizon checker's 8 x 8 squares (white at (0, 0)),
/// a grey 256-gon disc of radius 0.3 at the centre and a dark grey slanted
/// triangle on top, grey (1 channel).
pub fn vector_texture() -> VectorTexture {
    VectorTexture::checker(8, [1.0, 0.0, 0.0, 0.0], [0.0; 4], 1)
        .with_polygon(&regular_polygon([0.5, 0.5], 0.3, 256), [0.5, 0.0, 0.0, 0.0])
        .with_polygon(
            &[[0.05, 0.9], [0.95, 0.6], [0.9, 0.75]],
            [0.25, 0.0, 0.0, 0.0],
        )
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    SmallIso,
    LargeIso,
    Aniso4,
    Aniso16,
    Aniso256,
    Sliver,
    Tiles1e4,
}

impl Class {
    pub const ALL: [Class; 7] = [
        Class::SmallIso,
        Class::LargeIso,
        Class::Aniso4,
        Class::Aniso16,
        Class::Aniso256,
        Class::Sliver,
        Class::Tiles1e4,
    ];

    pub fn slug(self) -> &'static str {
        match self {
            Class::SmallIso => "small_iso",
            Class::LargeIso => "large_iso",
            Class::Aniso4 => "aniso_4",
            Class::Aniso16 => "aniso_16",
            Class::Aniso256 => "aniso_256",
            Class::Sliver => "sliver",
            Class::Tiles1e4 => "tiles_1e4",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Class::SmallIso => "small iso",
            Class::LargeIso => "large iso",
            Class::Aniso4 => "aniso 4:1",
            Class::Aniso16 => "aniso 16:1",
            Class::Aniso256 => "aniso 256:1",
            Class::Sliver => "sliver",
            Class::Tiles1e4 => "10^4 tiles",
        }
    }

    pub fn describe(self) -> &'static str {
        match self {
            Class::SmallIso => "square, 2 x 2 texels",
            Class::LargeIso => "square, 200 x 200 texels",
            Class::Aniso4 => "rectangle, 8 x 2 texels",
            Class::Aniso16 => "rectangle, 32 x 2 texels",
            Class::Aniso256 => "rectangle, 512 x 2 texels",
            Class::Sliver => {
                "trapezoid 400 texels long, 2 texels wide at one end and 6 at the other (horizon-like)"
            }
            Class::Tiles1e4 => "square, 100 x 100 tiles (10^4 tiles)",
        }
    }

    /// Corners around the origin before rotation (tile units).
    pub fn shape(self) -> Quad {
        let rect = |w: f64, h: f64| {
            [
                [-w / 2.0, -h / 2.0],
                [w / 2.0, -h / 2.0],
                [w / 2.0, h / 2.0],
                [-w / 2.0, h / 2.0],
            ]
        };
        let t = TEXEL;
        match self {
            Class::SmallIso => rect(2.0 * t, 2.0 * t),
            Class::LargeIso => rect(200.0 * t, 200.0 * t),
            Class::Aniso4 => rect(8.0 * t, 2.0 * t),
            Class::Aniso16 => rect(32.0 * t, 2.0 * t),
            Class::Aniso256 => rect(512.0 * t, 2.0 * t),
            Class::Sliver => [
                [-200.0 * t, -t],
                [200.0 * t, -3.0 * t],
                [200.0 * t, 3.0 * t],
                [-200.0 * t, t],
            ],
            Class::Tiles1e4 => rect(100.0, 100.0),
        }
    }

    /// `n` quads of this class: random rotation, random position in a
    /// random tile of `[-4, 4)^2`, from a fixed seed.
    pub fn quads(self, n: usize) -> Vec<Quad> {
        let mut rng = SplitMix(0xF8A6_7E40 ^ (self as u64).wrapping_mul(0x9E37_79B9));
        let shape = self.shape();
        (0..n)
            .map(|_| {
                let ang = rng.next_f64() * std::f64::consts::TAU;
                let (s, c) = ang.sin_cos();
                let cx = rng.next_f64() + (rng.next_f64() * 8.0).floor() - 4.0;
                let cy = rng.next_f64() + (rng.next_f64() * 8.0).floor() - 4.0;
                shape.map(|p| [cx + c * p[0] - s * p[1], cy + s * p[0] + c * p[1]])
            })
            .collect()
    }
}

// ---------------------------------------------------------------------------
// The horizon scene, from horizon.md's formulas (no renderer)

/// The horizon scene (`shared/docs/horizon.md`): image width and height.
pub const HW: usize = 512;
pub const HH: usize = 384;
/// First pixel row whose four corners are all below the horizon.
pub const ROW0: usize = 109;

type V3 = [f64; 3];

fn normalize(v: V3) -> V3 {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / l, v[1] / l, v[2] / l]
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Texture coordinates `(u, v)` where the ray through image point `(x, y)`
/// hits the plane `y = 0` (horizon.md), `None` at or above the horizon.
struct Camera {
    f: V3,
    r: V3,
    up: V3,
    at: f64,
    t: f64,
}

impl Camera {
    fn new() -> Camera {
        let f = normalize([0.0, -0.25, 1.0]);
        let r = normalize(cross(f, [0.0, 1.0, 0.0]));
        let up = cross(r, f);
        let t = (30.0f64).to_radians().tan();
        let a = HW as f64 / HH as f64;
        Camera {
            f,
            r,
            up,
            at: a * t,
            t,
        }
    }

    fn uv(&self, x: f64, y: f64) -> Option<[f64; 2]> {
        let a = (2.0 * x / HW as f64 - 1.0) * self.at;
        let b = (1.0 - 2.0 * y / HH as f64) * self.t;
        let d: V3 = [0, 1, 2].map(|i| self.f[i] + a * self.r[i] + b * self.up[i]);
        if d[1] >= 0.0 {
            return None;
        }
        let t = -1.0 / d[1];
        // E = (0, 1, 0): P.x = t D.x, P.z = t D.z
        Some([t * d[0] / 4.0, t * d[2] / 4.0])
    }
}

/// Texture coordinates (tile units) where the horizon scene's ray through
/// image point `(x, y)` (pixels, 512 x 384, `y` down) hits the plane;
/// `None` at or above the horizon.
pub fn horizon_uv(x: f64, y: f64) -> Option<[f64; 2]> {
    Camera::new().uv(x, y)
}

/// Pixel quads of every `step`-th row of `ROW0..HH` (every column),
/// row-major, with their pixel `(i, j)`.
pub fn horizon_quads(step: usize) -> (Vec<Quad>, Vec<(usize, usize)>) {
    let cam = Camera::new();
    let nr = HH - ROW0 + 1;
    let mut grid = vec![[0.0; 2]; (HW + 1) * nr];
    for jj in 0..nr {
        for i in 0..=HW {
            grid[jj * (HW + 1) + i] = cam
                .uv(i as f64, (ROW0 + jj) as f64)
                .expect("corner below the horizon");
        }
    }
    let g = |i: usize, jj: usize| grid[jj * (HW + 1) + i];
    let mut out = Vec::new();
    let mut px = Vec::new();
    for jj in (0..nr - 1).step_by(step) {
        for i in 0..HW {
            out.push([g(i, jj), g(i + 1, jj), g(i + 1, jj + 1), g(i, jj + 1)]);
            px.push((i, ROW0 + jj));
        }
    }
    (out, px)
}
