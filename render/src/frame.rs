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
//! still mixed at the bottom is the mean of four point samples on its 2 x 2
//! grid (at the quarters' centres). On a curved surface (not a
//! plane, not one mesh triangle) the projective weighting's homography is
//! only the first-order model of a part's map, so a part there first traces
//! its centre ray: where the quad misplaces more than δ of its area
//! ([`crate::mapping::quad_misfit`]) the part is split like a mixed one,
//! the centre ray its centre sample ([`RenderOptions::split_curved`]). Pixels
//! whose 4 corners all miss are background (0): objects thinner than a pixel
//! that fall between corner rays are missed, as in any corner-ray scheme.
//!
//! Pixel values are linear RGB, premultiplied by coverage (alpha). Without
//! lights the value is the filtered texture (times `UsdUVTexture` scale/bias)
//! or the constant diffuse colour: no shading, no shadow rays. With lights
//! ([`crate::shading`]: distant lights, sphere, rect and disk area lights,
//! the dome's ambient light) the Lambert shading factor is evaluated at
//! every traced ray hit and a pixel uses the mean over its 4 corners
//! (normal-mapped surfaces instead once per pixel or part, at its first
//! corner, with the normal map filtered over its footprint); shadow rays
//! are traced only for lights with `inputs:shadow:enable` (USD default
//! true). A part subdivided `d` times takes `1 / 4^d` of the light and
//! dome samples, its share of the pixel.
//!
//! Each effect runs only where the scene has it ([`Effects`] says which):
//! - **coverage** ([`crate::surfaces`]): a quad on a cutout or partly
//!   transparent surface gets its covered share `α` from the footprint
//!   integral; the rest of the pixel, `1 - α`, is what lies behind,
//!   rendered from **continuation rays**: the four corner rays traced on
//!   from just past their hits, forming the pixel (or part) again behind
//!   the surface, up to [`MAX_LAYERS`] surfaces deep;
//! - **emission** is added to the shaded colour, unlit;
//! - **the dome** is the background: a part whose four corners all miss
//!   gets the environment over the quad of its corner directions
//!   ([`crate::environment`]), alpha 1 (the dome is visible; without a dome
//!   a miss is 0).

use std::sync::{Arc, OnceLock};
use std::time::Instant;

use glam::DVec2;
use rayon::prelude::*;
use serde::Serialize;

use crate::camera::{Camera, Ray};
use crate::environment::Environment;
use crate::mapping::{quad_misfit, to_filter, unwrap_periodic};
use crate::scene::{Scene, Shape, TextureRef};
use crate::surfaces::{Coverage, Emission, Layer, Surface, load_surfaces, straight_rgb};
use crate::textures::{Tex, load_textures};
use crate::trace::{Hit, Tracer};
use fragtex::SharedSides;
use fragtex::Texture;
use fragtex::lookup::filter::{FilterOptions, filter_footprint, filter_footprint_shared};
use fragtex::lookup::weighting::Weighting;
use fragtex::lookup::wrap::Wrap;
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

/// Default [`RenderOptions::light_samples`]: 4 x 4 strata.
pub const DEFAULT_LIGHT_SAMPLES: u32 = 16;

/// Default [`RenderOptions::dome_samples`]: 4 x 4 strata.
pub const DEFAULT_DOME_SAMPLES: u32 = 16;

/// Deepest stack of partly covered surfaces a pixel looks through; behind
/// the last, nothing (0).
pub const MAX_LAYERS: u32 = 16;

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
    /// Stratified shadow rays (samples) per area light at each shaded
    /// point: soft shadows. At least 1; rounded down to `n x m` strata with
    /// `n = floor(sqrt)`. Default [`DEFAULT_LIGHT_SAMPLES`].
    pub light_samples: u32,
    /// Stratified, cosine-weighted occlusion rays of the dome's ambient
    /// light at each shaded point (0: unoccluded ambient). Default
    /// [`DEFAULT_DOME_SAMPLES`]; only traced when the dome casts shadows.
    pub dome_samples: u32,
    /// How a pixel's quad is weighted ([`Weighting`]). Default
    /// [`Weighting::Projective`]: the pixel's own box filter, exact for
    /// planar surfaces with affine texture mappings, whose pixel-to-texture
    /// map is the homography the corners fix. On curved surfaces the same
    /// homography is the first-order model of the true map; where even the
    /// quad is not enough (corners on different primitives or charts, a
    /// seam that does not unwrap, a pole) the pixel is subdivided as
    /// described above, and the parts are weighted the same way. The
    /// dome's background stays uniform over its lat-long quad: no surface
    /// is seen there.
    pub weighting: Weighting,
    /// Split a part on a curved surface (anything but a plane or one mesh
    /// triangle) whose quad misplaces more than δ of its area
    /// ([`crate::mapping::quad_misfit`], one centre ray a part), down to
    /// `max_depth`. Projective weighting only: the uniform weighting is the
    /// method's one-quad model as published. Default true.
    pub split_curved: bool,
    /// A whole pixel's quad takes its side `d a` from its left neighbour's
    /// lookup, which integrated it as its side `b c`
    /// ([`fragtex::lookup::shared_sides`]): the same colours to f64
    /// rounding for about half the outline's steps on anisotropic
    /// footprints. Default true; false looks every quad up alone (the
    /// side-by-side measure).
    pub shared_sides: bool,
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
            light_samples: DEFAULT_LIGHT_SAMPLES,
            dome_samples: DEFAULT_DOME_SAMPLES,
            weighting: Weighting::Projective,
            split_curved: true,
            shared_sides: true,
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
    /// Rays a region right of the frame's left edge traces for the pixel
    /// column left of it (its corners, and any rays those pixels need):
    /// they hand the region's first pixels their shared sides
    /// ([`RenderOptions::shared_sides`]), so a tile is the whole frame's
    /// pixels bit for bit. 0 for a whole frame.
    pub region_edge: u64,
    /// Extra corner and centre rays of subdivided pixels (the centre ray
    /// of a part split for curvature is counted under `probe`).
    pub subdivision: u64,
    /// Centre rays testing whether a part's quad fits a curved surface
    /// ([`crate::mapping::quad_misfit`]): one per part on a surface that is
    /// not one plane with an affine mapping.
    pub probe: u64,
    /// Centre/jittered rays of the point, bilinear and supersample filters.
    pub sample: u64,
    /// Shadow rays of distant and area lights.
    pub shadow: u64,
    /// Rays traced on behind partly covered surfaces (cutouts,
    /// transparency).
    pub continuation: u64,
    /// Occlusion rays of the dome's ambient light.
    pub ambient: u64,
}

/// Which effects ran (each only when the scene calls for it).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Effects {
    /// Lights, the dome included.
    pub lights: usize,
    pub shading: bool,
    /// Some light (or the dome) casts shadows.
    pub shadows: bool,
    /// Sphere, rect and disk lights, sampled for soft shadows.
    pub area_lights: usize,
    /// Samples per area light and shaded point (0 without area lights).
    pub light_samples: u32,
    /// A dome light lights the scene and is its background.
    pub dome: bool,
    /// The dome has a lat-long map.
    pub dome_texture: bool,
    /// Occlusion rays of the dome's ambient light per shaded point (0:
    /// unoccluded or no dome).
    pub dome_samples: u32,
    /// Some material is a cutout (coverage of the thresholded mask).
    pub cutouts: bool,
    /// Some material is partly transparent (opacity below 1).
    pub transparency: bool,
    /// Some material emits.
    pub emission: bool,
    /// Some material has a normal map.
    pub normal_maps: bool,
    /// Instances traced through their prototypes' BVHs.
    pub instances: usize,
    pub prototypes: usize,
    /// The camera is the default one framing the stage (no `Camera` prim).
    pub default_camera: bool,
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
    /// Of those, the pixels split because their quad misplaced more than δ
    /// of its area on a curved surface.
    pub pixels_curved: u64,
    /// Lookups that `filter_footprint` refused (non-finite quads), answered
    /// by a point sample instead.
    pub lookup_fallbacks: u64,
    /// Side pieces a pixel's lookup took from its left neighbour's
    /// instead of integrating them ([`RenderOptions::shared_sides`]).
    pub shared_side_pieces: u64,
    pub triangles: usize,
    pub effects: Effects,
    pub warnings: Vec<String>,
}

/// A row's tallies, and its lookups' shared sides (a row of pixels is
/// one thread's, left to right).
#[derive(Clone, Debug, Default)]
pub(crate) struct Counts {
    pub subdivision: u64,
    pub sample: u64,
    pub shadow: u64,
    pub continuation: u64,
    pub ambient: u64,
    pub lookups: u64,
    pub fragments: u64,
    pub subdivided: u64,
    pub curved: u64,
    pub probe: u64,
    pub fallbacks: u64,
    /// Pieces the row's lookups took from [`Counts::sides`].
    pub shared_pieces: u64,
    /// [`Rays::region_edge`]'s rays of the row's warm-up pixel.
    pub edge_rays: u64,
    /// The last whole-pixel lookups' sides `b c`, for the next pixel.
    pub sides: SharedSides,
}

impl Counts {
    fn add(mut self, o: Counts) -> Counts {
        self.subdivision += o.subdivision;
        self.sample += o.sample;
        self.shadow += o.shadow;
        self.continuation += o.continuation;
        self.ambient += o.ambient;
        self.lookups += o.lookups;
        self.fragments += o.fragments;
        self.subdivided += o.subdivided;
        self.curved += o.curved;
        self.probe += o.probe;
        self.fallbacks += o.fallbacks;
        self.shared_pieces += o.shared_pieces;
        self.edge_rays += o.edge_rays;
        self
    }
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct Sample {
    pub hit: Option<Hit>,
    /// The shading factor at the hit (1 unlit; unused for surfaces shaded
    /// per pixel, the normal-mapped ones).
    pub shade: [f64; 3],
}

pub(crate) struct Ctx<'a> {
    pub scene: &'a Scene,
    pub tracer: Tracer<'a>,
    pub camera: Camera,
    tex: Vec<Option<Tex>>,
    pub opts: &'a RenderOptions,
    pub lit: bool,
    /// Per prim, what its material adds ([`crate::surfaces`]).
    pub surfaces: Vec<Option<Surface>>,
    /// Some surface lets light through: shadow rays look through them.
    pub transparent: bool,
    /// The dome, if the scene has one.
    pub env: Option<Environment>,
    /// Per corner of the shared grid (area filters, scenes with
    /// transparency), the samples behind its hit, one per surface crossed:
    /// traced once, when a pixel first needs them.
    stacks: Vec<OnceLock<Vec<Sample>>>,
}

/// A pixel or a part of one: the square `[x, x + size]²` of the image at
/// subdivision `depth`, seen `layer` surfaces deep (behind partly covered
/// ones); `grid`, for a whole pixel, the indices of its four corners in
/// the shared corner grid (their continuation stacks are shared too).
#[derive(Clone, Copy, Debug)]
struct Part {
    x: f64,
    y: f64,
    size: f64,
    depth: u32,
    layer: u32,
    grid: Option<[usize; 4]>,
}

impl Part {
    /// Image positions of the corners, in the order of the samples.
    fn corners(&self) -> [(f64, f64); 4] {
        let (x, y, s) = (self.x, self.y, self.size);
        [(x, y), (x + s, y), (x + s, y + s), (x, y + s)]
    }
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
    let mipped = !matches!(opts.filter, Filter::Fragment);
    let surfaces = if scene.prims.iter().any(|p| p.material.has_extras()) {
        load_surfaces(scene, &tex, mipped, &mut stats.warnings)
    } else {
        vec![None; scene.prims.len()]
    };
    let env = scene
        .dome
        .as_ref()
        .map(|d| Environment::new(d, mipped, &mut stats.warnings));
    stats.time_s.load_textures = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let tracer = Tracer::new(scene)?;
    stats.triangles = tracer.triangle_count();
    stats.time_s.build_bvh = t1.elapsed().as_secs_f64();
    let lit = scene.is_lit();
    let area_lights = scene.lights.iter().filter(|l| l.kind.is_area()).count();
    let dome_shadows = scene.dome.as_ref().is_some_and(|d| d.shadows) && opts.dome_samples > 0;
    let mats = || scene.prims.iter().map(|p| &p.material);
    stats.effects = Effects {
        lights: scene.lights.len() + usize::from(scene.dome.is_some()),
        shading: lit,
        shadows: scene.lights.iter().any(|l| l.shadows) || dome_shadows,
        area_lights,
        light_samples: if area_lights > 0 {
            crate::shading::strata(opts.light_samples).0
                * crate::shading::strata(opts.light_samples).1
        } else {
            0
        },
        dome: scene.dome.is_some(),
        dome_texture: env.as_ref().is_some_and(|e| e.map.is_some()),
        dome_samples: if dome_shadows { opts.dome_samples } else { 0 },
        cutouts: mats().any(|m| m.is_cutout()),
        transparency: mats().any(|m| m.opacity.is_some() && !m.is_cutout()),
        emission: mats().any(|m| m.emission.is_some()),
        normal_maps: mats().any(|m| m.normal_map.is_some()),
        instances: tracer.instance_count(),
        prototypes: scene.prototypes.len(),
        default_camera: scene.default_camera,
    };
    let transparent = surfaces.iter().flatten().any(Surface::transparent);
    let area = matches!(opts.filter, Filter::Fragment | Filter::Mip | Filter::Ewa);
    let grid_len = (u64::from(x1 - x0) + 1) * (u64::from(y1 - y0) + 1);
    let stacks = if transparent && area {
        (0..grid_len).map(|_| OnceLock::new()).collect()
    } else {
        Vec::new()
    };
    let ctx = Ctx {
        scene,
        tracer,
        camera,
        tex,
        opts,
        lit,
        surfaces,
        transparent,
        env,
        stacks,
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
                                    0,
                                    &mut c,
                                )
                            })
                            .collect();
                        (row, c)
                    })
                    .collect();
                // kept row by row: one grid would copy every corner's hit again
                let mut counts = Counts::default();
                let mut grid = Vec::with_capacity(rows.len());
                for (r, c) in rows {
                    grid.push(r);
                    counts = counts.add(c);
                }
                (grid, counts, u64::from(w + 1) * u64::from(h + 1))
            } else {
                (Vec::new(), Counts::default(), 0)
            };
        // A region's first pixel of a row shares its side `d a` with the
        // pixel left of the region, as in the whole frame: that pixel is
        // rendered first, for its side `b c` alone (its corners traced, its
        // colour and tallies dropped), so a tiled render is the whole
        // frame's bit for bit.
        let warm = x0 > 0 && opts.shared_sides && opts.filter == Filter::Fragment;
        let left: Vec<Sample> = if warm {
            (0..=h)
                .into_par_iter()
                .map(|j| {
                    let x = f64::from(x0 - 1);
                    ctx.trace(
                        x,
                        f64::from(y0 + j),
                        Kind::Corner,
                        0,
                        &mut Counts::default(),
                    )
                })
                .collect()
        } else {
            Vec::new()
        };
        let tc = tc0.elapsed().as_secs_f64();
        let tp0 = Instant::now();
        let rows: Vec<(Vec<[f32; 4]>, Counts)> = (0..h)
            .into_par_iter()
            .map(|j| {
                let mut c = Counts::default();
                if warm {
                    let (j0, j1) = (j as usize, j as usize + 1);
                    let s = [left[j0], corners[j0][0], corners[j1][0], left[j1]];
                    let part = Part {
                        x: f64::from(x0 - 1),
                        y: f64::from(y0 + j),
                        size: 1.0,
                        depth: 0,
                        layer: 0,
                        grid: None,
                    };
                    let mut scratch = Counts::default();
                    ctx.area_pixel(s, part, &mut scratch);
                    c.sides = scratch.sides;
                    c.edge_rays = scratch.subdivision
                        + scratch.probe
                        + scratch.sample
                        + scratch.shadow
                        + scratch.continuation
                        + scratch.ambient;
                }
                let row = (0..w)
                    .map(|i| {
                        let (px, py) = (x0 + i, y0 + j);
                        let v = match opts.filter {
                            Filter::Fragment | Filter::Mip | Filter::Ewa => {
                                let k = |di: u32, dj: u32| {
                                    &corners[(j + dj) as usize][(i + di) as usize]
                                };
                                let s = [k(0, 0), k(1, 0), k(1, 1), k(0, 1)];
                                let id = |di: u32, dj: u32| ((j + dj) * (w + 1) + i + di) as usize;
                                let part = Part {
                                    x: f64::from(px),
                                    y: f64::from(py),
                                    size: 1.0,
                                    depth: 0,
                                    layer: 0,
                                    grid: Some([id(0, 0), id(1, 0), id(1, 1), id(0, 1)]),
                                };
                                ctx.area_pixel([*s[0], *s[1], *s[2], *s[3]], part, &mut c)
                            }
                            _ => ctx.sampled_pixel(px, py, &mut c),
                        };
                        v.map(|x| x as f32)
                    })
                    .collect();
                if let Some(p) = progress {
                    p();
                }
                c.shared_pieces = c.sides.reused_pieces();
                (row, c)
            })
            .collect();
        let mut counts = ccounts;
        let mut px = Vec::with_capacity((w * h) as usize);
        for (r, c) in rows {
            px.extend(r);
            counts = counts.add(c);
        }
        counts.edge_rays += left.len() as u64;
        (px, counts, corner_rays, tc, tp0.elapsed().as_secs_f64())
    });
    stats.time_s.corner_rays = tc;
    stats.time_s.pixels = tp;
    stats.rays = Rays {
        corner: corner_rays,
        region_edge: counts.edge_rays,
        subdivision: counts.subdivision,
        probe: counts.probe,
        sample: counts.sample,
        shadow: counts.shadow,
        continuation: counts.continuation,
        ambient: counts.ambient,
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
    stats.pixels_curved = counts.curved;
    stats.lookup_fallbacks = counts.fallbacks;
    stats.shared_side_pieces = counts.shared_pieces;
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

/// The colour's alpha (coverage of the texture's own alpha channel): 1
/// without one.
fn tree_alpha(c: [f64; 4], channels: u8) -> f64 {
    match channels {
        2 => c[1],
        4 => c[3],
        _ => 1.0,
    }
}

/// A ray parameter just past a hit at `t`, where a continuation ray starts
/// (relative, so scenes of any scale keep clear of the surface).
fn past(t: f64) -> f64 {
    t + t.abs() * 1e-9 + 1e-12
}

/// `a * (front) + (1 - a) * back` for premultiplied RGBA.
fn over(front: [f64; 4], alpha: f64, back: [f64; 4]) -> [f64; 4] {
    let mut out = [0.0; 4];
    for k in 0..4 {
        out[k] = alpha * front[k] + (1.0 - alpha) * back[k];
    }
    out
}

/// A layer's straight RGB after its scale and bias.
fn layer_rgb(l: &Layer, raw: [f64; 4]) -> [f64; 3] {
    let c = straight_rgb(raw.map(|v| v as f32), l.tex.tree().channels());
    [
        c[0] * l.scale[0] + l.bias[0],
        c[1] * l.scale[1] + l.bias[1],
        c[2] * l.scale[2] + l.bias[2],
    ]
}

impl Ctx<'_> {
    /// Trace the camera ray through `(x, y)` for a part at subdivision
    /// `depth` (its shading takes that part's share of the light samples).
    fn trace(&self, x: f64, y: f64, kind: Kind, depth: u32, c: &mut Counts) -> Sample {
        match kind {
            Kind::Subdivision => c.subdivision += 1,
            Kind::Sample => c.sample += 1,
            Kind::Corner => {}
        }
        let ray = self.camera.ray(x, y);
        self.trace_ray(&ray, depth, c)
    }

    /// The camera ray through `(x, y)` traced on past the surface it hit at
    /// `after` (a continuation ray).
    fn trace_behind(&self, x: f64, y: f64, after: &Hit, depth: u32, c: &mut Counts) -> Sample {
        c.continuation += 1;
        let mut ray = self.camera.ray(x, y);
        ray.tmin = ray.tmin.max(past(after.t));
        self.trace_ray(&ray, depth, c)
    }

    fn trace_ray(&self, ray: &Ray, depth: u32, c: &mut Counts) -> Sample {
        self.sample_of(self.tracer.closest(ray), depth, c)
    }

    /// The sample of a traced hit: its shading for a part at `depth`.
    fn sample_of(&self, hit: Option<Hit>, depth: u32, c: &mut Counts) -> Sample {
        let shade = match (&hit, self.lit) {
            (Some(h), true) if !self.shaded_per_pixel(h.prim) => {
                self.shade_at(h, h.normal, depth, c)
            }
            _ => [1.0; 3],
        };
        Sample { hit, shade }
    }

    /// Whether prim `prim` is shaded per pixel (with its filtered normal
    /// map) rather than at each traced hit.
    fn shaded_per_pixel(&self, prim: u32) -> bool {
        self.surfaces
            .get(prim as usize)
            .and_then(Option::as_ref)
            .is_some_and(|s| s.normal.is_some())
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

    /// One lookup of `tree` over a quad in texture-plane coordinates (the
    /// filter the options ask for; the budget shrinks with the part's
    /// subdivision depth), weighted as `weighting` says.
    #[allow(clippy::too_many_arguments)]
    fn lookup_q(
        &self,
        tree: &Texture,
        mip: Option<&Mip>,
        wrap: [Wrap; 2],
        q: &[[f64; 2]; 4],
        depth: u32,
        weighting: Weighting,
        c: &mut Counts,
    ) -> [f64; 4] {
        match (self.opts.filter, mip) {
            (Filter::Mip, Some(m)) => m.lookup(q, wrap),
            (Filter::Ewa, Some(m)) => fragtex::yardstick::ewa::lookup(m, q, wrap),
            _ => {
                let o = FilterOptions {
                    wrap,
                    budget: (self.opts.budget >> (2 * depth).min(31)).max(64.min(self.opts.budget)),
                    weighting,
                    ..FilterOptions::default()
                };
                // a whole pixel shares its sides with its row neighbours
                let f = if depth == 0 && self.opts.shared_sides {
                    filter_footprint_shared(q, tree, self.opts.delta, &o, &mut c.sides)
                } else {
                    filter_footprint(q, tree, self.opts.delta, &o)
                };
                match f {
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
                            reference::point(tree.tree(), m, wrap).map(f64::from)
                        } else {
                            tree.tree().mean().map(f64::from)
                        }
                    }
                }
            }
        }
    }

    /// One lookup of `tree` at a texture-plane point.
    fn lookup_point(
        &self,
        tree: &Texture,
        mip: Option<&Mip>,
        wrap: [Wrap; 2],
        q: [f64; 2],
        bilinear: bool,
    ) -> [f64; 4] {
        // every sampling filter loads the pyramid; the fragment filter's
        // point samples (deepest subdivision) walk the tree
        match (mip, bilinear) {
            (Some(m), true) => m.bilinear_point(q, wrap),
            (Some(m), false) => m.point(q, wrap),
            (None, _) => reference::point(tree.tree(), q, wrap).map(f64::from),
        }
    }

    /// Diffuse colour (after scale/bias) and the texture's own alpha over a
    /// quad of USD `st` (F1 output) on prim `prim`.
    fn diffuse_quad(
        &self,
        prim: u32,
        st: &[DVec2; 4],
        depth: u32,
        c: &mut Counts,
    ) -> ([f64; 3], f64) {
        let (t, tree, mip) = match self.texture(prim) {
            Ok(x) => x,
            Err(colour) => return (colour, 1.0),
        };
        c.lookups += 1;
        let q = st.map(|s| to_filter(t.transform.apply(s)));
        let raw = self.lookup_q(
            tree,
            mip.as_deref(),
            t.wrap,
            &q,
            depth,
            self.opts.weighting,
            c,
        );
        let ch = tree.tree().channels();
        (finish(t, tree_rgb(raw, ch)), tree_alpha(raw, ch))
    }

    /// Diffuse colour and alpha at one USD `st`.
    fn diffuse_point(
        &self,
        prim: u32,
        st: DVec2,
        bilinear: bool,
        c: &mut Counts,
    ) -> ([f64; 3], f64) {
        let (t, tree, mip) = match self.texture(prim) {
            Ok(x) => x,
            Err(colour) => return (colour, 1.0),
        };
        c.lookups += 1;
        let q = to_filter(t.transform.apply(st));
        let raw = self.lookup_point(tree, mip.as_deref(), t.wrap, q, bilinear);
        let ch = tree.tree().channels();
        (finish(t, tree_rgb(raw, ch)), tree_alpha(raw, ch))
    }

    /// A surface layer over a quad of USD `st` (raw tree colour).
    fn layer_quad(&self, l: &Layer, st: &[DVec2; 4], depth: u32, c: &mut Counts) -> [f64; 4] {
        c.lookups += 1;
        let q = st.map(|s| to_filter(l.transform.apply(s)));
        self.lookup_q(
            &l.tex,
            l.mip.as_deref(),
            l.wrap,
            &q,
            depth,
            self.opts.weighting,
            c,
        )
    }

    /// A surface layer at one USD `st` (raw tree colour).
    fn layer_point(&self, l: &Layer, st: DVec2, bilinear: bool, c: &mut Counts) -> [f64; 4] {
        c.lookups += 1;
        let q = to_filter(l.transform.apply(st));
        self.lookup_point(&l.tex, l.mip.as_deref(), l.wrap, q, bilinear)
    }

    /// The diffuse colour of a cutout whose mask is in its colour layer
    /// (`RGB = c·m`, `A = m`): `∫c·m / ∫m` after the diffuse texture's
    /// scale and bias, and `∫m`.
    fn cutout_colour(&self, prim: u32, raw: [f64; 4]) -> ([f64; 3], f64) {
        let rgb = tree_rgb(raw, 4);
        match &self.scene.prims[prim as usize].material.texture {
            Some(t) => (finish(t, rgb), raw[3]),
            None => (rgb, raw[3]),
        }
    }

    /// Colour, coverage and emission of a surface over a quad (or, `st`
    /// `None`, at the point `point_st`).
    #[allow(clippy::too_many_arguments)]
    fn surface_terms(
        &self,
        prim: u32,
        sf: &Surface,
        quad: Option<&[DVec2; 4]>,
        point_st: DVec2,
        bilinear: bool,
        depth: u32,
        c: &mut Counts,
    ) -> ([f64; 3], f64, [f64; 3]) {
        let get = |l: &Layer, c: &mut Counts| match quad {
            Some(st) => self.layer_quad(l, st, depth, c),
            None => self.layer_point(l, point_st, bilinear, c),
        };
        let (albedo, alpha) = match (&sf.cutout_colour, quad) {
            (Some(l), _) => {
                let raw = get(l, c);
                self.cutout_colour(prim, raw)
            }
            (None, Some(st)) => self.diffuse_quad(prim, st, depth, c),
            (None, None) => self.diffuse_point(prim, point_st, bilinear, c),
        };
        let coverage = match &sf.coverage {
            None => 1.0,
            Some(Coverage::Constant(v)) => *v,
            Some(Coverage::DiffuseAlpha | Coverage::CutoutAlpha) => alpha,
            Some(Coverage::Layer(l)) => get(l, c)[0],
        };
        let coverage = if coverage.is_finite() {
            coverage.clamp(0.0, 1.0)
        } else {
            1.0
        };
        let emission = match &sf.emission {
            None => [0.0; 3],
            Some(Emission::Constant(e)) => *e,
            Some(Emission::Layer(l)) => {
                let raw = get(l, c);
                layer_rgb(l, raw)
            }
        };
        (albedo, coverage, emission)
    }

    /// The tangent-space normal a normal-map layer gives (after its scale
    /// and bias, renormalised; `+Z` if it is degenerate).
    fn tangent_normal(&self, l: &Layer, raw: [f64; 4]) -> glam::DVec3 {
        let n = layer_rgb(l, raw);
        glam::DVec3::from_array(n)
            .try_normalize()
            .unwrap_or(glam::DVec3::Z)
    }

    /// The shading normal at a hit for a tangent-space normal `nt`: `nt` in
    /// the frame `(T, B, N)` of the hit (`T`, `B` its `∂P/∂s`, `∂P/∂t`
    /// made orthonormal to `N` and to each other, `B` keeping its side so
    /// mirrored charts stay right); the geometric normal where the frame is
    /// undefined or the result would face away.
    pub(crate) fn mapped_normal(&self, h: &Hit, nt: glam::DVec3) -> glam::DVec3 {
        let n = h.normal;
        let Some((ds, dt)) = self.tracer.derivatives(h) else {
            return n;
        };
        let Some(t) = (ds - n * n.dot(ds)).try_normalize() else {
            return n;
        };
        let b0 = dt - n * n.dot(dt) - t * t.dot(dt);
        let b = b0.try_normalize().unwrap_or_else(|| n.cross(t));
        match (t * nt.x + b * nt.y + n * nt.z).try_normalize() {
            Some(m) if m.dot(n) > 1e-6 => m,
            _ => n,
        }
    }

    /// The coverage of the surface at a hit (1 for opaque surfaces): what
    /// a shadow ray sees of a cutout or transparent surface.
    pub(crate) fn coverage_at(&self, h: &Hit, c: &mut Counts) -> f64 {
        let Some(sf) = self.surfaces.get(h.prim as usize).and_then(Option::as_ref) else {
            return 1.0;
        };
        if !sf.transparent() {
            return 1.0;
        }
        let st = h.chart.st;
        let a = match &sf.coverage {
            None => 1.0,
            Some(Coverage::Constant(v)) => *v,
            Some(Coverage::DiffuseAlpha) => self.diffuse_point(h.prim, st, false, c).1,
            Some(Coverage::CutoutAlpha) => match &sf.cutout_colour {
                Some(l) => self.layer_point(l, st, false, c)[3],
                None => 1.0,
            },
            Some(Coverage::Layer(l)) => self.layer_point(l, st, false, c)[0],
        };
        if a.is_finite() {
            a.clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// Texture colour over a quad of USD `st` (F1 output) on prim `prim`.
    fn quad_colour(&self, prim: u32, st: &[DVec2; 4], depth: u32, c: &mut Counts) -> [f64; 3] {
        self.diffuse_quad(prim, st, depth, c).0
    }

    /// Texture colour at one USD `st`.
    fn point_colour(&self, prim: u32, st: DVec2, bilinear: bool, c: &mut Counts) -> [f64; 3] {
        self.diffuse_point(prim, st, bilinear, c).0
    }

    fn shaded(&self, col: [f64; 3], shade: [f64; 3]) -> [f64; 4] {
        [col[0] * shade[0], col[1] * shade[1], col[2] * shade[2], 1.0]
    }

    /// The background of a part `[x, x + size]²` whose corners all miss:
    /// the dome over the quad of its corner directions (module docs), else
    /// nothing.
    fn background_quad(&self, x: f64, y: f64, size: f64, depth: u32, c: &mut Counts) -> [f64; 4] {
        let Some(env) = &self.env else {
            return [0.0; 4];
        };
        let rgb = match &env.map {
            None => env.radiance,
            Some((tex, mip)) => {
                let d = |a: f64, b: f64| self.camera.direction(a, b);
                let q = env.footprint([
                    d(x, y),
                    d(x + size, y),
                    d(x + size, y + size),
                    d(x, y + size),
                ]);
                c.lookups += 1;
                // the dome's map over the quad of the corner directions in
                // its lat-long plane (crate::environment): no plane is seen
                // through the pixel, so there is no homography to weight by
                let raw = self.lookup_q(
                    tex,
                    mip.as_deref(),
                    [Wrap::Repeat, Wrap::Clamp],
                    &q,
                    depth,
                    Weighting::Uniform,
                    c,
                );
                env.radiance_of(raw)
            }
        };
        [rgb[0], rgb[1], rgb[2], 1.0]
    }

    /// The background seen along the camera ray through `(x, y)`.
    fn background_point(&self, x: f64, y: f64, bilinear: bool, c: &mut Counts) -> [f64; 4] {
        let Some(env) = &self.env else {
            return [0.0; 4];
        };
        let rgb = match &env.map {
            None => env.radiance,
            Some((tex, mip)) => {
                c.lookups += 1;
                let q = env.point(self.camera.direction(x, y));
                let raw = self.lookup_point(
                    tex,
                    mip.as_deref(),
                    [Wrap::Repeat, Wrap::Clamp],
                    q,
                    bilinear,
                );
                env.radiance_of(raw)
            }
        };
        [rgb[0], rgb[1], rgb[2], 1.0]
    }

    /// A part whose four corners hit one chart of one prim, `st` its quad.
    fn surface_quad(
        &self,
        a: &Hit,
        s: &[Sample; 4],
        st: &[DVec2; 4],
        p: Part,
        c: &mut Counts,
    ) -> [f64; 4] {
        let depth = p.depth;
        let Some(sf) = self.surfaces[a.prim as usize].as_ref() else {
            // a plain opaque surface
            let col = self.quad_colour(a.prim, st, depth, c);
            let mut sh = [0.0; 3];
            for x in s {
                for (o, v) in sh.iter_mut().zip(x.shade) {
                    *o += 0.25 * v;
                }
            }
            return self.shaded(col, sh);
        };
        let (albedo, coverage, emission) =
            self.surface_terms(a.prim, sf, Some(st), DVec2::ZERO, false, depth, c);
        if coverage <= 0.0 {
            return self.behind_quad(s, p, c);
        }
        let sh = match (&sf.normal, self.lit) {
            (Some(l), true) => {
                // shaded once per part, at its first corner, with the
                // footprint-filtered normal
                let raw = self.layer_quad(l, st, depth, c);
                let nt = self.tangent_normal(l, raw);
                let n = self.mapped_normal(a, nt);
                self.shade_at(a, n, depth, c)
            }
            _ => {
                let mut sh = [0.0; 3];
                for x in s {
                    for (o, v) in sh.iter_mut().zip(x.shade) {
                        *o += 0.25 * v;
                    }
                }
                sh
            }
        };
        let front = [
            albedo[0] * sh[0] + emission[0],
            albedo[1] * sh[1] + emission[1],
            albedo[2] * sh[2] + emission[2],
            1.0,
        ];
        if coverage >= 1.0 {
            return front;
        }
        let back = self.behind_quad(s, p, c);
        over(front, coverage, back)
    }

    /// What lies behind a part's surface: its four corner rays traced on
    /// past their hits (for a whole pixel, its grid corners' shared
    /// stacks), the part rendered again there.
    fn behind_quad(&self, s: &[Sample; 4], p: Part, c: &mut Counts) -> [f64; 4] {
        if p.layer + 1 >= MAX_LAYERS {
            return [0.0; 4];
        }
        let at = p.corners();
        let mut b = *s;
        for k in 0..4 {
            let Some(h) = &s[k].hit else {
                continue;
            };
            b[k] = match p.grid {
                Some(g) if !self.stacks.is_empty() => {
                    let stack =
                        self.stacks[g[k]].get_or_init(|| self.stack_behind(at[k].0, at[k].1, h, c));
                    match stack.get(p.layer as usize) {
                        Some(x) => *x,
                        None => Sample {
                            hit: None,
                            shade: [1.0; 3],
                        },
                    }
                }
                _ => self.trace_behind(at[k].0, at[k].1, h, p.depth, c),
            };
        }
        self.area_pixel(
            b,
            Part {
                layer: p.layer + 1,
                ..p
            },
            c,
        )
    }

    /// The samples behind a grid corner's first hit `first`: one per
    /// surface crossed, until a miss, an opaque surface or [`MAX_LAYERS`].
    fn stack_behind(&self, x: f64, y: f64, first: &Hit, c: &mut Counts) -> Vec<Sample> {
        let mut out = Vec::new();
        let mut last = *first;
        while (out.len() as u32) + 1 < MAX_LAYERS {
            let next = self.trace_behind(x, y, &last, 0, c);
            out.push(next);
            match next.hit {
                Some(h) if self.coverage_may_be_partial(h.prim) => last = h,
                _ => break,
            }
        }
        out
    }

    /// Whether a surface can be partly covered somewhere.
    fn coverage_may_be_partial(&self, prim: u32) -> bool {
        self.surfaces
            .get(prim as usize)
            .and_then(Option::as_ref)
            .is_some_and(Surface::transparent)
    }

    /// One sample along the camera ray through `(x, y)` whose trace is `m`:
    /// the surface there (point lookups; looking through it where it is
    /// not fully covered), else the background.
    #[allow(clippy::too_many_arguments)]
    fn point_sample(
        &self,
        m: Sample,
        x: f64,
        y: f64,
        bilinear: bool,
        layer: u32,
        depth: u32,
        c: &mut Counts,
    ) -> [f64; 4] {
        let Some(h) = m.hit else {
            return self.background_point(x, y, bilinear, c);
        };
        let Some(sf) = self.surfaces[h.prim as usize].as_ref() else {
            let col = self.point_colour(h.prim, h.chart.st, bilinear, c);
            return self.shaded(col, m.shade);
        };
        let (albedo, coverage, emission) =
            self.surface_terms(h.prim, sf, None, h.chart.st, bilinear, 0, c);
        let behind = |c: &mut Counts| {
            if layer + 1 >= MAX_LAYERS {
                return [0.0; 4];
            }
            let next = self.trace_behind(x, y, &h, depth, c);
            self.point_sample(next, x, y, bilinear, layer + 1, depth, c)
        };
        if coverage <= 0.0 {
            return behind(c);
        }
        let sh = match (&sf.normal, self.lit) {
            (Some(l), true) => {
                let raw = self.layer_point(l, h.chart.st, bilinear, c);
                let nt = self.tangent_normal(l, raw);
                let n = self.mapped_normal(&h, nt);
                self.shade_at(&h, n, depth, c)
            }
            _ => m.shade,
        };
        let front = [
            albedo[0] * sh[0] + emission[0],
            albedo[1] * sh[1] + emission[1],
            albedo[2] * sh[2] + emission[2],
            1.0,
        ];
        if coverage >= 1.0 {
            return front;
        }
        over(front, coverage, behind(c))
    }

    /// Area-based pixel (fragment, MIP and EWA filters): the part `p`,
    /// its corner samples `s`.
    fn area_pixel(&self, s: [Sample; 4], p: Part, c: &mut Counts) -> [f64; 4] {
        let Part {
            x,
            y,
            size,
            depth,
            layer,
            ..
        } = p;
        let hits = [s[0].hit, s[1].hit, s[2].hit, s[3].hit];
        if hits.iter().all(Option::is_none) {
            return self.background_quad(x, y, size, depth, c);
        }
        let hs = size * 0.5;
        if let [Some(a), Some(b), Some(d), Some(e)] = hits {
            let same = [b, d, e].iter().all(|h| {
                h.prim == a.prim && h.instance == a.instance && h.chart.chart == a.chart.chart
            });
            if same {
                let mut st = [a.chart.st, b.chart.st, d.chart.st, e.chart.st];
                if !a.chart.periodic || unwrap_periodic(&mut st) {
                    if depth >= self.opts.max_depth
                        || !self.opts.split_curved
                        || self.opts.weighting == Weighting::Uniform
                        || !self.textured(a.prim)
                        || self.quad_is_exact(&[&a, &b, &d, &e])
                    {
                        return self.surface_quad(&a, &s, &st, p, c);
                    }
                    // a curved surface (or a mesh part over several
                    // triangles): one centre ray says whether the quad fits
                    c.probe += 1;
                    let centre = self.tracer.closest(&self.camera.ray(x + hs, y + hs));
                    let fits = centre.as_ref().is_some_and(|m| {
                        m.prim == a.prim
                            && m.instance == a.instance
                            && m.chart.chart == a.chart.chart
                            && quad_misfit(&st, self.unwrapped_centre(&a, &st, m))
                                <= self.opts.delta
                    });
                    if fits {
                        return self.surface_quad(&a, &s, &st, p, c);
                    }
                    if depth == 0 && layer == 0 {
                        c.curved += 1;
                    }
                    let mid = self.sample_of(centre, depth + 1, c);
                    return self.split(s, p, mid, c);
                }
            }
        }
        if depth >= self.opts.max_depth {
            if depth == 0 && layer == 0 {
                c.subdivided += 1;
            }
            // four samples on the part's 2 x 2 grid, not its centre alone:
            // an edge anywhere but on that grid's own lines is seen at the
            // resolution of one more level, and an edge on the part's
            // boundary or midlines (geometry aligned with the pixels) is
            // still exact, which the corner samples are not (they lie on
            // it). On the objects scene the silhouettes' RMSE went from
            // 0.00150 (centre alone) to 0.00105, one quad a pixel.
            let q = 0.5 * hs;
            let mut out = [0.0; 4];
            for (dx, dy) in [(q, q), (hs + q, q), (q, hs + q), (hs + q, hs + q)] {
                let m = self.trace(x + dx, y + dy, Kind::Subdivision, depth + 1, c);
                let v = self.point_sample(m, x + dx, y + dy, false, layer, depth + 1, c);
                for (o, v) in out.iter_mut().zip(v) {
                    *o += 0.25 * v;
                }
            }
            return out;
        }
        let mid = self.trace(x + hs, y + hs, Kind::Subdivision, depth + 1, c);
        self.split(s, p, mid, c)
    }

    /// Whether a part's quad is exact: its four corners on one plane with an
    /// affine mapping (a plane prim, or one mesh triangle), where the
    /// homography the corners fix is the part's true map to the texture.
    fn quad_is_exact(&self, hits: &[&Hit; 4]) -> bool {
        match self
            .scene
            .prims
            .get(hits[0].prim as usize)
            .map(|p| &p.shape)
        {
            Some(Shape::Plane { .. }) => true,
            Some(Shape::Mesh(_)) => hits.iter().all(|h| h.element == hits[0].element),
            _ => false,
        }
    }

    /// Whether prim `prim` reads any texture over its quads (its diffuse
    /// colour, or a layer of its surface: coverage, emission, normal map).
    /// An untextured prim's quad is never looked up, so never probed.
    fn textured(&self, prim: u32) -> bool {
        let p = self.scene.prims.get(prim as usize);
        p.is_some_and(|p| p.material.texture.is_some())
            || self
                .surfaces
                .get(prim as usize)
                .is_some_and(Option::is_some)
    }

    /// The centre hit's `st` in the branch of the part's unwrapped corners.
    fn unwrapped_centre(&self, a: &Hit, st: &[DVec2; 4], m: &Hit) -> DVec2 {
        let mut c = m.chart.st;
        if a.chart.periodic {
            c.x -= (c.x - st[0].x).round();
        }
        c
    }

    /// Split a part 2 x 2 (its centre sample `mid` already traced): 4 more
    /// edge-midpoint rays, the quarters rendered and averaged.
    fn split(&self, s: [Sample; 4], p: Part, mid: Sample, c: &mut Counts) -> [f64; 4] {
        let Part {
            x,
            y,
            size,
            depth,
            layer,
            ..
        } = p;
        if depth == 0 && layer == 0 {
            c.subdivided += 1;
        }
        let hs = size * 0.5;
        let t = |dx: f64, dy: f64, c: &mut Counts| {
            self.trace(x + dx, y + dy, Kind::Subdivision, depth + 1, c)
        };
        let top = t(hs, 0.0, c);
        let left = t(0.0, hs, c);
        let right = t(size, hs, c);
        let bottom = t(hs, size, c);
        let child = |x: f64, y: f64| Part {
            x,
            y,
            size: hs,
            depth: depth + 1,
            layer,
            grid: None,
        };
        let parts = [
            self.area_pixel([s[0], top, mid, left], child(x, y), c),
            self.area_pixel([top, s[1], right, mid], child(x + hs, y), c),
            self.area_pixel([mid, right, s[2], bottom], child(x + hs, y + hs), c),
            self.area_pixel([left, mid, bottom, s[3]], child(x, y + hs), c),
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
        // a sample is 1/n² of the pixel: the share of a part `log2 n` deep
        let sample_depth = n.max(1).ilog2();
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
                let s = self.trace(x, y, Kind::Sample, sample_depth, c);
                if s.hit.is_some() || self.env.is_some() {
                    let v = self.point_sample(s, x, y, bil, 0, sample_depth, c);
                    for (o, v) in out.iter_mut().zip(v) {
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
