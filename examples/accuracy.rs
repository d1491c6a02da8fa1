//! What accuracy costs in time: measures `filter_footprint` against the exact
//! integrator and writes the table to `docs/accuracy.md`.
//!
//! ```text
//! cargo run --release --example accuracy                # full run, writes docs/accuracy.md
//! cargo run --release --example accuracy -- --quick     # fewer quads, a few horizon rows
//! cargo run --release --example accuracy -- --out PATH  # write elsewhere
//! ```
//!
//! Two parts:
//! 1. Footprint classes (small / large isotropic, anisotropic 4:1, 16:1,
//!    256:1, a horizon-like sliver, one spanning 10^4 tiles) x delta x mode
//!    x texture (a 1024^2 photo-like raster, and a vector texture when the
//!    library has one): median time per lookup (single thread,
//!    `std::time::Instant`), RMS and max |error| against the exact integral,
//!    fragment counts, how often the budget coarsened.
//! 2. The horizon scene (`../shared/docs/horizon.md`): every pixel below the
//!    horizon of the 512 x 384 frame, its footprint quad from the four
//!    corner rays, checker and zoneplate 1024^2 textures; per delta and mode
//!    the median / p90 / p99 lookup time, the frame's filter time and the RMSE
//!    against the exact integral per pixel quad.
//!
//! The exact yardstick is [`fragtex::yardstick::reference::exact`] wherever it accepts
//! the footprint; footprints it refuses (more than 5e7 cells in their
//! bounding box, and ones too slow for it) use [`green_exact`], the same
//! integral of the box-reconstructed texture computed as a line integral
//! around the outline (Green's theorem), whose agreement with
//! `reference::exact` is measured and reported.

use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Instant;

use rayon::prelude::*;

#[path = "../benches/common/mod.rs"]
mod common;
use common::{Class, DELTAS, ROW0, horizon_quads, photo, vector_texture};

use fragtex::texture::colour::ColourSpace;
use fragtex::texture::vector::{self, VectorTexture};
use fragtex::yardstick::reference;
use fragtex::{
    FilterOptions, Filtered, Mode, Quad, Texels, Texture, Wrap, build_texture, filter_footprint,
};

const MODES: [Mode; 3] = [Mode::Adaptive, Mode::Descent, Mode::Strips];
const REPEAT: [Wrap; 2] = [Wrap::Repeat; 2];
/// Footprints whose bounding box has more cells than this are integrated by
/// [`green_exact`] instead of `reference::exact` (which costs one clip per
/// cell). Both compute the same integral; see the agreement check.
const EXACT_CELLS: f64 = 2.0e5;

// ---------------------------------------------------------------------------
// Textures

/// An 8-bit grey 1024^2 texture read as `code / 255` (horizon.md: linear data).
fn grey8(f: impl Fn(u32, u32) -> u8) -> Texture {
    let n = 1024u32;
    let data: Vec<u8> = (0..n)
        .flat_map(|t| (0..n).map(move |s| (s, t)))
        .map(|(s, t)| f(s, t))
        .collect();
    let tx = Texels::from_u8(&data, n, n, 1, n as usize, ColourSpace::Linear).expect("texels");
    build_texture(&tx, None).expect("texture")
}

/// horizon.md texture 1: squares of 128 x 128 texels, texel (0, 0) white.
fn horizon_checker() -> Texture {
    grey8(|s, t| {
        if ((s >> 7) + (t >> 7)) % 2 == 0 {
            255
        } else {
            0
        }
    })
}

/// horizon.md texture 2: `round(255 (0.5 + 0.5 cos(pi r^2 / 1024)))`, `r`
/// from the texel centre to (512, 512).
fn horizon_zoneplate() -> Texture {
    grey8(|s, t| {
        let dx = f64::from(s) + 0.5 - 512.0;
        let dy = f64::from(t) + 0.5 - 512.0;
        let r2 = dx * dx + dy * dy;
        let v = 0.5 + 0.5 * (std::f64::consts::PI * r2 / 1024.0).cos();
        (255.0 * v).round() as u8
    })
}

/// Depth of the vector tree: a 4096^2 grid of full-depth squares.
const VECTOR_DEPTH: u8 = 12;

/// Signed area of a polygon.
fn signed_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// Where the unit square `[x, x+1] x [y, y+1]` lies against a convex quad:
/// 0 outside, 1 partly, 2 wholly inside (separating axes: the quad's edges).
fn tile_vs_convex(q: &Quad, x: f64, y: f64) -> u8 {
    let corners = [[x, y], [x + 1.0, y], [x + 1.0, y + 1.0], [x, y + 1.0]];
    let orient = signed_area(q).signum();
    let mut inside_all = true;
    for i in 0..4 {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        let side =
            |p: [f64; 2]| orient * ((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]));
        let ins = corners.iter().filter(|&&c| side(c) >= 0.0).count();
        if ins == 0 {
            return 0;
        }
        inside_all &= ins == 4;
    }
    if inside_all { 2 } else { 1 }
}

/// Exact mean of the vector texture, repeated, over a convex quad: per tile
/// the bounding box touches, the tile's exact integral when the quad covers
/// it wholly, `vector::exact_integral` of the quad moved into the tile when
/// partly, nothing when not at all.
fn vector_exact(tex: &VectorTexture, tile_sum: &[f64; 4], q: &Quad) -> [f64; 4] {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in q {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    let mut sum = [0.0f64; 4];
    let mut ty = y0.floor();
    while ty < y1 {
        let mut tx = x0.floor();
        while tx < x1 {
            match tile_vs_convex(q, tx, ty) {
                2 => {
                    for (s, v) in sum.iter_mut().zip(tile_sum) {
                        *s += v;
                    }
                }
                1 => {
                    let moved: Vec<[f64; 2]> = q.iter().map(|p| [p[0] - tx, p[1] - ty]).collect();
                    let (s, _) = vector::exact_integral(tex, &moved);
                    for (a, v) in sum.iter_mut().zip(s) {
                        *a += v;
                    }
                }
                _ => {}
            }
            tx += 1.0;
        }
        ty += 1.0;
    }
    let area = signed_area(q).abs();
    sum.map(|s| s / area)
}

// ---------------------------------------------------------------------------
// Exact integral by Green's theorem

/// Row prefix sums of a raster tree's full-depth cells, for [`green_exact`].
struct Prefix {
    w: i64,
    h: i64,
    ch: usize,
    /// `cell[(j * w + i) * ch + c]`.
    cell: Vec<f64>,
    /// `pre[(j * (w + 1) + i) * ch + c]` = sum of cells `0..i` of row `j`.
    pre: Vec<f64>,
}

impl Prefix {
    fn new(tree: &Texture) -> Prefix {
        let (w, h) = (tree.tree().width(), tree.tree().height());
        let ch = usize::from(tree.tree().channels());
        let mut cell = Vec::with_capacity(w as usize * h as usize * ch);
        let mut pre = Vec::with_capacity((w as usize + 1) * h as usize * ch);
        for j in 0..h {
            let mut run = [0.0f64; 4];
            pre.extend_from_slice(&run[..ch]);
            for i in 0..w {
                let c = tree.tree().cell(i, j);
                for k in 0..ch {
                    cell.push(f64::from(c[k]));
                    run[k] += f64::from(c[k]);
                }
                pre.extend_from_slice(&run[..ch]);
            }
        }
        Prefix {
            w: i64::from(w),
            h: i64::from(h),
            ch,
            cell,
            pre,
        }
    }
}

/// Exact mean of the box-reconstructed texture, repeated in both
/// directions, over a simple polygon (either winding): the line integral
/// `∮ G dt` with `G(s, t) = ∫_0^s f(σ, t) dσ`, which is piecewise linear
/// along each edge between the grid lines it crosses. Cost: the number of
/// cells the outline crosses, not the number inside.
fn green_exact(p: &Prefix, poly: &[[f64; 2]]) -> [f64; 4] {
    let (w, h) = (p.w as f64, p.h as f64);
    // whole-tile shift (exact under repeat) so coordinates stay small
    let sh = [poly[0][0].floor(), poly[0][1].floor()];
    let pts: Vec<[f64; 2]> = poly
        .iter()
        .map(|q| [(q[0] - sh[0]) * w, (q[1] - sh[1]) * h])
        .collect();
    let mut sum = [0.0f64; 4];
    let mut area2 = 0.0;
    let n = pts.len();
    for e in 0..n {
        let (a, b) = (pts[e], pts[(e + 1) % n]);
        area2 += a[0] * b[1] - b[0] * a[1];
        edge(p, a, b, &mut sum);
    }
    // sum is in texel units squared: divide by the area in the same units
    let area = 0.5 * area2;
    let mut out = [0.0; 4];
    for c in 0..p.ch {
        out[c] = sum[c] / area;
    }
    out
}

/// `∫ G dY` along one edge (texel units), added to `sum`.
fn edge(p: &Prefix, a: [f64; 2], b: [f64; 2], sum: &mut [f64; 4]) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    if dy == 0.0 {
        return;
    }
    // parameters of the grid-line crossings along each axis, increasing
    // (first crossing parameter, parameter step) for the lines `= integer`
    let axis = |a: f64, d: f64| -> (f64, f64) {
        if d > 0.0 {
            ((a.floor() + 1.0 - a) / d, 1.0 / d)
        } else if d < 0.0 {
            ((a.ceil() - 1.0 - a) / d, -1.0 / d)
        } else {
            (f64::INFINITY, 0.0)
        }
    };
    let (mut lx, stx) = axis(a[0], dx);
    let (mut ly, sty) = axis(a[1], dy);
    let (mut kx, mut ky) = (0.0f64, 0.0f64);
    let (fx0, fy0) = (lx, ly);
    let ch = p.ch;
    let mut l0 = 0.0f64;
    let mut acc = [0.0f64; 4];
    loop {
        let l1 = lx.min(ly).min(1.0);
        if l1 > l0 {
            let lm = 0.5 * (l0 + l1);
            let xm = a[0] + lm * dx;
            let ym = a[1] + lm * dy;
            let c = xm.floor();
            let ci = c as i64;
            let q = ci.div_euclid(p.w);
            let r = ci.rem_euclid(p.w) as usize;
            let j = (ym.floor() as i64).rem_euclid(p.h) as usize;
            let w1 = p.w as usize + 1;
            let base = (j * w1) * ch;
            let pr = (j * w1 + r) * ch;
            let ce = (j * p.w as usize + r) * ch;
            let seg_dy = (l1 - l0) * dy;
            let fr = xm - c;
            for (k, a) in acc.iter_mut().enumerate().take(ch) {
                let row_sum = p.pre[base + p.w as usize * ch + k];
                let g = q as f64 * row_sum + p.pre[pr + k] + fr * p.cell[ce + k];
                *a += g * seg_dy;
            }
        }
        if l1 >= 1.0 {
            break;
        }
        // advance whichever crossing came first (both if equal); recompute
        // from the start to avoid accumulated drift on long edges
        if lx <= l1 {
            kx += 1.0;
            lx = fx0 + kx * stx;
        }
        if ly <= l1 {
            ky += 1.0;
            ly = fy0 + ky * sty;
        }
        l0 = l1;
    }
    for k in 0..ch {
        sum[k] += acc[k];
    }
}

/// Cells in the footprint's bounding box, what `reference::exact` visits.
fn bbox_cells(q: &Quad, w: f64, h: f64) -> f64 {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in q {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    ((x1 - x0) * w + 2.0) * ((y1 - y0) * h + 2.0)
}

/// Which yardstick gave a reference value.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Yard {
    Exact,
    Green,
    Vector,
}

/// The exact raster integral: `reference::exact` when the footprint is
/// small enough for it, else [`green_exact`].
fn raster_exact(tree: &Texture, p: &Prefix, q: &Quad) -> ([f64; 4], Yard) {
    if bbox_cells(
        q,
        f64::from(tree.tree().width()),
        f64::from(tree.tree().height()),
    ) <= EXACT_CELLS
        && let Ok(v) = reference::exact(tree.tree(), q, REPEAT)
    {
        return (v, Yard::Exact);
    }
    (green_exact(p, q), Yard::Green)
}

// ---------------------------------------------------------------------------
// Footprint classes

// ---------------------------------------------------------------------------
// Timing

/// Nanoseconds per lookup of one quad: a batch of repetitions long enough
/// to be well above the clock's resolution, after one warm-up call.
fn time_quad(q: &Quad, tree: &Texture, delta: f64, o: &FilterOptions) -> (f64, Filtered) {
    let t0 = Instant::now();
    let r = filter_footprint(black_box(q), tree, delta, o).expect("lookup");
    let once = t0.elapsed().as_nanos() as f64;
    let reps = (20_000.0 / once.max(1.0)).clamp(1.0, 256.0) as u32;
    let t0 = Instant::now();
    for _ in 0..reps {
        black_box(filter_footprint(black_box(q), tree, delta, o).expect("lookup"));
    }
    let ns = t0.elapsed().as_nanos() as f64 / f64::from(reps);
    (ns, r)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Adaptive => "adaptive",
        Mode::Descent => "descent",
        Mode::Strips => "strips",
    }
}

fn err_of(f: &Filtered, e: &[f64; 4], ch: usize) -> f64 {
    (0..ch)
        .map(|c| (f64::from(f.colour[c]) - e[c]).abs())
        .fold(0.0, f64::max)
}

// ---------------------------------------------------------------------------
// Part 1: footprint classes

/// The exact mean of a texture over a quad, and which yardstick gave it.
type ExactFn<'a> = dyn Fn(&Quad) -> ([f64; 4], Yard) + Sync + 'a;

struct ClassTexture<'a> {
    name: &'a str,
    tree: &'a Texture,
    /// The exact mean for each quad of each class, and which yardstick.
    exact: Box<ExactFn<'a>>,
}

struct Cell {
    texture: String,
    class: Class,
    mode: Mode,
    delta: f64,
    median_ns: f64,
    rms: f64,
    max: f64,
    frags: f64,
    daughters: f64,
    coarsened: f64,
}

fn run_classes(tex: &ClassTexture, n: usize, cells: &mut Vec<Cell>, yards: &mut Vec<String>) {
    let ch = usize::from(tex.tree.tree().channels());
    for class in Class::ALL {
        let quads = class.quads(n);
        let t0 = Instant::now();
        // not timed: both cores
        let refs: Vec<([f64; 4], Yard)> = quads.par_iter().map(|q| (tex.exact)(q)).collect();
        let count = |y: Yard| refs.iter().filter(|r| r.1 == y).count();
        yards.push(format!(
            "| {} | {} | {} | {} | {} | {:.1} |",
            tex.name,
            class.name(),
            count(Yard::Exact),
            count(Yard::Green),
            count(Yard::Vector),
            t0.elapsed().as_secs_f64()
        ));
        for mode in MODES {
            let o = FilterOptions {
                mode,
                ..FilterOptions::default()
            };
            for delta in DELTAS {
                let mut ns = Vec::with_capacity(n);
                let (mut se, mut me, mut fr, mut df, mut co) = (0.0, 0.0f64, 0.0, 0.0, 0.0);
                for (q, (e, _)) in quads.iter().zip(&refs) {
                    let (t, f) = time_quad(q, tex.tree, delta, &o);
                    ns.push(t);
                    let err = err_of(&f, e, ch);
                    se += err * err;
                    me = me.max(err);
                    fr += f64::from(f.fragments);
                    df += f.daughter_fragments as f64;
                    co += f64::from(u8::from(f.coarsened));
                }
                let nf = n as f64;
                let cell = Cell {
                    texture: tex.name.to_string(),
                    class,
                    mode,
                    delta,
                    median_ns: percentile(&sorted(ns), 0.5),
                    rms: (se / nf).sqrt(),
                    max: me,
                    frags: fr / nf,
                    daughters: df / nf,
                    coarsened: co / nf,
                };
                eprintln!(
                    "  {:8} {:12} {:8} d={:<5} {:>10.0} ns  rms {:.2e} max {:.2e}  frags {:.1}",
                    cell.texture,
                    class.name(),
                    mode_name(mode),
                    delta,
                    cell.median_ns,
                    cell.rms,
                    cell.max,
                    cell.frags
                );
                cells.push(cell);
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Part 2: the horizon scene

struct HorizonCell {
    texture: &'static str,
    mode: Mode,
    delta: f64,
    pixels: usize,
    median_us: f64,
    p90_us: f64,
    p99_us: f64,
    max_us: f64,
    frame_s: f64,
    rmse: f64,
    max_err: f64,
    frags: f64,
    coarsened: f64,
    /// The slowest lookup: pixel index, ns, what it did.
    slowest: (usize, f64, Filtered),
}

/// One frame pass: each lookup timed on its own.
fn horizon_frame(
    texture: &'static str,
    tree: &Texture,
    quads: &[Quad],
    refs: &[[f64; 4]],
    mode: Mode,
    delta: f64,
) -> HorizonCell {
    let o = FilterOptions {
        mode,
        ..FilterOptions::default()
    };
    let mut ns = Vec::with_capacity(quads.len());
    let (mut se, mut me, mut fr, mut co) = (0.0, 0.0f64, 0.0, 0.0);
    let mut slowest: Option<(usize, f64, Filtered)> = None;
    let frame = Instant::now();
    for (idx, (q, e)) in quads.iter().zip(refs).enumerate() {
        let t0 = Instant::now();
        let f = filter_footprint(black_box(q), tree, delta, &o).expect("lookup");
        let t = t0.elapsed().as_nanos() as f64;
        ns.push(t);
        if slowest.is_none_or(|s| t > s.1) {
            slowest = Some((idx, t, f));
        }
        let err = err_of(&f, e, 1);
        se += err * err;
        me = me.max(err);
        fr += f64::from(f.fragments);
        co += f64::from(u8::from(f.coarsened));
    }
    let frame_s = frame.elapsed().as_secs_f64();
    let n = quads.len() as f64;
    let ns = sorted(ns);
    HorizonCell {
        texture,
        mode,
        delta,
        pixels: quads.len(),
        median_us: percentile(&ns, 0.5) / 1e3,
        p90_us: percentile(&ns, 0.9) / 1e3,
        p99_us: percentile(&ns, 0.99) / 1e3,
        max_us: ns.last().copied().unwrap_or(f64::NAN) / 1e3,
        frame_s,
        rmse: (se / n).sqrt(),
        max_err: me,
        frags: fr / n,
        coarsened: co / n,
        slowest: slowest.expect("pixels"),
    }
}

/// Exact references for the horizon quads, with an agreement check of the
/// two yardsticks on the pixels small enough for `reference::exact`.
struct HorizonRef {
    refs: Vec<[f64; 4]>,
    by_exact: usize,
    max_disagree: f64,
    checked: usize,
    secs: f64,
}

fn horizon_refs(tree: &Texture, quads: &[Quad]) -> HorizonRef {
    let t0 = Instant::now();
    let p = Prefix::new(tree);
    let w = f64::from(tree.tree().width());
    // not timed: both cores
    let both: Vec<([f64; 4], Option<f64>)> = quads
        .par_iter()
        .map(|q| {
            let g = green_exact(&p, q);
            if bbox_cells(q, w, w) <= EXACT_CELLS
                && let Ok(e) = reference::exact(tree.tree(), q, REPEAT)
            {
                (e, Some((e[0] - g[0]).abs()))
            } else {
                (g, None)
            }
        })
        .collect();
    let by_exact = both.iter().filter(|b| b.1.is_some()).count();
    let checked = by_exact;
    let dis = both.iter().filter_map(|b| b.1).fold(0.0, f64::max);
    let refs = both.into_iter().map(|b| b.0).collect();
    HorizonRef {
        refs,
        by_exact,
        max_disagree: dis,
        checked,
        secs: t0.elapsed().as_secs_f64(),
    }
}

// ---------------------------------------------------------------------------
// Report

fn sh(cmd: &str, args: &[&str]) -> String {
    std::process::Command::new(cmd)
        .args(args)
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "?".into())
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "?".into())
}

/// Timer overhead: the median of back-to-back `Instant` pairs.
fn timer_overhead_ns() -> f64 {
    let v: Vec<f64> = (0..10_000)
        .map(|_| {
            let t = Instant::now();
            black_box(t.elapsed().as_nanos() as f64)
        })
        .collect();
    percentile(&sorted(v), 0.5)
}

/// `--time-green`: single-thread time per lookup of [`green_exact`] (an
/// independent exact O(outline) integrator, the yardstick) against
/// `filter_footprint` at delta 0.05 in adaptive and descent mode, on every
/// 4th horizon row, checker and zoneplate. No references, no file: a quick
/// timing of the horizon target.
fn time_green() {
    let (quads, _) = horizon_quads(4);
    for (tex, tree) in [
        ("checker", horizon_checker()),
        ("zoneplate", horizon_zoneplate()),
    ] {
        let p = Prefix::new(&tree);
        let mut runs: Vec<(&str, Vec<f64>)> = Vec::new();
        let t: Vec<f64> = quads
            .iter()
            .map(|q| {
                let t0 = Instant::now();
                black_box(green_exact(&p, black_box(q)));
                t0.elapsed().as_nanos() as f64
            })
            .collect();
        runs.push(("green_exact", t));
        for mode in [Mode::Adaptive, Mode::Descent] {
            let o = FilterOptions {
                mode,
                ..FilterOptions::default()
            };
            let mut work: Vec<(f64, Filtered)> = quads
                .iter()
                .map(|q| {
                    let t0 = Instant::now();
                    let f =
                        black_box(filter_footprint(black_box(q), &tree, 0.05, &o).expect("lookup"));
                    (t0.elapsed().as_nanos() as f64, f)
                })
                .collect();
            let t: Vec<f64> = work.iter().map(|w| w.0).collect();
            // what the slowest 1% of lookups are
            work.sort_by(|a, b| b.0.total_cmp(&a.0));
            let top = &work[..work.len().div_ceil(100)];
            let n = top.len() as f64;
            println!(
                "{tex:9} {:11} slowest 1%: {:.0} outline steps, {:.0} squares visited, {:.0}% coarsened, {:.0}% outline path",
                mode_name(mode),
                top.iter()
                    .map(|w| f64::from(w.1.outline_steps))
                    .sum::<f64>()
                    / n,
                top.iter()
                    .map(|w| f64::from(w.1.nodes_visited))
                    .sum::<f64>()
                    / n,
                100.0 * top.iter().filter(|w| w.1.coarsened).count() as f64 / n,
                100.0 * top.iter().filter(|w| w.1.outline_steps > 0).count() as f64 / n,
            );
            runs.push((mode_name(mode), t));
        }
        for (name, v) in runs {
            let total: f64 = v.iter().sum();
            let v = sorted(v);
            println!(
                "{tex:9} {name:11} {} px: median {:.3} us p90 {:.3} p99 {:.1} max {:.0} total {:.3} s",
                v.len(),
                percentile(&v, 0.5) / 1e3,
                percentile(&v, 0.9) / 1e3,
                percentile(&v, 0.99) / 1e3,
                v.last().copied().unwrap_or(0.0) / 1e3,
                total / 1e9
            );
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let out_path = args
        .iter()
        .position(|a| a == "--out")
        .and_then(|i| args.get(i + 1).cloned())
        .unwrap_or_else(|| "docs/accuracy.md".into());
    if args.iter().any(|a| a == "--time-green") {
        time_green();
        return;
    }
    let n_quads = if quick { 32 } else { 128 };
    // quick: every 16th pixel row
    let row_step = if quick { 16 } else { 1 };
    let started = Instant::now();
    // the library under test: as near the build as a run can tell
    let commit = format!(
        "{}{}",
        sh("git", &["rev-parse", "--short", "HEAD"]),
        if sh("git", &["status", "--porcelain", "src"]).is_empty() {
            ""
        } else {
            " (src/ had uncommitted changes at the start of the run)"
        }
    );

    // Part 1
    eprintln!("building textures");
    let photo_tree = photo(1024, 1024);
    let photo_prefix = Prefix::new(&photo_tree);
    let mut cells = Vec::new();
    let mut yards = Vec::new();
    let raster = ClassTexture {
        name: "photo",
        tree: &photo_tree,
        exact: Box::new(|q| raster_exact(&photo_tree, &photo_prefix, q)),
    };
    // agreement of the two raster yardsticks on the class quads
    let mut agree = 0.0f64;
    let mut agree_n = 0;
    for class in Class::ALL {
        for q in class.quads(16) {
            if bbox_cells(&q, 1024.0, 1024.0) <= 2.0e6
                && let Ok(e) = reference::exact(photo_tree.tree(), &q, REPEAT)
            {
                let g = green_exact(&photo_prefix, &q);
                agree = agree.max((e[0] - g[0]).abs());
                agree_n += 1;
            }
        }
    }
    eprintln!("green vs reference::exact on {agree_n} class quads: max |diff| {agree:.1e}");
    eprintln!("footprint classes, {n_quads} quads each");
    run_classes(&raster, n_quads, &mut cells, &mut yards);
    eprintln!("vector texture, depth {VECTOR_DEPTH}");
    let vtex = vector_texture();
    let t0 = Instant::now();
    let vtree =
        Texture::new(vector::build_vector_tree(&vtex, VECTOR_DEPTH, None).expect("vector tree"));
    let vbuild = t0.elapsed().as_secs_f64();
    let unit: Vec<[f64; 2]> = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let (vtile, _) = vector::exact_integral(&vtex, &unit);
    let vector_tex = ClassTexture {
        name: "vector",
        tree: &vtree,
        exact: Box::new(|q| (vector_exact(&vtex, &vtile, q), Yard::Vector)),
    };
    run_classes(&vector_tex, n_quads, &mut cells, &mut yards);
    let vector_note = format!(
        "Texture `vector`: `VectorTexture::checker(8, white, black, 1)` (the horizon checker's \
         squares) with a grey 256-gon disc (radius 0.3, centre (0.5, 0.5)) and a dark grey \
         slanted triangle on top, built by `vector::build_vector_tree` at depth {VECTOR_DEPTH} \
         ({s}^2 full-depth squares; {} nodes, {} bytes, built in {vbuild:.2} s). Its \
         yardstick is `vector::exact_integral` (exact polygon booleans) summed over the \
         tiles the quad touches (whole tiles by their exact integral).",
        vtree.tree().node_count(),
        vtree.bytes(),
        s = 1u32 << VECTOR_DEPTH
    );

    // Part 2
    let (quads, pixels) = horizon_quads(row_step);
    eprintln!("horizon: {} pixels", quads.len());
    let checker = horizon_checker();
    let zone = horizon_zoneplate();
    let overhead = timer_overhead_ns();
    let mut hcells = Vec::new();
    let mut hrefs = Vec::new();
    for (name, tree) in [("checker", &checker), ("zoneplate", &zone)] {
        let r = horizon_refs(tree, &quads);
        eprintln!(
            "  {name}: references in {:.1} s ({} by reference::exact)",
            r.secs, r.by_exact
        );
        for mode in MODES {
            for delta in DELTAS {
                let c = horizon_frame(name, tree, &quads, &r.refs, mode, delta);
                eprintln!(
                    "  {name:9} {:8} d={delta:<5} median {:.3} us p90 {:.3} p99 {:.3} frame {:.3} s rmse {:.2e}",
                    mode_name(mode),
                    c.median_us,
                    c.p90_us,
                    c.p99_us,
                    c.frame_s,
                    c.rmse
                );
                hcells.push(c);
            }
        }
        hrefs.push((name, r));
    }

    // Write
    let mut md = String::new();
    let cmd = if args.is_empty() {
        "cargo run --release --example accuracy".to_string()
    } else {
        format!(
            "cargo run --release --example accuracy -- {}",
            args.join(" ")
        )
    };
    let w = &mut md;
    let _ = writeln!(w, "# Accuracy and cost of `filter_footprint`\n");
    let _ = writeln!(
        w,
        "Generated by `examples/accuracy.rs`; do not edit by hand (how to run: \
         [benchmarks.md](benchmarks.md)).\n"
    );
    let _ = writeln!(w, "- Command: `{cmd}`");
    let _ = writeln!(
        w,
        "- Machine: {} (`nproc` = {}), shared with other jobs while measuring: \
         absolute times are noisy, ratios within one run are meaningful",
        cpu_model(),
        sh("nproc", &[])
    );
    let _ = writeln!(w, "- Date: {}", sh("date", &["-u", "+%Y-%m-%d %H:%M UTC"]));
    let _ = writeln!(w, "- Commit: {commit}");
    let _ = writeln!(
        w,
        "- Single thread, `FilterOptions::default()` (repeat wrap, box \
         magnification, budget {}) with the mode shown; run time {:.0} s.\n",
        fragtex::lookup::filter::DEFAULT_BUDGET,
        started.elapsed().as_secs_f64()
    );

    let _ = writeln!(w, "## Footprint classes\n");
    let _ = writeln!(
        w,
        "{n_quads} quads per class, random rotation and position (a random tile in \
         [-4, 4)^2) from a fixed seed (`SplitMix`). Texture: `photo`, the 1024 x 1024 \
         photo-like grey raster of `tests/common/mod.rs`.\n"
    );
    for c in Class::ALL {
        let _ = writeln!(w, "- **{}**: {}", c.name(), c.describe());
    }
    let _ = writeln!(
        w,
        "\nColumns: median ns per lookup over the quads (each quad timed over a batch \
         of repetitions); lookups/s = 1e9 / median; RMS and max |error| of the mean \
         colour against the exact integral (texture values in [0, 1]); mean fragments \
         and daughter fragments per lookup; share of lookups the budget coarsened.\n"
    );
    let _ = writeln!(w, "{vector_note}\n");
    let _ = writeln!(
        w,
        "| texture | class | mode | δ | median ns | lookups/s | RMS err | max err | max err / δ | fragments | daughters | coarsened |"
    );
    let _ = writeln!(
        w,
        "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for c in &cells {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {:.0} | {:.3e} | {:.2e} | {:.2e} | {:.3} | {:.1} | {:.1} | {:.0}% |",
            c.texture,
            c.class.name(),
            mode_name(c.mode),
            c.delta,
            c.median_ns,
            1e9 / c.median_ns,
            c.rms,
            c.max,
            c.max / c.delta,
            c.frags,
            c.daughters,
            100.0 * c.coarsened
        );
    }
    let _ = writeln!(w, "\n### Yardsticks\n");
    let _ = writeln!(
        w,
        "Reference values per class: `reference::exact` (clips against every cell of \
         the bounding box) for footprints of at most {EXACT_CELLS:.0e} cells, otherwise \
         the same integral as a Green's-theorem line integral around the outline \
         (`green_exact` in the example: `∮ G dt`, `G` the running row integral of the \
         box-reconstructed texture; exact, cost proportional to the cells the outline \
         crosses). On {agree_n} class quads small enough for both (≤ 2e6 cells) they \
         differ by at most {agree:.1e}.\n"
    );
    let _ = writeln!(
        w,
        "| texture | class | reference::exact | green | vector exact | seconds |"
    );
    let _ = writeln!(w, "|---|---|---:|---:|---:|---:|");
    for y in &yards {
        let _ = writeln!(w, "{y}");
    }

    let _ = writeln!(w, "\n## Horizon scene\n");
    let _ = writeln!(
        w,
        "The scene of `../shared/docs/horizon.md`: 512 x 384, every pixel of rows \
         {ROW0}..383 (all four corners below the horizon){}: {} pixels; footprint = the \
         quad of the four corner rays' hits (u, v) = (P.x / 4, P.z / 4), in pixel \
         corner order. Textures: the 1024^2 checker and zoneplate, 8-bit, read as \
         code / 255. Each lookup timed on its own with `Instant` (timer overhead \
         ≈ {overhead:.0} ns per lookup, included); frame = wall time of the whole \
         pass (timers included). RMSE / max err: fragtex against the exact mean of \
         the texture over each pixel quad (not the screen-space ground truth of \
         horizon.md, which also weights by the perspective Jacobian).\n",
        if row_step > 1 {
            format!(", every {row_step}th row")
        } else {
            String::new()
        },
        quads.len()
    );
    let _ = writeln!(
        w,
        "Target (issue 2): at δ = 0.05 in adaptive mode, median < 1 µs and p99 < 20 µs.\n"
    );
    let _ = writeln!(
        w,
        "| texture | mode | δ | median µs | p90 µs | p99 µs | max µs | frame s | RMSE | max err | fragments | coarsened |"
    );
    let _ = writeln!(
        w,
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for c in &hcells {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {:.3} | {:.3} | {:.2} | {:.0} | {:.3} | {:.2e} | {:.2e} | {:.1} | {:.1}% |",
            c.texture,
            mode_name(c.mode),
            c.delta,
            c.median_us,
            c.p90_us,
            c.p99_us,
            c.max_us,
            c.frame_s,
            c.rmse,
            c.max_err,
            c.frags,
            100.0 * c.coarsened
        );
    }
    let _ = writeln!(w);
    for (name, r) in &hrefs {
        let _ = writeln!(
            w,
            "- {name} references: {} of {} pixels by `reference::exact` (≤ {EXACT_CELLS:.0e} \
             cells), the rest by `green_exact`; on {} pixels computed both ways the two \
             differ by at most {:.1e}; {:.1} s.",
            r.by_exact,
            r.refs.len(),
            r.checked,
            r.max_disagree,
            r.secs
        );
    }
    let _ = writeln!(
        w,
        "- pixels per pass: {}",
        hcells.first().map_or(0, |c| c.pixels)
    );
    let _ = writeln!(w, "\n### Slowest lookup of each pass\n");
    let _ = writeln!(
        w,
        "| texture | mode | δ | pixel (i, j) | µs | level | level used | fragments | nodes visited | coarsened |"
    );
    let _ = writeln!(w, "|---|---|---|---|---:|---:|---:|---:|---:|---|");
    for c in &hcells {
        let (idx, ns, f) = &c.slowest;
        let _ = writeln!(
            w,
            "| {} | {} | {} | ({}, {}) | {:.0} | {} | {} | {} | {} | {} |",
            c.texture,
            mode_name(c.mode),
            c.delta,
            pixels[*idx].0,
            pixels[*idx].1,
            ns / 1e3,
            f.level,
            f.level_used,
            f.fragments,
            f.nodes_visited,
            f.coarsened
        );
    }

    if let Some(dir) = std::path::Path::new(&out_path).parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    std::fs::write(&out_path, md).expect("write report");
    eprintln!(
        "wrote {out_path} in {:.0} s",
        started.elapsed().as_secs_f64()
    );
}
