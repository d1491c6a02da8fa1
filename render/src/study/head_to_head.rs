//! Head to head: fragtex δ = 0.05 against OpenImageIO aniso-16, interleaved.
//!
//! The main tables time each method on its own (the fastest of up to 5
//! back-to-back runs) and OpenImageIO in a separate host process minutes
//! later; on a shared machine whose speed moves 1.5-2x in bursts lasting
//! minutes, the ratio of two such figures swings from run to run. This
//! stage measures issue 11's headline ratio side by side instead: for each
//! raster horizon texture, `R` rounds (`StudyOptions::head_to_head_rounds`),
//! each a turn of fragtex (δ = 0.05, the renderer's default projective
//! weighting, the study's thread count: the main sweep's options for that
//! row) and a turn of OpenImageIO aniso-16 (the host, that mode only),
//! fragtex first on even rounds and OpenImageIO first on odd ones
//! ([`fragtex_first`]), so a drift within a round favours neither. A burst
//! slows both members of a round alike, so the **median of the per-round
//! ratios** is the robust figure; the ratio of the bests is given beside it
//! ([`summarise`]).
//!
//! Every time here is in **seconds of wall time of the ray and lookup
//! phases** of one frame: for fragtex the renderer's `corner_rays + pixels`
//! phases (texture loading and tree building excluded, as in the rest of
//! the study), for OpenImageIO the host's own timer around its ray work and
//! lookups (making and opening the `.tx` excluded). Each member's figure in
//! a round is the fastest of [`FRAMES_PER_TURN`] frames rendered back to
//! back in its turn.

use std::fmt::Write as _;
use std::path::Path;

use super::textures::StudyTexture;
use super::{Row, StudyOptions, frame_time, method_options, oiio, say};
use crate::frame::{Filter, render};
use crate::scene::Scene;
use fragtex::Weighting;

/// The fragment filter's accuracy in the head to head.
pub const DELTA: f64 = 0.05;

/// The host's mode the head to head runs.
pub const OIIO_MODE: &str = "oiio-aniso16";

/// Frames each member renders back to back in its turn, its figure for the
/// round being the fastest: each turn starts cold. The host is a fresh
/// process each round and OpenImageIO reads the `.tx` tiles on demand, so
/// its first frame also reads and decompresses them; fragtex's first frame
/// after the other member ran finds its tree out of the CPU caches (up to
/// a third slower on the zoneplate at 128 x 96). The same count on both
/// sides keeps the round fair; the main tables time warm frames too.
pub const FRAMES_PER_TURN: u32 = 2;

/// One round's two figures, seconds (wall time of the ray and lookup
/// phases of a frame; each the fastest of its [`FRAMES_PER_TURN`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Round {
    /// fragtex δ = 0.05's frame, seconds.
    pub fragtex_s: f64,
    /// OpenImageIO aniso-16's frame, seconds.
    pub oiio_s: f64,
    /// Whether fragtex ran first in this round.
    pub fragtex_first: bool,
}

impl Round {
    /// fragtex's frame over OpenImageIO's (dimensionless; < 1: fragtex faster).
    pub fn ratio(&self) -> f64 {
        self.fragtex_s / self.oiio_s
    }
}

/// What the rounds of one texture say. Times in seconds, ratios fragtex
/// over OpenImageIO aniso-16.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    pub rounds: usize,
    /// Fastest fragtex frame over the rounds, seconds.
    pub best_fragtex_s: f64,
    /// Fastest OpenImageIO aniso-16 frame over the rounds, seconds.
    pub best_oiio_s: f64,
    /// `best_fragtex_s / best_oiio_s` (the bests may come from different
    /// rounds).
    pub ratio_of_bests: f64,
    /// Median of the per-round ratios (mean of the middle two for an even
    /// count): the robust figure.
    pub median_ratio: f64,
    pub min_ratio: f64,
    pub max_ratio: f64,
}

/// The head to head on one texture.
#[derive(Clone, Debug)]
pub struct HeadToHead {
    pub texture: String,
    pub width: u32,
    pub height: u32,
    /// fragtex's threads (the host renders on one).
    pub threads: usize,
    pub rounds: Vec<Round>,
    pub summary: Summary,
}

/// Whether fragtex runs first in round `k` (from 0): on even rounds.
pub fn fragtex_first(k: usize) -> bool {
    k.is_multiple_of(2)
}

/// The median of `v` (the mean of the middle two for an even count); `NaN`
/// for none.
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => s[n / 2],
        _ => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// Bests, ratio of the bests, and the median, least and greatest of the
/// per-round ratios; `None` without rounds.
pub fn summarise(rounds: &[Round]) -> Option<Summary> {
    if rounds.is_empty() {
        return None;
    }
    let ratios: Vec<f64> = rounds.iter().map(Round::ratio).collect();
    let best_fragtex_s = rounds
        .iter()
        .map(|r| r.fragtex_s)
        .fold(f64::INFINITY, f64::min);
    let best_oiio_s = rounds
        .iter()
        .map(|r| r.oiio_s)
        .fold(f64::INFINITY, f64::min);
    Some(Summary {
        rounds: rounds.len(),
        best_fragtex_s,
        best_oiio_s,
        ratio_of_bests: best_fragtex_s / best_oiio_s,
        median_ratio: median(&ratios),
        min_ratio: ratios.iter().copied().fold(f64::INFINITY, f64::min),
        max_ratio: ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    })
}

/// Run the stage: `o.head_to_head_rounds` rounds on each raster texture of
/// `o.textures` (not the SVG checker: the host reads rasters), the horizon
/// scene `horizon` with the texture file `tex_file(t)`, the host's output in
/// `dir`. A failing host ends that texture's rounds with a note in `notes`
/// (the rounds done so far are kept); a failing fragtex render is an error.
pub(super) fn run(
    o: &StudyOptions,
    host: &Path,
    horizon: &Scene,
    tex_file: impl Fn(StudyTexture) -> std::path::PathBuf,
    dir: &Path,
    notes: &mut Vec<String>,
) -> Result<Vec<HeadToHead>, String> {
    let mut out = Vec::new();
    let n = o.head_to_head_rounds as usize;
    if n == 0 {
        return Ok(out);
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let (w, h) = (o.width, o.height);
    let opts = method_options(
        w,
        h,
        Filter::Fragment,
        DELTA,
        Weighting::Projective,
        Some(o.threads),
    );
    for &t in o
        .textures
        .iter()
        .filter(|&&t| t != StudyTexture::CheckerSvg)
    {
        let slug = t.slug();
        let file = tex_file(t);
        let scene = super::horizon_with(horizon, &file);
        let mut rounds = Vec::new();
        let mut threads = o.threads;
        'rounds: for k in 0..n {
            let first = fragtex_first(k);
            let (mut frag, mut oi) = (f64::INFINITY, f64::NAN);
            for fragtex_turn in [first, !first] {
                if fragtex_turn {
                    for _ in 0..FRAMES_PER_TURN {
                        let (_, st) = render(&scene, &opts, None)?;
                        threads = st.threads;
                        frag = frag.min(frame_time(&st));
                    }
                } else {
                    match oiio::run(host, slug, &file, w, h, FRAMES_PER_TURN, &[OIIO_MODE], dir) {
                        Ok(f) if !f.is_empty() => oi = f[0].wall_s,
                        Ok(_) => {
                            notes.push(format!(
                                "OpenImageIO host, head to head on {slug}, round {}: no frame",
                                k + 1
                            ));
                            break 'rounds;
                        }
                        Err(e) => {
                            notes.push(format!(
                                "OpenImageIO host, head to head on {slug}, round {}: {e}",
                                k + 1
                            ));
                            break 'rounds;
                        }
                    }
                }
            }
            let r = Round {
                fragtex_s: frag,
                oiio_s: oi,
                fragtex_first: first,
            };
            say(
                o,
                &format!(
                    "head to head {slug} round {}/{n} ({} first): fragtex {frag:.4} s, aniso-16 {oi:.4} s, ratio {:.3}",
                    k + 1,
                    if first { "fragtex" } else { "OpenImageIO" },
                    r.ratio()
                ),
            );
            rounds.push(r);
        }
        if let Some(summary) = summarise(&rounds) {
            say(
                o,
                &format!(
                    "head to head {slug}: median ratio {:.3} (min {:.3}, max {:.3}), ratio of bests {:.3}",
                    summary.median_ratio,
                    summary.min_ratio,
                    summary.max_ratio,
                    summary.ratio_of_bests
                ),
            );
            out.push(HeadToHead {
                texture: slug.into(),
                width: w,
                height: h,
                threads,
                rounds,
                summary,
            });
        }
    }
    Ok(out)
}

fn f6(v: f64) -> String {
    format!("{v:.6}")
}

/// `head_to_head.csv`: one line per texture (times in seconds).
pub fn csv(list: &[HeadToHead]) -> String {
    let mut s = String::from(
        "texture,width,height,threads,rounds,best_fragtex_s,best_oiio_aniso16_s,ratio_of_bests,median_ratio,min_ratio,max_ratio\n",
    );
    for x in list {
        let m = &x.summary;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            x.texture,
            x.width,
            x.height,
            x.threads,
            m.rounds,
            f6(m.best_fragtex_s),
            f6(m.best_oiio_s),
            f6(m.ratio_of_bests),
            f6(m.median_ratio),
            f6(m.min_ratio),
            f6(m.max_ratio)
        );
    }
    s
}

/// `head_to_head_rounds.csv`: every round (times in seconds), in the order
/// run.
pub fn rounds_csv(list: &[HeadToHead]) -> String {
    let mut s = String::from("texture,round,first,fragtex_s,oiio_aniso16_s,ratio\n");
    for x in list {
        for (k, r) in x.rounds.iter().enumerate() {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{}",
                x.texture,
                k + 1,
                if r.fragtex_first { "fragtex" } else { "oiio" },
                f6(r.fragtex_s),
                f6(r.oiio_s),
                f6(r.ratio())
            );
        }
    }
    s
}

/// The Markdown subsection (empty without rounds), with the same ratio from
/// the main tables (`rows`: fragtex `delta=0.05` over `oiio-aniso16`, timed
/// apart) beside it.
pub fn markdown(list: &[HeadToHead], rows: &[Row]) -> String {
    let mut m = String::new();
    let Some(first) = list.first() else {
        return m;
    };
    let _ = writeln!(
        m,
        "\n### Head to head: fragtex δ = 0.05 against OpenImageIO aniso-16, interleaved\n\n\
         {} rounds per texture, each a turn of fragtex (projective weighting, {} thread(s)) and a turn of OpenImageIO aniso-16 (the host, 1 thread), each turn the fastest of {FRAMES_PER_TURN} frames back to back (the first is cold: CPU caches, OpenImageIO's tile reads), fragtex first on even rounds and OpenImageIO first on odd ones; a burst of machine load slows both members of a round alike, so the median of the per-round ratios fragtex / OpenImageIO is the robust figure. Seconds of wall time of the ray and lookup phases. The last column is the same ratio from the tables above, each method timed on its own.\n\n\
         | texture | rounds | best fragtex s | best aniso-16 s | ratio of bests | median per-round ratio | min ratio | max ratio | separately timed ratio |\n|---|---|---|---|---|---|---|---|---|",
        first.summary.rounds, first.threads
    );
    for x in list {
        let s = &x.summary;
        let frame = |method: &str, setting: Option<&str>| {
            rows.iter()
                .find(|r| {
                    r.scene == "horizon"
                        && r.texture == x.texture
                        && r.method == method
                        && setting.is_none_or(|v| r.setting == v)
                })
                .map(|r| r.frame_s)
        };
        let apart = match (frame("fragtex", Some("delta=0.05")), frame(OIIO_MODE, None)) {
            (Some(a), Some(b)) => format!("{:.3}", a / b),
            _ => "–".into(),
        };
        let _ = writeln!(
            m,
            "| {} | {} | {:.4} | {:.4} | {:.3} | **{:.3}** | {:.3} | {:.3} | {apart} |",
            x.texture,
            s.rounds,
            s.best_fragtex_s,
            s.best_oiio_s,
            s.ratio_of_bests,
            s.median_ratio,
            s.min_ratio,
            s.max_ratio
        );
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round(fragtex_s: f64, oiio_s: f64, k: usize) -> Round {
        Round {
            fragtex_s,
            oiio_s,
            fragtex_first: fragtex_first(k),
        }
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[5.0, 1.0, 4.0, 2.0]), 3.0);
        assert_eq!(median(&[7.0]), 7.0);
        assert_eq!(median(&[9.0, 1.0, 9.0, 2.0, 1.0]), 2.0);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn order_alternates_starting_with_fragtex() {
        let order: Vec<bool> = (0..5).map(fragtex_first).collect();
        assert_eq!(order, [true, false, true, false, true]);
    }

    #[test]
    fn summary_of_known_rounds() {
        // a burst doubles both members of round 2: its ratio stays 1.25
        let rounds = [
            round(0.25, 0.2, 0),
            round(0.5, 0.4, 1),
            round(0.3, 0.2, 2),
            round(0.22, 0.2, 3),
            round(0.4, 0.25, 4),
        ];
        let s = summarise(&rounds).unwrap();
        assert_eq!(s.rounds, 5);
        assert_eq!(s.best_fragtex_s, 0.22);
        assert_eq!(s.best_oiio_s, 0.2);
        assert!((s.ratio_of_bests - 1.1).abs() < 1e-12);
        // ratios 1.25, 1.25, 1.5, 1.1, 1.6
        assert!((s.median_ratio - 1.25).abs() < 1e-12);
        assert!((s.min_ratio - 1.1).abs() < 1e-12);
        assert!((s.max_ratio - 1.6).abs() < 1e-12);
    }

    #[test]
    fn summary_of_an_even_count_and_of_none() {
        let rounds = [round(1.0, 1.0, 0), round(3.0, 1.0, 1)];
        let s = summarise(&rounds).unwrap();
        assert_eq!(s.median_ratio, 2.0);
        assert_eq!((s.min_ratio, s.max_ratio), (1.0, 3.0));
        assert_eq!(s.ratio_of_bests, 1.0);
        assert_eq!(summarise(&[]), None);
    }

    #[test]
    fn csv_has_one_line_per_texture_and_round() {
        let rounds = vec![round(0.3, 0.2, 0), round(0.2, 0.2, 1), round(0.4, 0.2, 2)];
        let x = HeadToHead {
            texture: "checker".into(),
            width: 128,
            height: 96,
            threads: 1,
            summary: summarise(&rounds).unwrap(),
            rounds,
        };
        let c = csv(std::slice::from_ref(&x));
        assert_eq!(c.lines().count(), 2);
        assert!(
            c.lines().nth(1).unwrap().starts_with(
                "checker,128,96,1,3,0.200000,0.200000,1.000000,1.500000,1.000000,2.000000"
            ),
            "{c}"
        );
        let r = rounds_csv(std::slice::from_ref(&x));
        assert_eq!(r.lines().count(), 4);
        assert!(
            r.contains("\nchecker,2,oiio,0.200000,0.200000,1.000000\n"),
            "{r}"
        );
        let md = markdown(&[x], &[]);
        assert!(
            md.contains("| checker | 3 | 0.2000 | 0.2000 | 1.000 | **1.500** |"),
            "{md}"
        );
    }
}
