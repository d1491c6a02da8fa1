//! [`Mode::Adaptive`](crate::Mode::Adaptive): which construction integrates
//! a footprint. Exact strips along the outline ([`crate::lookup::outline`])
//! where the texture carries prefix tables for the level and the cost model
//! ([`family`]) says they are cheaper, the descent
//! ([`crate::lookup::descent`]) everywhere else; both give the same
//! integral.

use crate::lookup::band::Bands;
use crate::lookup::descent::{Accum, Descent};
use crate::lookup::filter::{FilterOptions, Filtered};
use crate::lookup::fragment::Family;
use crate::lookup::level::{estimated_error, level_within_budget};
use crate::lookup::outline::{self, Outline};
use crate::lookup::outline::{MAX_TILES, MIN_EXTENT};
use crate::lookup::quad::Footprint;
use crate::lookup::shared_sides::SharedSides;
use crate::lookup::wrap;
use crate::texture::Texture;
use crate::texture::prefix_tables::{Level, PrefixTables};

/// Which family of exact strips to integrate this footprint with at level
/// `g`, or `None` when the descent suits it better.
///
/// Cost model: rows (GZ) take about `Σ|Δt| n_g` steps, columns (GX)
/// `Σ|Δs| n_g` (`n_g` level-`g` strips per tile; for a convex footprint the
/// sums are twice its height and width): the family with fewer steps is
/// kept, as the paper keeps the one with less area. The descent clips about
/// `sqrt 2 P / l(g)` squares along the outline (formula (6)), except where
/// uniform leaves cover it, which it takes whole. With the level's uniform
/// share `u`, the outline is chosen when its steps are at most twice
/// `(1 - u)` times the crossed squares (a step costs about what a square's
/// clip costs; measured on the horizon scene, the checker's uniform squares
/// make the descent faster there, the zoneplate's texels the outline).
pub fn family(fp: &Footprint, tables: &PrefixTables, g: i32) -> Option<Family> {
    let (fam, steps, lv_uniform) = cheaper_family(fp, tables, g)?;
    let descent = 2.0 * (1.0 - lv_uniform) * crate::lookup::level::crossed_squares(g, fp.perimeter);
    (steps <= descent).then_some(fam)
}

/// The family of strips with fewer steps for `fp` at level `g`, its step
/// estimate, and the level's uniform share; `None` where the outline does
/// not apply at all (level `<= 0`, past the tables, a footprint too thin or
/// spanning too many tiles).
pub(crate) fn cheaper_family(
    fp: &Footprint,
    tables: &PrefixTables,
    g: i32,
) -> Option<(Family, f64, f64)> {
    let w = fp.bbox.x1 - fp.bbox.x0;
    let h = fp.bbox.y1 - fp.bbox.y0;
    // at level <= 0 every square has the tile mean: the descent takes the
    // footprint in one step
    if g <= 0 || g as usize > tables.finest() || !(w.min(h) >= MIN_EXTENT && w.max(h) <= MAX_TILES)
    {
        return None;
    }
    let lv = &tables.levels[g as usize];
    let (mut ds, mut dt) = (0.0, 0.0);
    for poly in fp.polys() {
        let p = poly.points();
        for (k, a) in p.iter().enumerate() {
            let b = p[(k + 1) % p.len()];
            ds += (b[0] - a[0]).abs();
            dt += (b[1] - a[1]).abs();
        }
    }
    let (fam, steps) = cheaper_of(lv, ds, dt);
    Some((fam, steps, lv.uniform))
}

/// The family of strips with fewer steps at level `lv` for an outline
/// whose edges sum to `ds` and `dt` (tile units, `Σ|Δs|` and `Σ|Δt|`), and
/// its step estimate: rows (GZ) take about `dt n_g` steps, columns (GX)
/// `ds n_g`, plus a few at the corners.
pub(crate) fn cheaper_of(lv: &Level, ds: f64, dt: f64) -> (Family, f64) {
    let rows = dt * lv.rows.across.cells() as f64 + 8.0;
    let cols = ds * lv.cols.across.cells() as f64 + 8.0;
    if rows <= cols {
        (Family::Gz, rows)
    } else {
        (Family::Gx, cols)
    }
}

/// Adaptive and descent modes (`use_outline`: integrate along the outline
/// where the texture's prefix tables and [`family`] allow); returns
/// `(Σ colour x area, footprint area)`. With `bands` (a tiled plane only)
/// the descent integrates every band of the projective weighting at once
/// and the second value is the weighted area it covered. `shared`: the
/// row's [`SharedSides`] (a tiled plane's outline uses them).
#[allow(clippy::too_many_arguments)]
pub(crate) fn integrate(
    fp: &Footprint,
    texture: &Texture,
    k: i32,
    o: &FilterOptions,
    use_outline: bool,
    bands: Option<&Bands>,
    shared: Option<&mut SharedSides>,
    out: &mut Filtered,
) -> ([f64; 4], f64) {
    let tree = texture.tree();
    let cells = [tree.width(), tree.height()];
    let depth = i32::from(tree.depth());
    // squares finer than the tree's cells add nothing: cells are exact
    let g_wanted = k.min(depth);
    let g = level_within_budget(g_wanted, fp.perimeter, o.budget);
    let mut acc = Accum::default();
    let mut line = Outline::default();
    let tables = texture
        .prefix_tables()
        .filter(|_| use_outline && bands.is_none());
    let descend = |fp: &Footprint,
                   weight: f64,
                   shared: Option<&mut SharedSides>,
                   acc: &mut Accum,
                   line: &mut Outline| {
        if let Some(t) = tables
            && let Some(fam) = family(fp, t, g)
        {
            outline::integrate(t, tree, g as usize, fam, fp, o.wrap, weight, shared, line);
            line.family = Some(fam);
            return;
        }
        Descent {
            tree,
            fp,
            wrap: o.wrap,
            stop: g,
            cap: o.budget.saturating_mul(8),
            weight,
            bands,
        }
        .run(acc)
    };
    if o.wrap[0].is_tiled() && o.wrap[1].is_tiled() {
        descend(fp, 1.0, shared, &mut acc, &mut line);
    } else {
        for piece in wrap::pieces(fp, o.wrap, cells) {
            descend(&piece.footprint, piece.weight, None, &mut acc, &mut line);
        }
    }
    for (a, v) in acc.sum.iter_mut().zip(line.sum) {
        *a += v;
    }
    out.coarsened = g < g_wanted || acc.capped;
    out.level_used = if g < g_wanted { g } else { k };
    out.traversal_level = g;
    out.estimated_error = estimated_error(out.level_used, fp.area, fp.perimeter);
    out.fragments = acc.fragments.saturating_add(line.strips);
    out.daughter_fragments = acc.daughters.saturating_add(line.daughters);
    out.nodes_visited = acc.visited;
    out.outline_steps = line.steps;
    out.family = line.family;
    (
        acc.sum,
        if bands.is_some() {
            acc.weighted
        } else {
            fp.area
        },
    )
}
