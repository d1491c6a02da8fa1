//! SVG files to vector textures, through `usvg`.
//!
//! # Space
//! The SVG viewport (its `width x height`, into which `usvg` has already
//! mapped the `viewBox`) maps onto the unit texture: `x` right becomes `s`,
//! `y` down becomes `t`, so the viewport's upper-left corner is `(0, 0)` and
//! its lower-right corner `(1, 1)`. Everything is transformed in `f64` with
//! each element's absolute transform; curves are flattened after the
//! transform to a chord tolerance of `2^-(depth + 5)` of the tile (1/32 of a
//! finest square), so flattening never shows at the tree's resolution.
//!
//! # What is drawn
//! - Filled paths with a solid colour: sRGB decoded to linear
//!   ([`crate::texture::colour::srgb_to_linear`]), `fill-opacity` times the opacities
//!   of all enclosing groups as alpha, premultiplied; `fill-rule` honoured.
//! - Strokes: converted to filled outlines with `tiny-skia-path`'s stroker
//!   (width, joins, caps, miter limit, dashes), nonzero rule.
//! - `clip-path` on groups: applied exactly, by polygon intersection.
//! - Output is always 4 channels (RGBA) over a transparent background.
//!
//! # Refused
//! Arcs whose radius could exceed about 10^16 user units (a number past
//! [`svg_arcs::MAX_ARC_NUMBER`] in `r`, `rx`, `ry`, a path's arc, the
//! viewport or CSS): `usvg` would expand each into millions of curve pieces.
//!
//! # Approximations (each one reported as a warning naming the element)
//! - Gradients are replaced by their mean colour over the gradient parameter
//!   (stops averaged piecewise-linearly in linear light).
//! - Group opacity is multiplied into each child, which differs from SVG's
//!   group compositing where children of one group overlap.
//! - Patterns, images, masks, filters, non-normal blend modes and text
//!   without usable fonts are skipped or ignored. (`usvg` is given no font
//!   database, so text is skipped unless it was converted to paths; results
//!   then do not depend on the fonts of the machine.)

use std::path::{Path, PathBuf};

use i_overlay::core::fill_rule::FillRule as OFill;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::single::SingleFloatOverlay;
use usvg::tiny_skia_path;

use crate::error::{Error, Result};
use crate::texture::colour::srgb_to_linear;
use crate::texture::raster::Progress;
use crate::texture::svg_arcs;
use crate::texture::tree::Tree;
use crate::texture::vector::{
    DEFAULT_DEPTH, FillRule, MAX_COORD, MAX_DEPTH, Shape, VectorTexture, build_vector_tree,
};

type Contours = Vec<Vec<[f64; 2]>>;
type Shapes = Vec<Contours>;

/// Parse SVG data (plain or gzip-compressed) into a vector texture, with
/// curves flattened for trees up to [`DEFAULT_DEPTH`]. Returns the texture
/// and the warnings about everything approximated or skipped.
///
/// Parse errors give [`Error::Decode`] with the path `<memory>`.
pub fn parse_svg(data: &[u8]) -> Result<(VectorTexture, Vec<String>)> {
    parse_svg_for_depth(data, DEFAULT_DEPTH)
}

/// [`parse_svg`] with curves flattened finely enough for a tree of `depth`
/// levels (`1..=`[`MAX_DEPTH`]).
pub fn parse_svg_for_depth(data: &[u8], depth: u8) -> Result<(VectorTexture, Vec<String>)> {
    if !(1..=MAX_DEPTH).contains(&depth) {
        return Err(Error::InvalidArgument(format!(
            "vector depth must be 1 to {MAX_DEPTH}, got {depth}"
        )));
    }
    let decode = |reason: String| Error::Decode {
        path: PathBuf::from("<memory>"),
        reason,
    };
    // The XML is parsed here, not in `usvg::Tree::from_data`, to check the
    // arcs' sizes before `usvg` expands them (`svg_arcs`) and to find the
    // text elements; errors read as `usvg`'s own.
    let unzipped;
    let bytes = if data.starts_with(&[0x1f, 0x8b]) {
        unzipped = usvg::decompress_svgz(data).map_err(|e| decode(e.to_string()))?;
        &unzipped[..]
    } else {
        data
    };
    let text =
        std::str::from_utf8(bytes).map_err(|_| decode(usvg::Error::NotAnUtf8Str.to_string()))?;
    let xml_opt = usvg::roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    let xml = usvg::roxmltree::Document::parse_with_options(text, xml_opt)
        .map_err(|e| decode(usvg::Error::ParsingFailed(e).to_string()))?;
    svg_arcs::check(&xml).map_err(decode)?;
    let tree = usvg::Tree::from_xmltree(&xml, &usvg::Options::default())
        .map_err(|e| decode(e.to_string()))?;
    let size = tree.size();
    let (w, h) = (f64::from(size.width()), f64::from(size.height()));
    if !(w > 0.0 && h > 0.0 && w.is_finite() && h.is_finite()) {
        return Err(decode(format!("viewport {w} x {h} is empty")));
    }
    let mut walker = Walker {
        to_unit: Affine([1.0 / w, 0.0, 0.0, 1.0 / h, 0.0, 0.0]),
        tolerance: (-(f64::from(depth) + 5.0)).exp2(),
        cells_per_unit: f64::from(depth).exp2(),
        shapes: Vec::new(),
        warnings: Vec::new(),
        clips: Vec::new(),
        texts_seen: 0,
        curve_points: std::cell::Cell::new(0),
        curves_coarsened: std::cell::Cell::new(false),
    };
    walker.group(tree.root(), 1.0);
    if walker.curves_coarsened.get() {
        walker.warnings.push(format!(
            "curves need more than {MAX_CURVE_POINTS} points at depth {depth}; \
             the rest are drawn as chords"
        ));
    }
    // usvg drops text it cannot lay out (no fonts are loaded): find it in the
    // XML so it is never skipped silently.
    let texts = text_elements(&xml);
    if texts.len() > walker.texts_seen {
        walker.warnings.push(format!(
            "{} text element(s) skipped (no fonts available): {}",
            texts.len() - walker.texts_seen,
            texts.join(", ")
        ));
    }
    let tex = VectorTexture {
        channels: 4,
        background: [0.0; 4],
        shapes: walker.shapes,
    };
    tex.validate().map_err(|e| decode(e.to_string()))?;
    Ok((tex, walker.warnings))
}

/// Read an SVG file and build its tree of `depth` levels (warnings are
/// dropped; use [`parse_svg_for_depth`] to see them).
///
/// Read errors give [`Error::Io`], parse errors [`Error::Decode`] naming the
/// file; see [`build_vector_tree`] for the rest.
pub fn load_svg_tree(path: &Path, depth: u8, progress: Option<Progress<'_>>) -> Result<Tree> {
    let data = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    let (tex, _warnings) = parse_svg_for_depth(&data, depth).map_err(|e| match e {
        Error::Decode { reason, .. } => Error::Decode {
            path: path.to_owned(),
            reason,
        },
        other => other,
    })?;
    build_vector_tree(&tex, depth, progress)
}

/// A 2D affine map `[a, b, c, d, e, f]`: `x' = a x + c y + e`,
/// `y' = b x + d y + f` (the SVG matrix order), in `f64`.
#[derive(Clone, Copy, Debug)]
struct Affine([f64; 6]);

impl Affine {
    fn from_usvg(t: usvg::Transform) -> Affine {
        let f = |v: f32| f64::from(v);
        Affine([f(t.sx), f(t.ky), f(t.kx), f(t.sy), f(t.tx), f(t.ty)])
    }

    /// `self` after `inner`: the map `p -> self(inner(p))`.
    fn then_after(&self, inner: &Affine) -> Affine {
        let [a, b, c, d, e, f] = self.0;
        let [a2, b2, c2, d2, e2, f2] = inner.0;
        Affine([
            a * a2 + c * b2,
            b * a2 + d * b2,
            a * c2 + c * d2,
            b * c2 + d * d2,
            a * e2 + c * f2 + e,
            b * e2 + d * f2 + f,
        ])
    }

    #[inline]
    fn apply(&self, p: tiny_skia_path::Point) -> [f64; 2] {
        let [a, b, c, d, e, f] = self.0;
        let (x, y) = (f64::from(p.x), f64::from(p.y));
        [a * x + c * y + e, b * x + d * y + f]
    }

    /// Largest stretch of the linear part (for the stroker's resolution).
    fn max_scale(&self) -> f64 {
        let [a, b, c, d, ..] = self.0;
        a.hypot(b).max(c.hypot(d))
    }
}

struct Walker {
    /// Viewport coordinates to unit-texture coordinates.
    to_unit: Affine,
    /// Chord tolerance in unit coordinates.
    tolerance: f64,
    /// Finest squares per unit length (`2^depth`).
    cells_per_unit: f64,
    shapes: Vec<Shape>,
    warnings: Vec<String>,
    /// Active clip regions (unit coordinates, clean), innermost last; each
    /// already intersected with the ones before it.
    clips: Vec<Shapes>,
    /// Text nodes usvg kept (drawn from outlines or warned about).
    texts_seen: usize,
    /// Points curve flattening has added so far (see [`MAX_CURVE_POINTS`]).
    curve_points: std::cell::Cell<u64>,
    /// Whether some curve became one chord because the budget ran out.
    curves_coarsened: std::cell::Cell<bool>,
}

/// Points curve flattening may add over a whole document. Past it each
/// further curve becomes one chord (and a warning says so), so a crafted
/// file (cubics bulging thousands of tiles out, flattened to a fraction of
/// a finest square; `tests/vector.rs`) cannot exhaust memory. Huge arcs are
/// refused before `usvg` expands them ([`svg_arcs`]).
const MAX_CURVE_POINTS: u64 = 1 << 20;

/// Names of the `<text>` elements in the document, outside `<defs>`.
fn text_elements(doc: &usvg::roxmltree::Document) -> Vec<String> {
    doc.descendants()
        .filter(|n| n.tag_name().name() == "text")
        .filter(|n| !n.ancestors().any(|a| a.tag_name().name() == "defs"))
        .map(|n| name(n.attribute("id").unwrap_or("")))
        .collect()
}

fn name(id: &str) -> String {
    if id.is_empty() {
        "(no id)".to_string()
    } else {
        format!("'{id}'")
    }
}

impl Walker {
    fn group(&mut self, g: &usvg::Group, opacity: f64) {
        let opacity = opacity * f64::from(g.opacity().get());
        if opacity <= 0.0 {
            return;
        }
        if g.opacity().get() < 1.0 && g.children().len() > 1 {
            self.warnings.push(format!(
                "group {}: opacity {} applied to each child separately (overlapping children differ from SVG group compositing)",
                name(g.id()),
                g.opacity().get()
            ));
        }
        if g.mask().is_some() {
            self.warnings.push(format!(
                "group {}: mask ignored (content drawn unmasked)",
                name(g.id())
            ));
        }
        if !g.filters().is_empty() {
            self.warnings.push(format!(
                "group {}: filter ignored (content drawn unfiltered)",
                name(g.id())
            ));
        }
        if g.blend_mode() != usvg::BlendMode::Normal {
            self.warnings.push(format!(
                "group {}: blend mode {:?} drawn as normal",
                name(g.id()),
                g.blend_mode()
            ));
        }
        let clipped = if let Some(clip) = g.clip_path() {
            let base = self
                .to_unit
                .then_after(&Affine::from_usvg(g.abs_transform()));
            let mut region = self.clip_region(clip, &base, g.id());
            if let Some(outer) = self.clips.last() {
                region = region.overlay_as::<i64>(outer, OverlayRule::Intersect, OFill::NonZero);
            }
            self.clips.push(region);
            true
        } else {
            false
        };
        for child in g.children() {
            match child {
                usvg::Node::Group(c) => self.group(c, opacity),
                usvg::Node::Path(p) => self.path(p, opacity),
                usvg::Node::Image(i) => self.warnings.push(format!(
                    "image {}: skipped (raster images are not supported)",
                    name(i.id())
                )),
                usvg::Node::Text(t) => {
                    self.texts_seen += 1;
                    if t.flattened().has_children() {
                        self.warnings
                            .push(format!("text {}: drawn from its outlines", name(t.id())));
                        self.group(t.flattened(), opacity);
                    } else {
                        self.warnings.push(format!(
                            "text {}: skipped (no outlines; fonts unavailable)",
                            name(t.id())
                        ));
                    }
                }
            }
        }
        if clipped {
            self.clips.pop();
        }
    }

    /// The clip region of `clip` applied in the space `base` (the clipped
    /// group's absolute transform, into unit coordinates), as clean contours.
    fn clip_region(&mut self, clip: &usvg::ClipPath, base: &Affine, group_id: &str) -> Shapes {
        let ts = base.then_after(&Affine::from_usvg(clip.transform()));
        let mut region: Shapes = Vec::new();
        self.clip_children(clip.root(), &ts, &mut region, group_id);
        if let Some(inner) = clip.clip_path() {
            let other = self.clip_region(inner, base, group_id);
            region = region.overlay_as::<i64>(&other, OverlayRule::Intersect, OFill::NonZero);
        }
        region
    }

    fn clip_children(&mut self, g: &usvg::Group, ts: &Affine, region: &mut Shapes, group_id: &str) {
        for child in g.children() {
            match child {
                usvg::Node::Path(p) => {
                    let Some(fill) = p.fill() else { continue };
                    if !p.is_visible() {
                        continue;
                    }
                    let contours = self.flatten(p.data(), ts);
                    let rule = match fill.rule() {
                        usvg::FillRule::NonZero => OFill::NonZero,
                        usvg::FillRule::EvenOdd => OFill::EvenOdd,
                    };
                    // Normalise the path under its own rule, then union.
                    let empty: Contours = Vec::new();
                    let clean: Shapes =
                        contours.overlay_as::<i64>(&empty, OverlayRule::Subject, rule);
                    *region = region.overlay_as::<i64>(&clean, OverlayRule::Union, OFill::NonZero);
                }
                usvg::Node::Group(c) => {
                    if c.clip_path().is_some() {
                        self.warnings.push(format!(
                            "clip path of group {}: nested clip-path on {} ignored",
                            name(group_id),
                            name(c.id())
                        ));
                    }
                    let inner = ts.then_after(&Affine::from_usvg(c.transform()));
                    self.clip_children(c, &inner, region, group_id);
                }
                usvg::Node::Text(t) => self.clip_children(t.flattened(), ts, region, group_id),
                usvg::Node::Image(_) => {}
            }
        }
    }

    fn path(&mut self, p: &usvg::Path, opacity: f64) {
        if !p.is_visible() {
            return;
        }
        let ts = self
            .to_unit
            .then_after(&Affine::from_usvg(p.abs_transform()));
        let fill_first = p.paint_order() == usvg::PaintOrder::FillAndStroke;
        for pass in 0..2 {
            if (pass == 0) == fill_first {
                if let Some(fill) = p.fill() {
                    let alpha = opacity * f64::from(fill.opacity().get());
                    if let Some(colour) = self.paint_colour(fill.paint(), alpha, p.id(), "fill") {
                        let rule = match fill.rule() {
                            usvg::FillRule::NonZero => FillRule::NonZero,
                            usvg::FillRule::EvenOdd => FillRule::EvenOdd,
                        };
                        let contours = self.flatten(p.data(), &ts);
                        self.add(p.id(), contours, rule, colour);
                    }
                }
            } else if let Some(stroke) = p.stroke() {
                let alpha = opacity * f64::from(stroke.opacity().get());
                if let Some(colour) = self.paint_colour(stroke.paint(), alpha, p.id(), "stroke") {
                    match self.stroke_outline(p.data(), stroke, &ts) {
                        Some(outline) => {
                            let contours = self.flatten(&outline, &ts);
                            self.add(p.id(), contours, FillRule::NonZero, colour);
                        }
                        None => self.warnings.push(format!(
                            "path {}: stroke could not be outlined, skipped",
                            name(p.id())
                        )),
                    }
                }
            }
        }
    }

    /// Add a shape, cut by the active clip region.
    fn add(&mut self, id: &str, contours: Contours, rule: FillRule, colour: [f32; 4]) {
        if contours.is_empty() {
            return;
        }
        if contours
            .iter()
            .flatten()
            .flatten()
            .any(|v| !v.is_finite() || v.abs() > MAX_COORD)
        {
            self.warnings.push(format!(
                "path {}: coordinates beyond {MAX_COORD} tile widths, skipped",
                name(id)
            ));
            return;
        }
        let Some(clip) = self.clips.last() else {
            self.shapes.push(Shape::new(contours, rule, colour));
            return;
        };
        let orule = match rule {
            FillRule::NonZero => OFill::NonZero,
            FillRule::EvenOdd => OFill::EvenOdd,
        };
        // The clip region is clean (windings 0 and 1), so the shape's rule
        // can apply to both operands; the result is clean too (outer
        // contours one way, holes the other), so nonzero fills it.
        let cut: Shapes = contours.overlay_as::<i64>(clip, OverlayRule::Intersect, orule);
        let contours: Contours = cut.into_iter().flatten().collect();
        if !contours.is_empty() {
            self.shapes
                .push(Shape::new(contours, FillRule::NonZero, colour));
        }
    }

    /// The paint as one premultiplied linear RGBA colour, or `None` (with a
    /// warning) if it cannot be drawn.
    fn paint_colour(
        &mut self,
        paint: &usvg::Paint,
        alpha: f64,
        id: &str,
        what: &str,
    ) -> Option<[f32; 4]> {
        let alpha = alpha.clamp(0.0, 1.0) as f32;
        let lin =
            |c: usvg::Color| [c.red, c.green, c.blue].map(|v| srgb_to_linear(f32::from(v) / 255.0));
        let rgba = match paint {
            usvg::Paint::Color(c) => {
                let [r, g, b] = lin(*c);
                [r, g, b, 1.0]
            }
            usvg::Paint::LinearGradient(g) => {
                self.warnings.push(format!(
                    "{what} of path {}: linear gradient {} approximated by its mean colour",
                    name(id),
                    name(g.id())
                ));
                gradient_mean(g.stops(), lin)
            }
            usvg::Paint::RadialGradient(g) => {
                self.warnings.push(format!(
                    "{what} of path {}: radial gradient {} approximated by its mean colour",
                    name(id),
                    name(g.id())
                ));
                gradient_mean(g.stops(), lin)
            }
            usvg::Paint::Pattern(pat) => {
                self.warnings.push(format!(
                    "{what} of path {}: pattern {} not supported, skipped",
                    name(id),
                    name(pat.id())
                ));
                return None;
            }
        };
        // rgba is premultiplied by its own alpha (gradients) or opaque.
        let out = rgba.map(|v| v * alpha);
        (out[3] > 0.0).then_some(out)
    }

    /// The filled outline of a stroke, in the path's own coordinates.
    fn stroke_outline(
        &self,
        data: &tiny_skia_path::Path,
        stroke: &usvg::Stroke,
        ts: &Affine,
    ) -> Option<tiny_skia_path::Path> {
        let ts_stroke = stroke.to_tiny_skia();
        // Stroker precision: "pixels" per path unit, taken as 8 per finest
        // square of the tree.
        let res = (ts.max_scale() * self.cells_per_unit * 8.0).clamp(1.0, 1.0e7) as f32;
        let dashed;
        let src = match &ts_stroke.dash {
            Some(d) => {
                dashed = data.dash(d, res)?;
                &dashed
            }
            None => data,
        };
        src.stroke(&ts_stroke, res)
    }

    /// Steps for one curve that wants `n`, within the document's budget.
    fn budget(&self, n: u32) -> u32 {
        let used = self.curve_points.get();
        let n = if used + u64::from(n) > MAX_CURVE_POINTS {
            self.curves_coarsened.set(true);
            1
        } else {
            n
        };
        self.curve_points.set(used + u64::from(n));
        n
    }

    /// Flatten a path (in its own coordinates) mapped by `ts` into closed
    /// polylines in unit coordinates.
    fn flatten(&self, data: &tiny_skia_path::Path, ts: &Affine) -> Contours {
        let mut out: Contours = Vec::new();
        let mut cur: Vec<[f64; 2]> = Vec::new();
        let finish = |cur: &mut Vec<[f64; 2]>, out: &mut Contours| {
            if cur.len() >= 3 {
                out.push(std::mem::take(cur));
            } else {
                cur.clear();
            }
        };
        let tol = self.tolerance;
        for seg in data.segments() {
            match seg {
                tiny_skia_path::PathSegment::MoveTo(p) => {
                    finish(&mut cur, &mut out);
                    cur.push(ts.apply(p));
                }
                tiny_skia_path::PathSegment::LineTo(p) => cur.push(ts.apply(p)),
                tiny_skia_path::PathSegment::QuadTo(p1, p2) => {
                    let p0 = *cur.last().unwrap_or(&ts.apply(p1));
                    let (p1, p2) = (ts.apply(p1), ts.apply(p2));
                    // uniform steps: chord error <= |P0 - 2P1 + P2| / (4 n^2)
                    let dd = (p0[0] - 2.0 * p1[0] + p2[0]).hypot(p0[1] - 2.0 * p1[1] + p2[1]);
                    let n = self.budget(steps((dd / (4.0 * tol)).sqrt()));
                    for i in 1..=n {
                        let t = f64::from(i) / f64::from(n);
                        let u = 1.0 - t;
                        cur.push([
                            u * u * p0[0] + 2.0 * u * t * p1[0] + t * t * p2[0],
                            u * u * p0[1] + 2.0 * u * t * p1[1] + t * t * p2[1],
                        ]);
                    }
                }
                tiny_skia_path::PathSegment::CubicTo(p1, p2, p3) => {
                    let p0 = *cur.last().unwrap_or(&ts.apply(p1));
                    let (p1, p2, p3) = (ts.apply(p1), ts.apply(p2), ts.apply(p3));
                    // chord error <= 6 max|second differences| / (8 n^2)
                    let d1 = (p0[0] - 2.0 * p1[0] + p2[0]).hypot(p0[1] - 2.0 * p1[1] + p2[1]);
                    let d2 = (p1[0] - 2.0 * p2[0] + p3[0]).hypot(p1[1] - 2.0 * p2[1] + p3[1]);
                    let n = self.budget(steps((0.75 * d1.max(d2) / tol).sqrt()));
                    for i in 1..=n {
                        let t = f64::from(i) / f64::from(n);
                        let u = 1.0 - t;
                        let (b0, b1, b2, b3) =
                            (u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t);
                        cur.push([
                            b0 * p0[0] + b1 * p1[0] + b2 * p2[0] + b3 * p3[0],
                            b0 * p0[1] + b1 * p1[1] + b2 * p2[1] + b3 * p3[1],
                        ]);
                    }
                }
                tiny_skia_path::PathSegment::Close => finish(&mut cur, &mut out),
            }
        }
        finish(&mut cur, &mut out);
        out
    }
}

/// Subdivision count for a curve: at least 1, at most 2^16.
fn steps(x: f64) -> u32 {
    if x.is_finite() {
        x.ceil().clamp(1.0, 65536.0) as u32
    } else {
        1
    }
}

/// Mean colour of a gradient over its parameter `[0, 1]`: piecewise linear
/// between stops (linear light, premultiplied by stop opacity), constant
/// beyond the first and last stop.
fn gradient_mean(stops: &[usvg::Stop], lin: impl Fn(usvg::Color) -> [f32; 3]) -> [f32; 4] {
    let pm = |s: &usvg::Stop| {
        let a = f64::from(s.opacity().get());
        let [r, g, b] = lin(s.color());
        [f64::from(r) * a, f64::from(g) * a, f64::from(b) * a, a]
    };
    let Some(first) = stops.first() else {
        return [0.0; 4];
    };
    let mut acc = pm(first).map(|v| v * f64::from(first.offset().get()));
    for w in stops.windows(2) {
        let (c0, c1) = (pm(&w[0]), pm(&w[1]));
        let len = f64::from(w[1].offset().get() - w[0].offset().get()).max(0.0);
        for i in 0..4 {
            acc[i] += 0.5 * len * (c0[i] + c1[i]);
        }
    }
    let last = &stops[stops.len() - 1];
    let tail = 1.0 - f64::from(last.offset().get());
    let cl = pm(last);
    for i in 0..4 {
        acc[i] += tail * cl[i];
    }
    acc.map(|v| v as f32)
}
