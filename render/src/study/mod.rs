//! `fragtex study`: what accuracy costs in time, measured in one run.
//!
//! Computes the reference images — for the horizon scene
//! (`../shared/docs/horizon.md`) the exact box integral over each pixel with
//! a certified bound ([`exact_reference`]), for the curved objects scene
//! `n x n` stratified jittered samples per pixel, two seeds for the
//! self-error — then renders every
//! method of the comparison — fragtex over a sweep of δ, point and bilinear
//! supersampling, trilinear MIP, EWA, OpenImageIO (through
//! `examples/oiio_host`) and POV-Ray — and judges each frame against the
//! reference: RMSE / PSNR over all pixels, below the horizon, in a band near
//! the horizon and in a mid-distance band ([`metrics::Bands`]). It also
//! measures memory per representation and frame time against image size,
//! texture size and vector depth, times fragtex δ = 0.05 against
//! OpenImageIO aniso-16 in interleaved rounds ([`head_to_head`]), and
//! writes `results.csv`, `head_to_head.csv`, Markdown tables, SVG plots and
//! PNG crops into the output directory.
//!
//! Frame time = wall time of the ray and lookup phases (texture loading,
//! tree and MIP building excluded), fastest of up to 5 runs, at a fixed
//! thread count for every method. Numeric figures come from the pure
//! [`metrics`]; this module does the I/O and the running.

pub mod exact_reference;
pub mod head_to_head;
pub mod memory;
pub mod metrics;
pub mod oiio;
pub mod plot;
pub mod povray;
pub mod textures;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::camera::Camera;
use crate::frame::{Filter, Image, RenderOptions, Stats, render};
use crate::scene::Scene;
use fragtex::SharedSides;
use fragtex::Weighting;
use fragtex::lookup::filter::{FilterOptions, filter_footprint_shared};
use fragtex::texture::colour::ColourSpace;
use metrics::Bands;
use textures::StudyTexture;

/// What to run.
#[derive(Clone, Debug)]
pub struct StudyOptions {
    /// Output directory (figures, CSV, tables); work files go to `work/`
    /// inside it.
    pub out: PathBuf,
    /// Markdown file whose generated section (between
    /// [`BEGIN_MARK`] and [`END_MARK`]) is replaced, if given.
    pub doc: Option<PathBuf>,
    /// `examples/scenes` (horizon.usda, objects.usda and their textures).
    pub scenes: PathBuf,
    /// Horizon image size.
    pub width: u32,
    pub height: u32,
    /// Curved-scene image size.
    pub objects_size: [u32; 2],
    /// Strata per side of the objects scene's jittered reference (>= 64 for
    /// the study's claims; the horizon's reference is exact).
    pub ref_n: u32,
    /// Threads of every timed method (the reference uses all cores).
    pub threads: usize,
    pub textures: Vec<StudyTexture>,
    pub deltas: Vec<f64>,
    /// Supersampling strata per side (spp = n^2).
    pub ss: Vec<u32>,
    /// POV-Ray `(method, depth)` settings.
    pub pov: Vec<(u32, u32)>,
    pub oiio_host: Option<PathBuf>,
    pub povray: Option<PathBuf>,
    pub objects: bool,
    pub memory: bool,
    pub scaling: bool,
    pub scale_widths: Vec<u32>,
    pub scale_textures: Vec<u32>,
    /// Sizes of the photo packed to `.ftree` (tree and prefix tables) and
    /// rendered from the file under the texture cache's cap: issue 11's
    /// "no cliff" axis.
    pub scale_packed: Vec<u32>,
    pub scale_depths: Vec<u8>,
    /// Repeat a method until its frame times add up to this (at most 5 runs).
    pub min_time: f64,
    /// Rounds of the interleaved fragtex / OpenImageIO aniso-16 timing per
    /// raster texture ([`head_to_head`]; 0 skips it; it needs `oiio_host`).
    pub head_to_head_rounds: u32,
    /// The command line, for the report.
    pub command: String,
    /// Print progress to stderr.
    pub verbose: bool,
}

impl StudyOptions {
    /// The full study: 512 x 384 horizon, 64 x 64 reference, all settings.
    pub fn full(out: PathBuf) -> StudyOptions {
        StudyOptions {
            out,
            doc: None,
            scenes: PathBuf::from("examples/scenes"),
            width: 512,
            height: 384,
            objects_size: [480, 320],
            ref_n: 64,
            threads: 1,
            textures: StudyTexture::ALL.to_vec(),
            deltas: vec![1.0, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01],
            ss: vec![1, 2, 4, 8, 16],
            pov: vec![(1, 1), (1, 2), (1, 3), (2, 1), (2, 2), (2, 3), (2, 4)],
            oiio_host: None,
            povray: None,
            objects: true,
            memory: true,
            scaling: true,
            scale_widths: vec![256, 512, 1024, 2048],
            scale_textures: vec![256, 1024, 4096, 8192],
            scale_packed: vec![1024, 4096, 16384],
            scale_depths: vec![12, 14, 16, 18, 20],
            min_time: 1.0,
            head_to_head_rounds: 7,
            command: String::new(),
            verbose: true,
        }
    }

    /// A quick run (a few minutes): 128 x 96 horizon, fewer settings, the
    /// same 64 x 64 reference.
    pub fn quick(out: PathBuf) -> StudyOptions {
        StudyOptions {
            width: 128,
            height: 96,
            objects_size: [120, 80],
            textures: vec![StudyTexture::Checker, StudyTexture::Zoneplate],
            deltas: vec![1.0, 0.2, 0.05, 0.01],
            ss: vec![1, 2, 4, 8],
            pov: vec![(1, 2), (2, 2)],
            scale_widths: vec![128, 256],
            scale_textures: vec![256, 1024],
            scale_packed: vec![256, 1024],
            scale_depths: vec![12, 16],
            min_time: 0.2,
            head_to_head_rounds: 3,
            ..StudyOptions::full(out)
        }
    }
}

/// Start and end markers of the generated section of the study document.
pub const BEGIN_MARK: &str = "<!-- BEGIN fragtex study (generated: do not edit by hand) -->";
pub const END_MARK: &str = "<!-- END fragtex study -->";

/// One judged frame.
#[derive(Clone, Debug)]
pub struct Row {
    pub scene: String,
    pub texture: String,
    /// Method family (one curve of the plots).
    pub method: String,
    /// Its setting (`delta=0.05`, `spp=16`, `+AM2 +R3` ...).
    pub setting: String,
    /// Effort, rising with cost within a family (1/δ, spp, depth).
    pub effort: f64,
    pub threads: usize,
    pub width: u32,
    pub height: u32,
    /// Frame time, seconds (see the module docs).
    pub frame_s: f64,
    pub runs: u32,
    pub rmse_all: f64,
    pub rmse_below: f64,
    pub rmse_near: f64,
    pub rmse_mid: f64,
    /// `sqrt(max(0, rmse_below² − self_below²))`: the below-horizon error
    /// with the reference's own noise taken out (their errors are
    /// independent, so squares add); meaningful when the two are close.
    pub rmse_below_net: f64,
    /// Texture lookups per pixel (`NaN` where the method doesn't say).
    pub lookups_per_pixel: f64,
}

/// A reference image and its error figure: for an exact reference
/// (`exact`, the horizon scene: [`exact_reference`]) the largest certified
/// bound on `|value - box integral|` over the pixels of each band; for a
/// jittered one (the objects scene) the measured self-error (RMS of two
/// seeds / sqrt 2).
#[derive(Clone, Debug)]
pub struct Reference {
    pub scene: String,
    pub texture: String,
    /// Strata per side of a jittered reference (0 for an exact one).
    pub n: u32,
    pub exact: bool,
    pub seconds: f64,
    /// Certified bound (exact) or self-error (jittered), all pixels; then
    /// the below-horizon, near and mid bands.
    pub self_all: f64,
    pub self_below: f64,
    pub self_near: f64,
    pub self_mid: f64,
}

/// POV-Ray's placement against ours, from the `geomcheck` texture point
/// sampled at pixel centres by both.
#[derive(Clone, Debug)]
pub struct Placement {
    pub pixels: u64,
    /// Pixels where both hit the same texel.
    pub same: u64,
    /// Mean texel offset POV − ours (column, row), over pixels within 4
    /// texels of each other (wrapped).
    pub mean_offset: [f64; 2],
    /// Pixels whose texels differ by more than 4 (gross misplacement).
    pub far: u64,
}

/// Frame time against a size.
#[derive(Clone, Debug)]
pub struct ScaleRow {
    /// `image width`, `texture size`, `packed texture size` or `vector depth`.
    pub axis: String,
    pub x: f64,
    pub method: String,
    pub frame_s: f64,
    /// Extra: build seconds (texture axes) or tree bytes (vector depth).
    pub note: String,
}

/// The quad approximation on the curved scene: fragtex at rising effort
/// against the reference and against the converged quad integral.
#[derive(Clone, Debug)]
pub struct Curved {
    /// RMSE of the converged quad integral (δ = min, budget 16384) against
    /// the reference: the error of replacing the true footprint by the quad
    /// (plus silhouette handling), which no δ removes.
    pub quad_error: f64,
    /// `(δ, RMSE vs reference, RMSE vs converged quad integral)`.
    pub by_delta: Vec<(f64, f64, f64)>,
}

/// Everything measured.
#[derive(Clone, Debug, Default)]
pub struct Study {
    pub rows: Vec<Row>,
    pub references: Vec<Reference>,
    pub placement: Option<Placement>,
    pub curved: Option<Curved>,
    pub memory: Vec<memory::Footprint>,
    pub scaling: Vec<ScaleRow>,
    pub bands: Option<Bands>,
    /// The interleaved fragtex / OpenImageIO aniso-16 timing, per texture.
    pub head_to_head: Vec<head_to_head::HeadToHead>,
    pub notes: Vec<String>,
    pub seconds: f64,
}

/// A grey crop: width, height, values.
type Crop = (u32, u32, Vec<f32>);

/// A crop's label from its judged row: method, setting, near-horizon and
/// below-horizon RMSE, frame time.
fn crop_label(r: &Row) -> String {
    format!(
        "{} {}  RMSE near {:.5} below {:.5}  {:.3} s",
        r.method, r.setting, r.rmse_near, r.rmse_below, r.frame_s
    )
}

/// The raster texels the exact reference integrates: the 8-bit PNG the
/// study wrote, or for the SVG checker the raster checker's texels (the SVG
/// is exactly that pattern: squares of 1/8 tile on texel boundaries).
fn reference_texels(t: StudyTexture, file: &Path) -> Result<exact_reference::Texels, String> {
    if t == StudyTexture::CheckerSvg {
        return exact_reference::Texels::from_codes(1024, 1024, &StudyTexture::Checker.codes(1024));
    }
    let img = image::open(file)
        .map_err(|e| format!("{}: {e}", file.display()))?
        .to_luma8();
    exact_reference::Texels::from_codes(img.width(), img.height(), img.as_raw())
}

fn say(o: &StudyOptions, s: &str) {
    if o.verbose {
        eprintln!("study: {s}");
    }
}

/// Grey values of an image's first channel.
fn grey(img: &Image) -> Vec<f32> {
    img.pixels.iter().map(|p| p[0]).collect()
}

fn from_grey(v: &[f32]) -> Vec<[f32; 4]> {
    v.iter().map(|&g| [g, g, g, 1.0]).collect()
}

/// A frame's time, seconds: wall time of the ray and lookup phases (corner
/// rays and pixels; texture loading and BVH building excluded).
fn frame_time(st: &Stats) -> f64 {
    st.time_s.corner_rays + st.time_s.pixels
}

/// Render, repeated until the frame times add up to `min_time` (at most 5
/// runs); the image of the last run and the fastest frame time.
fn timed(
    scene: &Scene,
    o: &RenderOptions,
    min_time: f64,
) -> Result<(Image, Stats, f64, u32), String> {
    let (mut best, mut total, mut runs) = (f64::INFINITY, 0.0, 0);
    loop {
        let (img, st) = render(scene, o, None)?;
        let t = frame_time(&st);
        best = best.min(t);
        total += t;
        runs += 1;
        if total >= min_time || runs >= 5 {
            return Ok((img, st, best, runs));
        }
    }
}

/// The horizon scene with its texture replaced by `file` (linear data).
fn horizon_with(base: &Scene, file: &Path) -> Scene {
    let mut s = base.clone();
    for p in &mut s.prims {
        if let Some(t) = &mut p.material.texture {
            t.file = file.to_path_buf();
            t.authored = file.display().to_string();
            t.colour_space = ColourSpace::Linear;
        }
    }
    s
}

/// Where the plane `y = 0` is hit through image point `(x, y)`: horizon.md
/// texture coordinates `(u, v) = (P.x / 4, P.z / 4)`, tile units, `v` down.
fn plane_uv(cam: &Camera, x: f64, y: f64) -> Option<[f64; 2]> {
    let d = cam.direction(x, y);
    if d.y >= 0.0 {
        return None;
    }
    let t = -cam.eye.y / d.y;
    let p = cam.eye + t * d;
    Some([p.x / 4.0, p.z / 4.0])
}

/// Continuous image `y` of the plane's horizon (`D.y = 0`; the horizon
/// camera has no roll, so it is one row).
fn horizon_y(cam: &Camera) -> f64 {
    // D.y = f.y + a r.y + b u.y with r.y = 0: b = -f.y / u.y
    let b = -cam.forward.y / cam.up.y - cam.offset[1];
    0.5 * f64::from(cam.height) * (1.0 - b / cam.tan_half_h)
}

fn horizon_bands(cam: &Camera, tex_size: f64) -> Bands {
    let x = f64::from(cam.width / 2);
    let hy = horizon_y(cam);
    metrics::bands(cam.height, hy, |j| {
        let y = f64::from(j);
        let q = [
            plane_uv(cam, x, y),
            plane_uv(cam, x + 1.0, y),
            plane_uv(cam, x + 1.0, y + 1.0),
            plane_uv(cam, x, y + 1.0),
        ];
        match q {
            [Some(a), Some(b), Some(c), Some(d)] => metrics::quad_extents(&[a, b, c, d], tex_size),
            _ => [f64::INFINITY, 0.0],
        }
    })
}

struct Judge<'a> {
    reference: &'a [[f32; 4]],
    /// The reference's self-error below the horizon.
    self_below: f64,
    width: u32,
    height: u32,
    bands: Option<&'a Bands>,
    channels: usize,
}

impl Judge<'_> {
    fn row(&self, px: &[[f32; 4]], mut r: Row) -> Row {
        let e = |rows: std::ops::Range<u32>| {
            metrics::rmse(px, self.reference, self.width, rows, self.channels)
        };
        r.rmse_all = e(0..self.height);
        match self.bands {
            Some(b) => {
                r.rmse_below = e(b.below.clone());
                r.rmse_near = e(b.near.clone());
                r.rmse_mid = e(b.mid.clone());
            }
            None => {
                r.rmse_below = r.rmse_all;
                r.rmse_near = f64::NAN;
                r.rmse_mid = f64::NAN;
            }
        }
        r.rmse_below_net = (r.rmse_below.powi(2) - self.self_below.powi(2))
            .max(0.0)
            .sqrt();
        r
    }
}

fn blank_row(scene: &str, texture: &str, method: &str, setting: String, effort: f64) -> Row {
    Row {
        scene: scene.into(),
        texture: texture.into(),
        method: method.into(),
        setting,
        effort,
        threads: 1,
        width: 0,
        height: 0,
        frame_s: f64::NAN,
        runs: 0,
        rmse_all: f64::NAN,
        rmse_below: f64::NAN,
        rmse_near: f64::NAN,
        rmse_mid: f64::NAN,
        rmse_below_net: f64::NAN,
        lookups_per_pixel: f64::NAN,
    }
}

/// The renderer's methods of the sweep: (family, setting, effort, filter, δ).
/// The renderer's methods of the comparison: family, setting, effort (the
/// plots' x for sweeps), filter, delta and the fragment filter's weighting.
/// `fragtex` is the renderer's default (projective weighting);
/// `fragtex-uniform` the paper's uniform weighting over the quad, kept
/// beside it to show what the pixel's own measure changes.
type Method = (&'static str, String, f64, Filter, f64, Weighting);

fn renderer_methods(o: &StudyOptions) -> Vec<Method> {
    let mut m = Vec::new();
    for (fam, weighting) in [
        ("fragtex", Weighting::Projective),
        ("fragtex-uniform", Weighting::Uniform),
    ] {
        for &d in &o.deltas {
            m.push((
                fam,
                format!("delta={d}"),
                1.0 / d,
                Filter::Fragment,
                d,
                weighting,
            ));
        }
    }
    let m0 = Weighting::Projective;
    for &n in &o.ss {
        let spp = n * n;
        m.push((
            "supersample-point",
            format!("spp={spp}"),
            f64::from(spp),
            Filter::Supersample(n),
            0.05,
            m0,
        ));
        m.push((
            "supersample-bilinear",
            format!("spp={spp}"),
            f64::from(spp),
            Filter::SupersampleBilinear(n),
            0.05,
            m0,
        ));
    }
    m.push((
        "mip-trilinear",
        "quad extent".into(),
        1.0,
        Filter::Mip,
        0.05,
        m0,
    ));
    m.push(("ewa", "max aniso 16".into(), 1.0, Filter::Ewa, 0.05, m0));
    m
}

fn write_textures(dir: &Path, list: &[StudyTexture], size: u32) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for t in list {
        let p = dir.join(format!("{}.{}", t.slug(), t.extension()));
        if *t == StudyTexture::CheckerSvg {
            std::fs::write(&p, textures::checker_svg(size))
        } else {
            image::GrayImage::from_raw(size, size, t.codes(size))
                .ok_or_else(|| "texture buffer".to_string())?
                .save(&p)
                .map_err(std::io::Error::other)
        }
        .map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(())
}

/// A 16-bit (or 8-bit) PNG POV-Ray wrote, as linear grey from its first
/// channel.
fn read_grey(path: &Path) -> Result<Vec<f32>, String> {
    let img = image::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(img
        .to_rgb16()
        .pixels()
        .map(|p| f32::from(p.0[0]) / 65535.0)
        .collect())
}

/// Options of one study frame: `w x h`, the given filter, delta, jitter
/// seed and threads, everything else the renderer's default.
fn frame_options(
    w: u32,
    h: u32,
    filter: Filter,
    delta: f64,
    seed: u64,
    threads: Option<usize>,
) -> RenderOptions {
    RenderOptions {
        width: w,
        height: h,
        delta,
        filter,
        threads,
        seed,
        ..RenderOptions::default()
    }
}

/// [`frame_options`] with the fragment filter's weighting.
fn method_options(
    w: u32,
    h: u32,
    filter: Filter,
    delta: f64,
    weighting: Weighting,
    threads: Option<usize>,
) -> RenderOptions {
    RenderOptions {
        weighting,
        ..frame_options(w, h, filter, delta, 1, threads)
    }
}

/// The jittered box-filtered reference of a scene (the objects scene; the
/// horizon's is exact) rendered twice, with independent jitter (seeds 1 and
/// 2), and the seconds both took: the second estimate measures the first's
/// self-error.
fn references(
    scene: &Scene,
    o: &StudyOptions,
    w: u32,
    h: u32,
) -> Result<(Image, Image, f64), String> {
    let t0 = Instant::now();
    let opts = |seed| frame_options(w, h, Filter::Supersample(o.ref_n), 0.05, seed, None);
    let (r1, _) = render(scene, &opts(1), None)?;
    let (r2, _) = render(scene, &opts(2), None)?;
    Ok((r1, r2, t0.elapsed().as_secs_f64()))
}

/// Run the study. Errors: unreadable scenes, failing renders or writes.
/// Missing external tools (OpenImageIO host, POV-Ray) are skipped with a
/// note.
pub fn run(o: &StudyOptions) -> Result<Study, String> {
    let t_start = Instant::now();
    let mut study = Study::default();
    let work = o.out.join("work");
    let tex_dir = work.join("textures");
    std::fs::create_dir_all(&work).map_err(|e| format!("{}: {e}", work.display()))?;
    write_textures(&tex_dir, &o.textures, 1024)?;
    let tex_file = |t: StudyTexture| tex_dir.join(format!("{}.{}", t.slug(), t.extension()));
    let horizon = crate::scene::usd::load(&o.scenes.join("horizon.usda"))?;
    let (w, h) = (o.width, o.height);
    let cam = Camera::from_usd(&horizon.camera, w, h)?;
    let bands = horizon_bands(&cam, 1024.0);
    say(
        o,
        &format!(
            "horizon {w}x{h}: horizon at y = {:.3}; below rows {:?}, near {:?}, mid {:?}",
            bands.horizon_y, bands.below, bands.near, bands.mid
        ),
    );
    study.bands = Some(bands.clone());
    let hfov = cam.fov_deg()[0];
    let crops_of = |px: &[f32]| -> (u32, u32, Vec<f32>) {
        // the near-horizon band and as many rows again below it, the middle
        // half of the width
        let (x0, x1) = (w / 4, 3 * w / 4);
        let y0 = bands.near.start.saturating_sub(2);
        let y1 = (bands.near.start + 2 * (bands.near.end - bands.near.start) + 2).min(h);
        let mut v = Vec::new();
        for y in y0..y1 {
            for x in x0..x1 {
                v.push(px[(y * w + x) as usize]);
            }
        }
        (x1 - x0, y1 - y0, v)
    };
    // one crop a row, magnified (nearest) to about 1000-1600 px wide
    let zoom = (1024 / (3 * w / 4 - w / 4).max(1)).clamp(1, 64);
    // the two weightings side by side: the near-horizon band alone (and a
    // row either side), the middle eighth of the width, magnified further
    let near_of = |px: &[f32]| -> (u32, u32, Vec<f32>) {
        let (x0, x1) = (7 * w / 16, 9 * w / 16);
        let y0 = bands.near.start.saturating_sub(1);
        let y1 = (bands.near.end + 1).min(h);
        let mut v = Vec::new();
        for y in y0..y1 {
            for x in x0..x1 {
                v.push(px[(y * w + x) as usize]);
            }
        }
        (x1 - x0, y1 - y0, v)
    };
    let near_zoom = (1024 / (w / 8).max(1)).clamp(1, 64);

    for &t in &o.textures {
        let slug = t.slug();
        let scene = horizon_with(&horizon, &tex_file(t));
        say(o, &format!("{slug}: exact reference"));
        let t0 = Instant::now();
        let ex = exact_reference::exact_reference(
            &cam,
            &reference_texels(t, &tex_file(t))?,
            &exact_reference::ExactOptions::default(),
        )?;
        let secs = t0.elapsed().as_secs_f64();
        let ref_grey = ex.grey_f32();
        let ref_px = from_grey(&ref_grey);
        let rf = Reference {
            scene: "horizon".into(),
            texture: slug.into(),
            n: 0,
            exact: true,
            seconds: secs,
            self_all: ex.max_bound(0..h),
            self_below: ex.max_bound(bands.below.clone()),
            self_near: ex.max_bound(bands.near.clone()),
            self_mid: ex.max_bound(bands.mid.clone()),
        };
        say(
            o,
            &format!(
                "{slug}: exact reference in {secs:.1} s; certified bound all {:.2e} below {:.2e} near {:.2e} mid {:.2e}",
                rf.self_all, rf.self_below, rf.self_near, rf.self_mid
            ),
        );
        study.references.push(rf);
        let judge = Judge {
            reference: &ref_px,
            // a worst-case bound, not independent noise: nothing to net out
            self_below: 0.0,
            width: w,
            height: h,
            bands: Some(&bands),
            channels: 1,
        };
        // crops with the index of their judged row, labelled once judged
        let mut crops: Vec<(Option<usize>, Crop)> = vec![(None, crops_of(&ref_grey))];
        let mut weightings: Vec<(Option<usize>, Crop)> = vec![(None, near_of(&ref_grey))];
        for (fam, setting, effort, filter, delta, weighting) in renderer_methods(o) {
            let (img, st, frame, runs) = timed(
                &scene,
                &method_options(w, h, filter, delta, weighting, Some(o.threads)),
                o.min_time,
            )?;
            let mut r = blank_row("horizon", slug, fam, setting.clone(), effort);
            r.threads = st.threads;
            r.width = w;
            r.height = h;
            r.frame_s = frame;
            r.runs = runs;
            r.lookups_per_pixel = st.lookups as f64 / f64::from(w * h);
            let r = judge.row(&img.pixels, r);
            say(
                o,
                &format!(
                    "{slug}: {fam} {setting}: {frame:.4} s, RMSE below {:.5} near {:.5} mid {:.5}",
                    r.rmse_below, r.rmse_near, r.rmse_mid
                ),
            );
            let keep = matches!(
                (fam, setting.as_str()),
                ("fragtex" | "fragtex-uniform", "delta=0.05")
                    | ("mip-trilinear", _)
                    | ("ewa", _)
                    | ("supersample-bilinear", "spp=16")
            );
            if keep {
                crops.push((Some(study.rows.len()), crops_of(&grey(&img))));
            }
            if fam.starts_with("fragtex") && setting == "delta=0.05" {
                weightings.push((Some(study.rows.len()), near_of(&grey(&img))));
            }
            study.rows.push(r);
        }
        // OpenImageIO and POV-Ray read rasters: the SVG checker is skipped
        if t != StudyTexture::CheckerSvg {
            if let Some(host) = &o.oiio_host {
                let dir = work.join("oiio");
                std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
                match oiio::run(host, slug, &tex_file(t), w, h, 3, &oiio::MODES, &dir) {
                    Ok(frames) => {
                        for f in frames {
                            let px = from_grey(&f.pixels);
                            let mut r = blank_row(
                                "horizon",
                                slug,
                                &f.mode,
                                "aniso 16 / trilinear".into(),
                                1.0,
                            );
                            r.setting = if f.mode.contains("aniso") {
                                "MipModeAniso, 16".into()
                            } else {
                                "MipModeTrilinear".into()
                            };
                            r.width = w;
                            r.height = h;
                            r.frame_s = f.wall_s;
                            r.runs = 3;
                            r.lookups_per_pixel = 1.0;
                            let r = judge.row(&px, r);
                            say(
                                o,
                                &format!(
                                    "{slug}: {} {:.4} s, RMSE below {:.5}",
                                    f.mode, f.wall_s, r.rmse_below
                                ),
                            );
                            if f.mode.contains("aniso") {
                                crops.push((Some(study.rows.len()), crops_of(&f.pixels)));
                            }
                            study.rows.push(r);
                        }
                    }
                    Err(e) => study.notes.push(format!("OpenImageIO host on {slug}: {e}")),
                }
            }
            if let Some(pov) = &o.povray {
                let dir = work.join("povray");
                std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
                let file = dir.join(format!("{slug}.pov"));
                let texname = tex_file(t).canonicalize().map_err(|e| e.to_string())?;
                std::fs::write(
                    &file,
                    povray::scene(
                        &texname.display().to_string(),
                        hfov,
                        f64::from(w) / f64::from(h),
                    ),
                )
                .map_err(|e| format!("{}: {e}", file.display()))?;
                for &(m, d) in &o.pov {
                    let out = dir.join(format!("{slug}_am{m}_r{d}.png"));
                    match povray::render(pov, &file, &out, w, h, Some((m, d)), o.threads) {
                        Ok(run) => {
                            let g = read_grey(&out)?;
                            let mut r = blank_row(
                                "horizon",
                                slug,
                                if m == 1 { "povray-am1" } else { "povray-am2" },
                                format!("+A0.0 +AM{m} +R{d}"),
                                f64::from(d),
                            );
                            r.width = w;
                            r.height = h;
                            r.frame_s = run.trace_s;
                            r.runs = 1;
                            r.lookups_per_pixel = run.samples_per_pixel;
                            let r = judge.row(&from_grey(&g), r);
                            say(
                                o,
                                &format!(
                                    "{slug}: povray AM{m} R{d}: {:.3} s, {:.1} spp, RMSE below {:.5}",
                                    run.trace_s, run.samples_per_pixel, r.rmse_below
                                ),
                            );
                            if m == 2 && d == 2 {
                                crops.push((Some(study.rows.len()), crops_of(&g)));
                            }
                            study.rows.push(r);
                        }
                        Err(e) => {
                            study.notes.push(format!("POV-Ray on {slug}: {e}"));
                            break;
                        }
                    }
                }
            }
        }
        let label = |list: Vec<(Option<usize>, Crop)>| -> Vec<plot::LabelledCrop> {
            list.into_iter()
                .map(|(row, (cw, ch, px))| plot::LabelledCrop {
                    label: row
                        .and_then(|k| study.rows.get(k))
                        .map_or_else(|| format!("exact reference  {secs:.1} s"), crop_label),
                    w: cw,
                    h: ch,
                    px,
                })
                .collect()
        };
        plot::crops_png(
            &o.out.join(format!("crops_{slug}.png")),
            &label(crops),
            zoom,
        )?;
        // under each method its error against the exact reference, 20x,
        // about mid-grey: the weightings differ by less than grey levels show
        let reference_near = weightings[0].1.2.clone();
        let mut figure = Vec::new();
        for c in label(weightings) {
            let diff = (!c.label.starts_with("exact")).then(|| plot::LabelledCrop {
                label: format!("error x20: {}", c.label.split("  ").next().unwrap_or("")),
                w: c.w,
                h: c.h,
                px: c
                    .px
                    .iter()
                    .zip(&reference_near)
                    .map(|(v, r)| (0.5 + 20.0 * (v - r)).clamp(0.0, 1.0))
                    .collect(),
            });
            figure.push(c);
            figure.extend(diff);
        }
        plot::crops_png(
            &o.out.join(format!("weighting_{slug}.png")),
            &figure,
            near_zoom,
        )?;
    }

    if let Some(host) = &o.oiio_host {
        say(
            o,
            "head to head: fragtex delta=0.05 against OpenImageIO aniso-16",
        );
        study.head_to_head = head_to_head::run(
            o,
            host,
            &horizon,
            tex_file,
            &work.join("head_to_head"),
            &mut study.notes,
        )?;
    }
    if let Some(pov) = &o.povray {
        match placement(o, pov, &cam, hfov, &work) {
            Ok(p) => study.placement = Some(p),
            Err(e) => study.notes.push(format!("POV-Ray placement check: {e}")),
        }
    }
    if o.objects {
        say(o, "objects scene");
        study.curved = Some(objects(o, &mut study.rows, &mut study.references)?);
    }
    if o.memory {
        say(o, "memory");
        study.memory = memory_table(o, &tex_dir)?;
    }
    if o.scaling {
        say(o, "scaling");
        study.scaling = scaling(o, &horizon, &work)?;
    }
    study.seconds = t_start.elapsed().as_secs_f64();
    write_outputs(o, &study)?;
    Ok(study)
}

/// POV-Ray and our point renderer both sample `geomcheck.png` at pixel
/// centres: compare which texel each pixel got.
fn placement(
    o: &StudyOptions,
    pov: &Path,
    cam: &Camera,
    hfov: f64,
    work: &Path,
) -> Result<Placement, String> {
    let (w, h) = (o.width, o.height);
    let dir = work.join("povray");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let tex = o
        .scenes
        .join("textures/geomcheck.png")
        .canonicalize()
        .map_err(|e| format!("geomcheck.png: {e}"))?;
    let file = dir.join("geomcheck.pov");
    std::fs::write(
        &file,
        povray::scene(
            &tex.display().to_string(),
            hfov,
            f64::from(w) / f64::from(h),
        ),
    )
    .map_err(|e| format!("{}: {e}", file.display()))?;
    let out = dir.join("geomcheck.png");
    povray::render(pov, &file, &out, w, h, None, 1)?;
    let img = image::open(&out)
        .map_err(|e| format!("{}: {e}", out.display()))?
        .to_rgb16();
    let decode = |r: u16, g: u16, b: u16| {
        let c = |v: u16| (f64::from(v) / 257.0).round() as i64;
        let (r, g, b) = (c(r), c(g), c(b));
        [r + 256 * (b % 16), g + 256 * (b / 16)]
    };
    let mut p = Placement {
        pixels: 0,
        same: 0,
        mean_offset: [0.0; 2],
        far: 0,
    };
    let mut near = 0u64;
    let first = horizon_y(cam).ceil() as u32;
    for j in first..h {
        for i in 0..w {
            let Some(uv) = plane_uv(cam, f64::from(i) + 0.5, f64::from(j) + 0.5) else {
                continue;
            };
            let ours = [
                ((uv[0] * 1024.0).floor() as i64).rem_euclid(1024),
                ((uv[1] * 1024.0).floor() as i64).rem_euclid(1024),
            ];
            let q = img.get_pixel(i, j).0;
            let theirs = decode(q[0], q[1], q[2]);
            p.pixels += 1;
            let d = [0, 1].map(|k| (theirs[k] - ours[k] + 512).rem_euclid(1024) - 512);
            if d == [0, 0] {
                p.same += 1;
            }
            if d[0].abs() <= 4 && d[1].abs() <= 4 {
                near += 1;
                p.mean_offset[0] += d[0] as f64;
                p.mean_offset[1] += d[1] as f64;
            } else {
                p.far += 1;
            }
        }
    }
    if near > 0 {
        p.mean_offset = p.mean_offset.map(|v| v / near as f64);
    }
    say(
        o,
        &format!(
            "POV-Ray placement: {} of {} pixels hit our texel; mean offset {:?}; {} far off",
            p.same, p.pixels, p.mean_offset, p.far
        ),
    );
    Ok(p)
}

/// The curved objects scene: the renderer's methods against its reference,
/// and the quad approximation's error against the fragment error.
fn objects(
    o: &StudyOptions,
    rows: &mut Vec<Row>,
    refs: &mut Vec<Reference>,
) -> Result<Curved, String> {
    let scene = crate::scene::usd::load(&o.scenes.join("objects.usda"))?;
    let [w, h] = o.objects_size;
    let ro = |filter: Filter, delta: f64, seed: u64, threads: Option<usize>| {
        frame_options(w, h, filter, delta, seed, threads)
    };
    let (r1, r2, secs) = references(&scene, o, w, h)?;
    let se = metrics::self_error(&r1.pixels, &r2.pixels, w, 0..h, 3);
    refs.push(Reference {
        scene: "objects".into(),
        texture: "grid".into(),
        n: o.ref_n,
        exact: false,
        seconds: secs,
        self_all: se,
        self_below: se,
        self_near: f64::NAN,
        self_mid: f64::NAN,
    });
    say(o, &format!("objects: reference self-error {se:.6}"));
    let judge = Judge {
        reference: &r1.pixels,
        self_below: se,
        width: w,
        height: h,
        bands: None,
        channels: 3,
    };
    // one timed, judged row of the objects table, and its image
    let judged = |fam: &str, setting: &str, effort: f64, opts: &RenderOptions| {
        let (img, st, frame, runs) = timed(&scene, opts, o.min_time)?;
        let mut r = blank_row("objects", "grid", fam, setting.to_string(), effort);
        r.threads = st.threads;
        r.width = w;
        r.height = h;
        r.frame_s = frame;
        r.runs = runs;
        r.lookups_per_pixel = st.lookups as f64 / f64::from(w * h);
        let r = judge.row(&img.pixels, r);
        say(
            o,
            &format!(
                "objects: {fam} {setting}: {frame:.4} s, RMSE {:.5}",
                r.rmse_all
            ),
        );
        Ok::<_, String>((r, img))
    };
    let mut frag_imgs = Vec::new();
    for (fam, setting, effort, filter, delta, weighting) in renderer_methods(o) {
        let opts = method_options(w, h, filter, delta, weighting, Some(o.threads));
        let (r, img) = judged(fam, &setting, effort, &opts)?;
        if fam == "fragtex" {
            frag_imgs.push((delta, img));
        }
        rows.push(r);
    }
    // the projective weighting with one quad a pixel (no curvature split):
    // what the split buys, side by side
    let one_quad = RenderOptions {
        split_curved: false,
        ..method_options(
            w,
            h,
            Filter::Fragment,
            0.05,
            Weighting::Projective,
            Some(o.threads),
        )
    };
    rows.push(judged("fragtex-one-quad", "delta=0.05", 20.0, &one_quad)?.0);
    let dmin = o.deltas.iter().copied().fold(f64::INFINITY, f64::min);
    let conv = RenderOptions {
        budget: 16384,
        ..ro(Filter::Fragment, dmin, 1, None)
    };
    let (c, _) = render(&scene, &conv, None)?;
    let quad_error = metrics::rmse(&c.pixels, &r1.pixels, w, 0..h, 3);
    let by_delta = frag_imgs
        .iter()
        .map(|(d, img)| {
            (
                *d,
                metrics::rmse(&img.pixels, &r1.pixels, w, 0..h, 3),
                metrics::rmse(&img.pixels, &c.pixels, w, 0..h, 3),
            )
        })
        .collect();
    Ok(Curved {
        quad_error,
        by_delta,
    })
}

fn memory_table(o: &StudyOptions, tex_dir: &Path) -> Result<Vec<memory::Footprint>, String> {
    let mut out = Vec::new();
    for t in [
        StudyTexture::Checker,
        StudyTexture::Zoneplate,
        StudyTexture::Photo,
    ] {
        let p = tex_dir.join(format!("{}.png", t.slug()));
        if !p.exists() {
            write_textures(tex_dir, &[t], 1024)?;
        }
        let tree = fragtex::load::load_texture(
            &p,
            &fragtex::load::LoadOptions {
                colour_space: ColourSpace::Linear,
                vector_depth: None,
            },
            None,
        )
        .map_err(|e| e.to_string())?;
        out.push(memory::footprint(t.slug(), &tree, 1024, 1024, 1));
    }
    let vt = textures::vector_texture();
    for &d in &o
        .scale_depths
        .iter()
        .copied()
        .chain([12u8, 14, 16, 18, 20])
        .collect::<std::collections::BTreeSet<u8>>()
    {
        let tree = fragtex::Texture::new(
            fragtex::build_vector_tree(&vt, d, None).map_err(|e| e.to_string())?,
        );
        let side = 1u64 << d;
        out.push(memory::footprint(
            &format!("vector depth {d}"),
            &tree,
            side,
            side,
            1,
        ));
    }
    Ok(out)
}

/// Fragment-filter frame time of the horizon scene over a tree directly
/// (corner rays on the plane, one `filter_footprint` per pixel wholly below
/// the horizon, one thread): for trees the renderer can't load at a chosen
/// depth (vector textures).
fn horizon_lookups(cam: &Camera, tree: &fragtex::Texture, delta: f64) -> Result<f64, String> {
    let first = horizon_y(cam).ceil() as u32;
    let (w, h) = (cam.width, cam.height);
    let t0 = Instant::now();
    let opts = FilterOptions::default();
    let mut row_prev: Vec<[f64; 2]> = (0..=w)
        .filter_map(|i| plane_uv(cam, f64::from(i), f64::from(first)))
        .collect();
    let mut acc = 0.0f64;
    for j in first..h {
        let row: Vec<[f64; 2]> = (0..=w)
            .filter_map(|i| plane_uv(cam, f64::from(i), f64::from(j + 1)))
            .collect();
        if row.len() != (w + 1) as usize || row_prev.len() != (w + 1) as usize {
            return Err("horizon corner rays missed the plane".into());
        }
        // the renderer's way: a row's pixels share their sides
        let mut sides = SharedSides::new();
        for i in 0..w as usize {
            let q = [row_prev[i], row_prev[i + 1], row[i + 1], row[i]];
            acc += f64::from(
                filter_footprint_shared(&q, tree, delta, &opts, &mut sides)
                    .map_err(|e| e.to_string())?
                    .colour[0],
            );
        }
        row_prev = row;
    }
    std::hint::black_box(acc);
    Ok(t0.elapsed().as_secs_f64())
}

fn scaling(o: &StudyOptions, horizon: &Scene, work: &Path) -> Result<Vec<ScaleRow>, String> {
    let mut out = Vec::new();
    let methods = [
        ("fragtex delta=0.05", Filter::Fragment),
        ("mip-trilinear", Filter::Mip),
        ("ewa", Filter::Ewa),
        (
            "supersample-bilinear spp=16",
            Filter::SupersampleBilinear(4),
        ),
    ];
    let dir = work.join("scaling");
    write_textures(&dir, &[StudyTexture::Checker], 1024)?;
    let checker = horizon_with(horizon, &dir.join("checker.png"));
    for &sw in &o.scale_widths {
        let sh = sw * 3 / 4;
        for (name, f) in methods {
            let ro = RenderOptions {
                width: sw,
                height: sh,
                filter: f,
                threads: Some(o.threads),
                ..RenderOptions::default()
            };
            let (_, _, frame, _) = timed(&checker, &ro, o.min_time)?;
            say(o, &format!("scaling: width {sw}: {name} {frame:.4} s"));
            out.push(ScaleRow {
                axis: "image width".into(),
                x: f64::from(sw),
                method: name.into(),
                frame_s: frame,
                note: String::new(),
            });
        }
        if let Some(host) = &o.oiio_host {
            let d = dir.join(format!("oiio_{sw}"));
            std::fs::create_dir_all(&d).map_err(|e| e.to_string())?;
            if let Ok(frames) = oiio::run(
                host,
                "checker",
                &dir.join("checker.png"),
                sw,
                sh,
                1,
                &oiio::MODES,
                &d,
            ) {
                for f in frames {
                    out.push(ScaleRow {
                        axis: "image width".into(),
                        x: f64::from(sw),
                        method: f.mode,
                        frame_s: f.wall_s,
                        note: String::new(),
                    });
                }
            }
        }
    }
    for &ts in &o.scale_textures {
        let p = dir.join(format!("photo_{ts}.png"));
        image::GrayImage::from_raw(ts, ts, StudyTexture::Photo.codes(ts))
            .ok_or("texture buffer")?
            .save(&p)
            .map_err(|e| format!("{}: {e}", p.display()))?;
        let scene = horizon_with(horizon, &p);
        for (name, f) in methods {
            let ro = RenderOptions {
                width: o.width,
                height: o.height,
                filter: f,
                threads: Some(o.threads),
                ..RenderOptions::default()
            };
            let (_, st, frame, _) = timed(&scene, &ro, o.min_time)?;
            say(
                o,
                &format!(
                    "scaling: photo {ts}^2: {name} {frame:.4} s (load + build {:.2} s)",
                    st.time_s.load_textures
                ),
            );
            out.push(ScaleRow {
                axis: "texture size".into(),
                x: f64::from(ts),
                method: name.into(),
                frame_s: frame,
                note: format!("load+build {:.2} s", st.time_s.load_textures),
            });
        }
        if let Some(host) = &o.oiio_host {
            let d = dir.join(format!("oiio_t{ts}"));
            std::fs::create_dir_all(&d).map_err(|e| e.to_string())?;
            if let Ok(frames) = oiio::run(host, "photo", &p, o.width, o.height, 1, &oiio::MODES, &d)
            {
                for f in frames {
                    out.push(ScaleRow {
                        axis: "texture size".into(),
                        x: f64::from(ts),
                        method: f.mode,
                        frame_s: f.wall_s,
                        note: String::new(),
                    });
                }
            }
        }
        // its built tree would otherwise stay in the cache, under the cap
        // the packed sizes below are rendered with (before the file goes:
        // the cache knows it by its canonical path)
        fragtex::texture::cache::TextureCache::global().invalidate(&p);
        let _ = std::fs::remove_file(&p);
    }
    out.extend(packed_scaling(o, horizon, &dir)?);
    let cam = Camera::from_usd(&horizon.camera, o.width, o.height)?;
    let vt = textures::vector_texture();
    for &d in &o.scale_depths {
        let t0 = Instant::now();
        let tree = fragtex::Texture::new(
            fragtex::build_vector_tree(&vt, d, None).map_err(|e| e.to_string())?,
        );
        let build = t0.elapsed().as_secs_f64();
        let frame = horizon_lookups(&cam, &tree, 0.05)?;
        say(
            o,
            &format!(
                "scaling: vector depth {d}: {frame:.4} s ({} bytes, build {build:.2} s)",
                tree.bytes()
            ),
        );
        out.push(ScaleRow {
            axis: "vector depth".into(),
            x: f64::from(d),
            method: "fragtex delta=0.05 (lookups only)".into(),
            frame_s: frame,
            note: format!("{} tree bytes, build {build:.2} s", tree.bytes()),
        });
    }
    Ok(out)
}

/// Issue 11's "no cliff" axis: the photo at each of `o.scale_packed`,
/// built from its texel function (never held as texels), packed to
/// `.ftree` with its prefix tables, then rendered from the file by fragtex
/// (δ = 0.05, the renderer's default weighting) through the process's
/// texture cache under its cap (1 GiB by default): the file is mapped, the
/// pages a frame touches are what it holds, and past the cap the least
/// recently used are dropped. The note gives the file's size, the open
/// (validation) time, what the cache holds after the frame and what it
/// evicted during it, and the frame
/// against the first size's.
fn packed_scaling(o: &StudyOptions, horizon: &Scene, dir: &Path) -> Result<Vec<ScaleRow>, String> {
    use fragtex::packed::{Encoding, save};
    use fragtex::texture::cache::TextureCache;
    use fragtex::texture::prefix_tables::DEFAULT_PREFIX_BYTES;
    let cache = TextureCache::global();
    let mut out = Vec::new();
    let mut first: Option<(u32, f64)> = None;
    for &ts in &o.scale_packed {
        let p = dir.join(format!("photo_{ts}.ftree"));
        let t0 = Instant::now();
        {
            let code = |x, y| StudyTexture::Photo.code(x, y, ts);
            let tree = fragtex::texture::raster::build_tree_from_fn(
                ts,
                ts,
                1,
                |x, y| [f32::from(code(x, y)) / 255.0, 0.0, 0.0, 0.0],
                None,
            )
            .map_err(|e| format!("photo {ts}^2: {e}"))?;
            let texture = fragtex::Texture::new(tree).with_prefix_tables(DEFAULT_PREFIX_BYTES);
            save(&texture, Encoding::Linear, &p).map_err(|e| format!("{}: {e}", p.display()))?;
        }
        let pack_s = t0.elapsed().as_secs_f64();
        let file_mb = std::fs::metadata(&p).map_err(|e| e.to_string())?.len() as f64 / 1e6;
        let before = cache.stats();
        let scene = horizon_with(horizon, &p);
        let ro = RenderOptions {
            width: o.width,
            height: o.height,
            filter: Filter::Fragment,
            threads: Some(o.threads),
            ..RenderOptions::default()
        };
        let rendered = timed(&scene, &ro, o.min_time);
        cache.trim();
        let after = cache.stats();
        // the file's pages go with its entry; the cache would keep the
        // deleted file mapped until evicted
        cache.invalidate(&p);
        let _ = std::fs::remove_file(&p);
        let (_, _, frame, _) = rendered?;
        let (x0, f0) = *first.get_or_insert((ts, frame));
        let note = format!(
            "{file_mb:.1} MB file, pack {pack_s:.1} s, open {:.1} s; cache cap {} MiB, {:.0} MB resident after the frame, {:.0} MB evicted; {:.2}x the {x0}^2 frame",
            after.load_seconds - before.load_seconds,
            after.max_bytes >> 20,
            after.resident_bytes as f64 / 1e6,
            (after.evicted_bytes - before.evicted_bytes) as f64 / 1e6,
            frame / f0,
        );
        say(
            o,
            &format!("scaling: packed photo {ts}^2: {frame:.4} s ({note})"),
        );
        out.push(ScaleRow {
            axis: "packed texture size".into(),
            x: f64::from(ts),
            method: "fragtex delta=0.05 (.ftree)".into(),
            frame_s: frame,
            note,
        });
    }
    Ok(out)
}

fn f(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else {
        format!("{v:.6}")
    }
}

fn csv(study: &Study) -> String {
    let mut s = String::from(
        "scene,texture,method,setting,effort,threads,width,height,frame_s,runs,rmse_all,psnr_all,rmse_below,psnr_below,rmse_near,rmse_mid,rmse_below_net,lookups_per_pixel\n",
    );
    for r in &study.rows {
        let _ = writeln!(
            s,
            "{},{},{},\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.scene,
            r.texture,
            r.method,
            r.setting,
            r.effort,
            r.threads,
            r.width,
            r.height,
            f(r.frame_s),
            r.runs,
            f(r.rmse_all),
            f(metrics::psnr(r.rmse_all)),
            f(r.rmse_below),
            f(metrics::psnr(r.rmse_below)),
            f(r.rmse_near),
            f(r.rmse_mid),
            f(r.rmse_below_net),
            f(r.lookups_per_pixel)
        );
    }
    s
}

fn cell(v: f64, d: usize) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        format!("{v:.d$}")
    }
}

/// The generated Markdown: tables and figure links.
pub fn markdown(o: &StudyOptions, study: &Study) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "Command: `{}`  ", o.command);
    let _ = writeln!(m, "Machine: {}  ", machine());
    let _ = writeln!(
        m,
        "Horizon image {}x{}, exact reference (certified bound below); objects reference {}x{} stratified samples per pixel; every timed method on {} thread(s); whole run {:.0} s.\n",
        o.width, o.height, o.ref_n, o.ref_n, o.threads, study.seconds
    );
    if let Some(b) = &study.bands {
        let _ = writeln!(
            m,
            "Rows (horizon at y = {:.2}): below the horizon {}..{}, near-horizon band {}..{}, mid band {}..{} (footprint anisotropy 2 to 4).\n",
            b.horizon_y,
            b.below.start,
            b.below.end,
            b.near.start,
            b.near.end,
            b.mid.start,
            b.mid.end
        );
    }
    m.push_str("### References\n\nError of the reference itself: for an exact one the largest certified bound on |value − box integral| in the band, for a jittered one the self-error (RMS of two seeds / √2).\n\n| scene | texture | strata | seconds | reference error | all | below | near | mid |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in &study.references {
        let (strata, kind) = if r.exact {
            ("exact".to_string(), "certified bound")
        } else {
            (format!("{0}x{0}", r.n), "self-error")
        };
        // bounds span 0 to ~1e-3: scientific; self-errors as before
        let fig = |v: f64| {
            if r.exact && v.is_finite() {
                format!("{v:.1e}")
            } else {
                cell(v, 6)
            }
        };
        let _ = writeln!(
            m,
            "| {} | {} | {} | {:.1} | {} | {} | {} | {} | {} |",
            r.scene,
            r.texture,
            strata,
            r.seconds,
            kind,
            fig(r.self_all),
            fig(r.self_below),
            fig(r.self_near),
            fig(r.self_mid)
        );
    }
    let mut keys: Vec<(String, String)> = study
        .rows
        .iter()
        .map(|r| (r.scene.clone(), r.texture.clone()))
        .collect();
    keys.dedup();
    for (scene, tex) in &keys {
        let _ = writeln!(m, "\n### {scene}, {tex}\n");
        let _ = writeln!(
            m,
            "![error against time, {scene} {tex}](study/error_time_{scene}_{tex}.svg)\n"
        );
        if scene == "horizon" {
            let _ = writeln!(
                m,
                "![crops near the horizon, {tex}](study/crops_{tex}.png)\n\n\
                 ![the two weightings in the near-horizon band, {tex}](study/weighting_{tex}.png)\n"
            );
        }
        m.push_str("| method | setting | frame s | RMSE below | PSNR below | RMSE all | near-horizon RMSE | mid-band RMSE | RMSE below net of reference noise | lookups/px |\n|---|---|---|---|---|---|---|---|---|---|\n");
        for r in study
            .rows
            .iter()
            .filter(|r| &r.scene == scene && &r.texture == tex)
        {
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.method,
                r.setting,
                cell(r.frame_s, 4),
                cell(r.rmse_below, 5),
                cell(metrics::psnr(r.rmse_below), 1),
                cell(r.rmse_all, 5),
                cell(r.rmse_near, 5),
                cell(r.rmse_mid, 5),
                cell(r.rmse_below_net, 5),
                cell(r.lookups_per_pixel, 1)
            );
        }
        m.push_str(&verdict(study, scene, tex));
    }
    m.push_str(&head_to_head::markdown(&study.head_to_head, &study.rows));
    if let Some(p) = &study.placement {
        let _ = writeln!(
            m,
            "\n### POV-Ray placement\n\n`geomcheck.png` point-sampled at pixel centres by POV-Ray (`-A`) and by our renderer, {} pixels below the horizon: {} ({:.2}%) hit the same texel; mean offset POV − ours {:.3} columns, {:.3} rows (pixels within 4 texels); {} pixels further apart.",
            p.pixels,
            p.same,
            100.0 * p.same as f64 / p.pixels.max(1) as f64,
            p.mean_offset[0],
            p.mean_offset[1],
            p.far
        );
    }
    if let Some(c) = &study.curved {
        let _ = writeln!(
            m,
            "\n### Curved scene: quad approximation against fragment error\n\nConverged render (δ = min, budget 16384: the fragment cover converged, the curvature split at that δ) against the reference: RMSE **{:.5}** (what remains: silhouettes at the deepest subdivision, and quads that misplace less than δ of their area).\n\n| δ | RMSE vs reference | RMSE vs converged quad integral (fragment error) |\n|---|---|---|",
            c.quad_error
        );
        for (d, a, b) in &c.by_delta {
            let _ = writeln!(m, "| {d} | {a:.5} | {b:.5} |");
        }
    }
    if !study.memory.is_empty() {
        m.push_str("\n### Memory (bytes)\n\n| texture | texels | tree | raw 8-bit | MIP 8-bit | MIP f32 RGBA (ours) | SAT (u64) |\n|---|---|---|---|---|---|---|\n");
        for x in &study.memory {
            let _ = writeln!(
                m,
                "| {} | {}x{} | {} | {} | {} | {} | {} |",
                x.texture, x.width, x.height, x.tree, x.raw8, x.mip8, x.mip_f32, x.sat
            );
        }
    }
    if !study.scaling.is_empty() {
        m.push_str("\n### Scaling\n\n![frame time against image width](study/scaling_width.svg) ![frame time against texture size](study/scaling_texture.svg) ![frame time against packed texture size](study/scaling_packed.svg)\n\n| axis | x | method | frame s | note |\n|---|---|---|---|---|\n");
        for s in &study.scaling {
            let _ = writeln!(
                m,
                "| {} | {} | {} | {:.4} | {} |",
                s.axis, s.x, s.method, s.frame_s, s.note
            );
        }
    }
    if !study.notes.is_empty() {
        m.push_str("\nNotes:\n\n");
        for n in &study.notes {
            let _ = writeln!(m, "- {n}");
        }
    }
    m
}

/// Plain-words comparison of fragtex's curve with each baseline, from the
/// numbers (below-horizon RMSE, frame time).
fn verdict(study: &Study, scene: &str, tex: &str) -> String {
    let rows: Vec<&Row> = study
        .rows
        .iter()
        .filter(|r| r.scene == scene && r.texture == tex)
        .collect();
    let frag: Vec<&&Row> = rows.iter().filter(|r| r.method == "fragtex").collect();
    let mut out = String::from("\n");
    for b in rows.iter().filter(|r| r.method != "fragtex") {
        let dom = frag
            .iter()
            .filter(|f| f.rmse_below < b.rmse_below && f.frame_s < b.frame_s)
            .min_by(|a, c| a.frame_s.total_cmp(&c.frame_s));
        if let Some(d) = dom {
            let _ = writeln!(
                out,
                "- {} {}: dominated by fragtex {} (RMSE {:.5} vs {:.5}, {:.4} s vs {:.4} s).",
                b.method, b.setting, d.setting, d.rmse_below, b.rmse_below, d.frame_s, b.frame_s
            );
        } else {
            let curve: Vec<(f64, f64)> = frag.iter().map(|f| (f.frame_s, f.rmse_below)).collect();
            match metrics::time_to_reach(&curve, b.rmse_below) {
                Some(t) => {
                    let _ = writeln!(
                        out,
                        "- {} {}: not dominated; fragtex needs {:.4} s to match its RMSE {:.5} (it takes {:.4} s).",
                        b.method, b.setting, t, b.rmse_below, b.frame_s
                    );
                }
                None => {
                    let _ = writeln!(
                        out,
                        "- {} {}: not dominated; no fragtex setting reaches its RMSE {:.5}.",
                        b.method, b.setting, b.rmse_below
                    );
                }
            }
        }
    }
    out
}

/// CPU model, cores, load average: what the times were measured on.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load: Vec<&str> = load.split_whitespace().take(3).collect();
    format!(
        "{cpu}, {cores} cores available, load average {} at the end",
        load.join(" ")
    )
}

fn write_outputs(o: &StudyOptions, study: &Study) -> Result<(), String> {
    let w =
        |p: PathBuf, s: &str| std::fs::write(&p, s).map_err(|e| format!("{}: {e}", p.display()));
    w(o.out.join("results.csv"), &csv(study))?;
    w(
        o.out.join("head_to_head.csv"),
        &head_to_head::csv(&study.head_to_head),
    )?;
    w(
        o.out.join("head_to_head_rounds.csv"),
        &head_to_head::rounds_csv(&study.head_to_head),
    )?;
    let md = markdown(o, study);
    w(o.out.join("results.md"), &md)?;
    let mut keys: Vec<(String, String)> = study
        .rows
        .iter()
        .map(|r| (r.scene.clone(), r.texture.clone()))
        .collect();
    keys.dedup();
    for (scene, tex) in &keys {
        let mut fams: Vec<String> = Vec::new();
        for r in study
            .rows
            .iter()
            .filter(|r| &r.scene == scene && &r.texture == tex)
        {
            if !fams.contains(&r.method) {
                fams.push(r.method.clone());
            }
        }
        let series: Vec<plot::Series> = fams
            .iter()
            .map(|fm| {
                (
                    fm.clone(),
                    study
                        .rows
                        .iter()
                        .filter(|r| &r.scene == scene && &r.texture == tex && &r.method == fm)
                        .map(|r| (r.frame_s, r.rmse_below))
                        .collect(),
                )
            })
            .collect();
        let what = if scene == "horizon" {
            "RMSE below the horizon"
        } else {
            "RMSE, all pixels"
        };
        plot::loglog(
            &o.out.join(format!("error_time_{scene}_{tex}.svg")),
            &format!("{scene}, {tex}: {what} against frame time"),
            "frame time, s",
            what,
            &series,
        )?;
    }
    for (axis, file) in [
        ("image width", "scaling_width.svg"),
        ("texture size", "scaling_texture.svg"),
        ("packed texture size", "scaling_packed.svg"),
        ("vector depth", "scaling_vector.svg"),
    ] {
        let mut fams: Vec<String> = Vec::new();
        for s in study.scaling.iter().filter(|s| s.axis == axis) {
            if !fams.contains(&s.method) {
                fams.push(s.method.clone());
            }
        }
        if fams.is_empty() {
            continue;
        }
        let series: Vec<plot::Series> = fams
            .iter()
            .map(|fm| {
                (
                    fm.clone(),
                    study
                        .scaling
                        .iter()
                        .filter(|s| s.axis == axis && &s.method == fm)
                        .map(|s| (s.x, s.frame_s))
                        .collect(),
                )
            })
            .collect();
        plot::loglog(
            &o.out.join(file),
            &format!("frame time against {axis}"),
            axis,
            "frame time, s",
            &series,
        )?;
    }
    if let Some(doc) = &o.doc {
        let old = std::fs::read_to_string(doc).unwrap_or_default();
        let block = format!("{BEGIN_MARK}\n\n{md}\n{END_MARK}");
        let new = match (old.find(BEGIN_MARK), old.find(END_MARK)) {
            (Some(a), Some(b)) if b > a => {
                format!("{}{block}{}", &old[..a], &old[b + END_MARK.len()..])
            }
            _ => format!("{old}\n{block}\n"),
        };
        w(doc.clone(), &new)?;
    }
    Ok(())
}
