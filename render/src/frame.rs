//! The corner-ray renderer.
//!
//! For a `W x H` image (or a `--region` of it) the `(w+1) x (h+1)` rays
//! through the pixel **corners** are traced once and shared by neighbouring
//! pixels. A pixel whose 4 corners hit one primitive in one mapping chart
//! gives the quad `abcd` (corners `(i,j), (i+1,j), (i+1,j+1), (i,j+1)` mapped
//! by `F = F2 ∘ F1`, periodic charts unwrapped across their seam) and one
//! lookup over it. Any other pixel (silhouettes, misses, seams that don't
//! unwrap, poles) is split 2 x 2 with 5 more corner rays, recursively to
//! [`RenderOptions::max_depth`]; parts are weighted by screen area. A part
//! still mixed at the bottom takes one centre sample (point lookup). Pixels
//! whose 4 corners all miss are background (0): objects thinner than a pixel
//! that fall between corner rays are missed, as in any corner-ray scheme.
//!
//! Pixel values are linear RGB, premultiplied by coverage (alpha). Without
//! lights the value is the filtered texture (times `UsdUVTexture` scale/bias)
//! or the constant diffuse colour: no shading, no shadow rays. With
//! `DistantLight`/`SphereLight`, Lambert shading `albedo * Σ radiance
//! max(0, n·l)` (`/ d²` for sphere lights; two-sided) is evaluated at every
//! traced ray hit and a pixel uses the mean over its 4 corners; shadow rays
//! are traced only for lights with `inputs:shadow:enable` (USD default
//! true).

use std::sync::Arc;
use std::time::Instant;

use glam::DVec2;
use rayon::prelude::*;
use serde::Serialize;

use crate::camera::{Camera, Ray};
use crate::mapping::{to_filter, unwrap_periodic};
use crate::scene::{LightKind, Scene, TextureRef};
use crate::textures::{Tex, load_textures};
use crate::trace::{Hit, Tracer, shadow_origin};
use fragtex::Texture;
use fragtex::lookup::filter::{FilterOptions, filter_footprint};
use fragtex::yardstick::mip::Mip;
use fragtex::yardstick::reference::{self, SplitMix};

/// Texture filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Filter {
    /// The fragment method (`filter_footprint`) over each pixel's quad.
    Fragment,
    /// Trilinear MIP baseline over each pixel's quad ([`fragtex::yardstick::mip`]).
    Mip,
    /// Heckbert's EWA over the MIP pyramid, the ellipse from each pixel's
    /// quad ([`fragtex::yardstick::ewa`]).
    Ewa,
    /// One bilinear lookup at the pixel centre.
    Bilinear,
    /// One point sample at the pixel centre.
    Point,
    /// `N x N` stratified jittered point samples per pixel, box filter (the
    /// horizon reference).
    Supersample(u32),
    /// `N x N` stratified jittered bilinear lookups per pixel, box filter.
    SupersampleBilinear(u32),
}

impl std::str::FromStr for Filter {
    type Err = String;
    fn from_str(s: &str) -> Result<Filter, String> {
        Ok(match s {
            "fragment" => Filter::Fragment,
            "mip" => Filter::Mip,
            "ewa" => Filter::Ewa,
            "bilinear" => Filter::Bilinear,
            "point" => Filter::Point,
            _ => {
                let (bil, n) = match s.strip_prefix("supersample-bilinear:") {
                    Some(n) => (true, Some(n)),
                    None => (false, s.strip_prefix("supersample:")),
                };
                match n.map(str::parse::<u32>) {
                    Some(Ok(n)) if (1..=1024).contains(&n) && bil => Filter::SupersampleBilinear(n),
                    Some(Ok(n)) if (1..=1024).contains(&n) => Filter::Supersample(n),
                    _ => {
                        return Err(format!(
                            "unknown filter {s:?}: fragment, mip, ewa, bilinear, point, supersample:N or supersample-bilinear:N (N in 1..1024)"
                        ));
                    }
                }
            }
        })
    }
}

impl std::fmt::Display for Filter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Filter::Fragment => write!(f, "fragment"),
            Filter::Mip => write!(f, "mip"),
            Filter::Ewa => write!(f, "ewa"),
            Filter::Bilinear => write!(f, "bilinear"),
            Filter::Point => write!(f, "point"),
            Filter::Supersample(n) => write!(f, "supersample:{n}"),
            Filter::SupersampleBilinear(n) => write!(f, "supersample-bilinear:{n}"),
        }
    }
}

/// Default per-pixel lookup budget of the renderer: the library's
/// [`fragtex::lookup::filter::DEFAULT_BUDGET`]. Measured on the horizon benchmark
/// (512x384, one thread, RMSE below the horizon against a 16x16 supersampled
/// render): budgets 16384, 4096 and 1024 give the same RMSE to 4 decimals
/// (checker 0.0070, zoneplate 0.0121) in 7.7 / 2.4 / 1.0 s (checker) and
/// (not run) / 29 / 13 s (zoneplate). What the budget coarsens are the near-horizon
/// quads, hundreds of tiles long, whose mean has converged.
pub const DEFAULT_RENDER_BUDGET: u32 = fragtex::lookup::filter::DEFAULT_BUDGET;

/// What to render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Full image size, pixels.
    pub width: u32,
    pub height: u32,
    /// Relative accuracy of the fragment cover (`filter_footprint`'s delta).
    pub delta: f64,
    pub filter: Filter,
    /// Crop window `[x0, y0, x1, y1)` in pixels of the full image.
    pub region: Option<[u32; 4]>,
    /// Deepest 2 x 2 split of a pixel that isn't one quad.
    pub max_depth: u32,
    /// Worker threads (`None`: rayon's default).
    pub threads: Option<usize>,
    /// Seed of the supersampling jitter.
    pub seed: u64,
    /// `filter_footprint` work budget for a whole-pixel quad; a part of a
    /// pixel subdivided `d` times gets `budget / 4^d` (at least 64), its
    /// share of the pixel's area and so of its error. Default
    /// [`DEFAULT_RENDER_BUDGET`].
    pub budget: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 512,
            height: 384,
            delta: 0.05,
            filter: Filter::Fragment,
            region: None,
            max_depth: 3,
            threads: None,
            seed: 1,
            budget: DEFAULT_RENDER_BUDGET,
        }
    }
}

/// A rendered image (the region only).
#[derive(Clone, Debug)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// Position of the region in the full image.
    pub x0: u32,
    pub y0: u32,
    /// Row-major, top row first; linear RGB premultiplied, alpha = coverage.
    pub pixels: Vec<[f32; 4]>,
}

/// Seconds per phase.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Phases {
    pub load_textures: f64,
    pub build_bvh: f64,
    pub corner_rays: f64,
    pub pixels: f64,
    pub total: f64,
}

/// Rays by kind.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Rays {
    /// The shared `(w+1) x (h+1)` grid.
    pub corner: u64,
    /// Extra corner and centre rays of subdivided pixels.
    pub subdivision: u64,
    /// Centre/jittered rays of the point, bilinear and supersample filters.
    pub sample: u64,
    pub shadow: u64,
}

/// Which effects ran.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Effects {
    pub lights: usize,
    pub shading: bool,
    pub shadows: bool,
}

/// Render statistics.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Stats {
    pub filter: String,
    pub width: u32,
    pub height: u32,
    pub region: [u32; 4],
    pub threads: usize,
    pub delta: f64,
    pub time_s: Phases,
    pub rays: Rays,
    /// Texture lookups (one per quad, or per sample).
    pub lookups: u64,
    pub fragments: u64,
    pub mean_fragments: f64,
    pub pixels: u64,
    pub pixels_subdivided: u64,
    /// Lookups that `filter_footprint` refused (non-finite quads), answered
    /// by a point sample instead.
    pub lookup_fallbacks: u64,
    pub triangles: usize,
    pub effects: Effects,
    pub warnings: Vec<String>,
}

#[derive(Clone, Copy, Debug, Default)]
struct Counts {
    subdivision: u64,
    sample: u64,
    shadow: u64,
    lookups: u64,
    fragments: u64,
    subdivided: u64,
    fallbacks: u64,
}

impl Counts {
    fn add(mut self, o: Counts) -> Counts {
        self.subdivision += o.subdivision;
        self.sample += o.sample;
        self.shadow += o.shadow;
        self.lookups += o.lookups;
        self.fragments += o.fragments;
        self.subdivided += o.subdivided;
        self.fallbacks += o.fallbacks;
        self
    }
}

#[derive(Clone, Copy, Debug)]
struct Sample {
    hit: Option<Hit>,
    shade: [f64; 3],
}

struct Ctx<'a> {
    scene: &'a Scene,
    tracer: Tracer<'a>,
    camera: Camera,
    tex: Vec<Option<Tex>>,
    opts: &'a RenderOptions,
    lit: bool,
}

/// Which kind of ray a trace is, for the stats.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Corner,
    Subdivision,
    Sample,
}

/// Render the scene. `progress` is called once per finished pixel row.
/// Errors: bad options, a camera or transform that can't be used. Texture
/// files that can't be read become warnings (in the stats) and their
/// `fallback` colour.
pub fn render(
    scene: &Scene,
    opts: &RenderOptions,
    progress: Option<&(dyn Fn() + Sync)>,
) -> Result<(Image, Stats), String> {
    let t0 = Instant::now();
    if !(opts.delta.is_finite() && opts.delta > 0.0) {
        return Err(format!("delta must be > 0, got {}", opts.delta));
    }
    if opts.budget == 0 {
        return Err("budget must be > 0".into());
    }
    let [x0, y0, x1, y1] = opts.region.unwrap_or([0, 0, opts.width, opts.height]);
    if x0 >= x1 || y0 >= y1 || x1 > opts.width || y1 > opts.height {
        return Err(format!(
            "region {x0} {y0} {x1} {y1} is not a non-empty window of the {}x{} image",
            opts.width, opts.height
        ));
    }
    let camera = Camera::from_usd(&scene.camera, opts.width, opts.height)?;
    let mut stats = Stats {
        filter: opts.filter.to_string(),
        width: opts.width,
        height: opts.height,
        region: [x0, y0, x1, y1],
        delta: opts.delta,
        warnings: scene.warnings.clone(),
        ..Stats::default()
    };
    // MIP and EWA filter the pyramid; point sampling reads its level 0, a
    // flat texel array, as a supersampling renderer would
    let tex = load_textures(
        scene,
        !matches!(opts.filter, Filter::Fragment),
        &mut stats.warnings,
    )?;
    stats.time_s.load_textures = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let tracer = Tracer::new(scene)?;
    stats.triangles = tracer.triangle_count();
    stats.time_s.build_bvh = t1.elapsed().as_secs_f64();
    let lit = scene.is_lit();
    stats.effects = Effects {
        lights: scene.lights.len(),
        shading: lit,
        shadows: scene.lights.iter().any(|l| l.shadows),
    };
    let ctx = Ctx {
        scene,
        tracer,
        camera,
        tex,
        opts,
        lit,
    };
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = opts.threads {
            b = b.num_threads(n.max(1));
        }
        b.build().map_err(|e| format!("thread pool: {e}"))?
    };
    stats.threads = pool.current_num_threads();
    let (w, h) = (x1 - x0, y1 - y0);
    let (pixels, counts, corner_rays, tc, tp) = pool.install(|| {
        let tc0 = Instant::now();
        let (corners, ccounts, corner_rays) =
            if matches!(opts.filter, Filter::Fragment | Filter::Mip | Filter::Ewa) {
                let rows: Vec<(Vec<Sample>, Counts)> = (0..=h)
                    .into_par_iter()
                    .map(|j| {
                        let mut c = Counts::default();
                        let row = (0..=w)
                            .map(|i| {
                                ctx.trace(
                                    f64::from(x0 + i),
                                    f64::from(y0 + j),
                                    Kind::Corner,
                                    &mut c,
                                )
                            })
                            .collect();
                        (row, c)
                    })
                    .collect();
                let mut counts = Counts::default();
                let mut grid = Vec::with_capacity(((w + 1) * (h + 1)) as usize);
                for (r, c) in rows {
                    grid.extend(r);
                    counts = counts.add(c);
                }
                (grid, counts, u64::from(w + 1) * u64::from(h + 1))
            } else {
                (Vec::new(), Counts::default(), 0)
            };
        let tc = tc0.elapsed().as_secs_f64();
        let tp0 = Instant::now();
        let rows: Vec<(Vec<[f32; 4]>, Counts)> = (0..h)
            .into_par_iter()
            .map(|j| {
                let mut c = Counts::default();
                let row = (0..w)
                    .map(|i| {
                        let (px, py) = (x0 + i, y0 + j);
                        let v = match opts.filter {
                            Filter::Fragment | Filter::Mip | Filter::Ewa => {
                                let k = |di: u32, dj: u32| {
                                    &corners[((j + dj) * (w + 1) + i + di) as usize]
                                };
                                let s = [k(0, 0), k(1, 0), k(1, 1), k(0, 1)];
                                ctx.area_pixel(
                                    [*s[0], *s[1], *s[2], *s[3]],
                                    f64::from(px),
                                    f64::from(py),
                                    1.0,
                                    0,
                                    &mut c,
                                )
                            }
                            _ => ctx.sampled_pixel(px, py, &mut c),
                        };
                        v.map(|x| x as f32)
                    })
                    .collect();
                if let Some(p) = progress {
                    p();
                }
                (row, c)
            })
            .collect();
        let mut counts = ccounts;
        let mut px = Vec::with_capacity((w * h) as usize);
        for (r, c) in rows {
            px.extend(r);
            counts = counts.add(c);
        }
        (px, counts, corner_rays, tc, tp0.elapsed().as_secs_f64())
    });
    stats.time_s.corner_rays = tc;
    stats.time_s.pixels = tp;
    stats.rays = Rays {
        corner: corner_rays,
        subdivision: counts.subdivision,
        sample: counts.sample,
        shadow: counts.shadow,
    };
    stats.lookups = counts.lookups;
    stats.fragments = counts.fragments;
    stats.mean_fragments = if counts.lookups > 0 {
        counts.fragments as f64 / counts.lookups as f64
    } else {
        0.0
    };
    stats.pixels = u64::from(w) * u64::from(h);
    stats.pixels_subdivided = counts.subdivided;
    stats.lookup_fallbacks = counts.fallbacks;
    stats.time_s.total = t0.elapsed().as_secs_f64();
    Ok((
        Image {
            width: w,
            height: h,
            x0,
            y0,
            pixels,
        },
        stats,
    ))
}

/// Tree colour (linear premultiplied, tree channels) to straight linear RGB.
fn tree_rgb(c: [f64; 4], channels: u8) -> [f64; 3] {
    match channels {
        1 => [c[0]; 3],
        2 => {
            let g = if c[1] > 0.0 { c[0] / c[1] } else { 0.0 };
            [g; 3]
        }
        3 => [c[0], c[1], c[2]],
        _ => {
            if c[3] > 0.0 {
                [c[0] / c[3], c[1] / c[3], c[2] / c[3]]
            } else {
                [0.0; 3]
            }
        }
    }
}

impl Ctx<'_> {
    fn trace(&self, x: f64, y: f64, kind: Kind, c: &mut Counts) -> Sample {
        match kind {
            Kind::Subdivision => c.subdivision += 1,
            Kind::Sample => c.sample += 1,
            Kind::Corner => {}
        }
        let ray = self.camera.ray(x, y);
        let hit = self.tracer.closest(&ray);
        let shade = match (&hit, self.lit) {
            (Some(h), true) => self.shade(h, c),
            _ => [1.0; 3],
        };
        Sample { hit, shade }
    }

    fn shade(&self, h: &Hit, c: &mut Counts) -> [f64; 3] {
        let mut out = [0.0; 3];
        for l in &self.scene.lights {
            let (dir, dist) = match l.kind {
                LightKind::Distant { to_light } => (to_light, f64::INFINITY),
                LightKind::Sphere { position, .. } => {
                    let v = position - h.point;
                    let d = v.length();
                    if d <= 0.0 {
                        continue;
                    }
                    (v / d, d)
                }
            };
            let ndl = h.normal.dot(dir);
            if ndl <= 0.0 {
                continue;
            }
            if l.shadows {
                c.shadow += 1;
                let origin = shadow_origin(h);
                let ray = Ray {
                    origin,
                    dir,
                    tmin: 0.0,
                    tmax: if dist.is_finite() {
                        dist * (1.0 - 1e-9)
                    } else {
                        f64::INFINITY
                    },
                };
                if self.tracer.occluded(&ray) {
                    continue;
                }
            }
            let k = if dist.is_finite() {
                ndl / (dist * dist)
            } else {
                ndl
            };
            for (o, r) in out.iter_mut().zip(l.radiance) {
                *o += r * k;
            }
        }
        out
    }

    /// The texture `prim`'s material reads, its tree and pyramid; or the
    /// colour to use instead (no texture: the diffuse colour; unreadable:
    /// the texture's fallback).
    #[allow(clippy::type_complexity)]
    fn texture(
        &self,
        prim: u32,
    ) -> Result<(&TextureRef, &Arc<Texture>, &Option<Arc<Mip>>), [f64; 3]> {
        let p = &self.scene.prims[prim as usize];
        let Some(t) = &p.material.texture else {
            return Err(p.material.diffuse);
        };
        match &self.tex[prim as usize] {
            Some(Tex::Loaded(tree, mip)) => Ok((t, tree, mip)),
            Some(Tex::Fallback(f)) => Err(*f),
            None => Err(p.material.diffuse),
        }
    }

    /// Texture colour over a quad of USD `st` (F1 output) on prim `prim`.
    fn quad_colour(&self, prim: u32, st: &[DVec2; 4], depth: u32, c: &mut Counts) -> [f64; 3] {
        let (t, tree, mip) = match self.texture(prim) {
            Ok(x) => x,
            Err(colour) => return colour,
        };
        c.lookups += 1;
        let q = st.map(|s| to_filter(t.transform.apply(s)));
        let raw = match (self.opts.filter, mip) {
            (Filter::Mip, Some(m)) => m.lookup(&q, t.wrap),
            (Filter::Ewa, Some(m)) => fragtex::yardstick::ewa::lookup(m, &q, t.wrap),
            _ => {
                let o = FilterOptions {
                    wrap: t.wrap,
                    budget: (self.opts.budget >> (2 * depth).min(31)).max(64.min(self.opts.budget)),
                    ..FilterOptions::default()
                };
                match filter_footprint(&q, tree, self.opts.delta, &o) {
                    Ok(f) => {
                        c.fragments += u64::from(f.fragments);
                        f.colour.map(f64::from)
                    }
                    Err(_) => {
                        c.fallbacks += 1;
                        let m = [
                            (q[0][0] + q[1][0] + q[2][0] + q[3][0]) * 0.25,
                            (q[0][1] + q[1][1] + q[2][1] + q[3][1]) * 0.25,
                        ];
                        if m[0].is_finite() && m[1].is_finite() {
                            reference::point(tree.tree(), m, t.wrap).map(f64::from)
                        } else {
                            tree.tree().mean().map(f64::from)
                        }
                    }
                }
            }
        };
        finish(t, tree_rgb(raw, tree.tree().channels()))
    }

    /// Texture colour at one USD `st`.
    fn point_colour(&self, prim: u32, st: DVec2, bilinear: bool, c: &mut Counts) -> [f64; 3] {
        let (t, tree, mip) = match self.texture(prim) {
            Ok(x) => x,
            Err(colour) => return colour,
        };
        c.lookups += 1;
        let q = to_filter(t.transform.apply(st));
        // every sampling filter loads the pyramid; the fragment filter's
        // point samples (deepest subdivision) walk the tree
        let raw = match (mip, bilinear) {
            (Some(m), true) => m.bilinear_point(q, t.wrap),
            (Some(m), false) => m.point(q, t.wrap),
            (None, _) => reference::point(tree.tree(), q, t.wrap).map(f64::from),
        };
        finish(t, tree_rgb(raw, tree.tree().channels()))
    }

    fn shaded(&self, col: [f64; 3], shade: [f64; 3]) -> [f64; 4] {
        [col[0] * shade[0], col[1] * shade[1], col[2] * shade[2], 1.0]
    }

    /// Area-based pixel (fragment, MIP and EWA filters).
    fn area_pixel(
        &self,
        s: [Sample; 4],
        x: f64,
        y: f64,
        size: f64,
        depth: u32,
        c: &mut Counts,
    ) -> [f64; 4] {
        let hits = [s[0].hit, s[1].hit, s[2].hit, s[3].hit];
        if hits.iter().all(Option::is_none) {
            return [0.0; 4];
        }
        if let [Some(a), Some(b), Some(d), Some(e)] = hits {
            let same = [b, d, e]
                .iter()
                .all(|h| h.prim == a.prim && h.chart.chart == a.chart.chart);
            if same {
                let mut st = [a.chart.st, b.chart.st, d.chart.st, e.chart.st];
                if !a.chart.periodic || unwrap_periodic(&mut st) {
                    let col = self.quad_colour(a.prim, &st, depth, c);
                    let mut sh = [0.0; 3];
                    for x in &s {
                        for (o, v) in sh.iter_mut().zip(x.shade) {
                            *o += 0.25 * v;
                        }
                    }
                    return self.shaded(col, sh);
                }
            }
        }
        if depth == 0 {
            c.subdivided += 1;
        }
        let hs = size * 0.5;
        if depth >= self.opts.max_depth {
            let m = self.trace(x + hs, y + hs, Kind::Subdivision, c);
            return match m.hit {
                Some(h) => {
                    let col = self.point_colour(h.prim, h.chart.st, false, c);
                    self.shaded(col, m.shade)
                }
                None => [0.0; 4],
            };
        }
        let t = |dx: f64, dy: f64, c: &mut Counts| self.trace(x + dx, y + dy, Kind::Subdivision, c);
        let top = t(hs, 0.0, c);
        let left = t(0.0, hs, c);
        let mid = t(hs, hs, c);
        let right = t(size, hs, c);
        let bottom = t(hs, size, c);
        let parts = [
            self.area_pixel([s[0], top, mid, left], x, y, hs, depth + 1, c),
            self.area_pixel([top, s[1], right, mid], x + hs, y, hs, depth + 1, c),
            self.area_pixel([mid, right, s[2], bottom], x + hs, y + hs, hs, depth + 1, c),
            self.area_pixel([left, mid, bottom, s[3]], x, y + hs, hs, depth + 1, c),
        ];
        let mut out = [0.0; 4];
        for p in parts {
            for (o, v) in out.iter_mut().zip(p) {
                *o += 0.25 * v;
            }
        }
        out
    }

    /// Point, bilinear and supersampled pixels.
    fn sampled_pixel(&self, px: u32, py: u32, c: &mut Counts) -> [f64; 4] {
        let (n, jitter) = match self.opts.filter {
            Filter::Supersample(n) | Filter::SupersampleBilinear(n) => (n, true),
            _ => (1, false),
        };
        let bil = matches!(
            self.opts.filter,
            Filter::Bilinear | Filter::SupersampleBilinear(_)
        );
        let mut rng = SplitMix(
            self.opts.seed
                ^ (u64::from(py) << 32 | u64::from(px)).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        let nf = f64::from(n);
        let mut out = [0.0; 4];
        for j in 0..n {
            for i in 0..n {
                let (jx, jy) = if jitter {
                    (rng.next_f64(), rng.next_f64())
                } else {
                    (0.5, 0.5)
                };
                let x = f64::from(px) + (f64::from(i) + jx) / nf;
                let y = f64::from(py) + (f64::from(j) + jy) / nf;
                let s = self.trace(x, y, Kind::Sample, c);
                if let Some(h) = s.hit {
                    let col = self.point_colour(h.prim, h.chart.st, bil, c);
                    for (o, v) in out.iter_mut().zip(self.shaded(col, s.shade)) {
                        *o += v;
                    }
                }
            }
        }
        out.map(|v| v / (nf * nf))
    }
}

fn finish(t: &TextureRef, rgb: [f64; 3]) -> [f64; 3] {
    [
        rgb[0] * t.scale[0] + t.bias[0],
        rgb[1] * t.scale[1] + t.bias[1],
        rgb[2] * t.scale[2] + t.bias[2],
    ]
}
