//! The bodies of the library's fuzz targets, shared by
//! `fuzz/fuzz_targets/*.rs` (libFuzzer) and by `tests/fuzz_corpus.rs`,
//! which replays every corpus and regression file through them on each test
//! run. The scene loader's target is `fuzz/usd_target.rs` (it needs the
//! renderer crate).
//!
//! Each target panics only when the library misbehaves: a panic inside the
//! library, or a result that breaks a documented invariant (checked by the
//! `assert!`s below). Errors for bad input are expected and ignored.
#![allow(dead_code)]

use std::path::Path;
use std::sync::OnceLock;

use fragtex::packed;
use fragtex::{
    Error, FilterOptions, Magnification, Mode, SharedSides, Texels, Texture, Weighting, Wrap,
    build_texture, filter_footprint, filter_footprint_shared,
};

/// The quads [`probe`] looks up.
const PROBES: [[[f64; 2]; 4]; 3] = [
    [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
    [[0.3, 0.2], [0.31, 0.21], [0.29, 0.26], [0.27, 0.22]],
    [[-3.7, 0.5], [9.1, 0.6], [9.2, 0.61], [-3.6, 0.51]],
];

/// The colours of the [`PROBES`] lookups, as bits.
fn probe_bits(tree: &Texture) -> Vec<[u32; 4]> {
    PROBES
        .iter()
        .map(|q| {
            let f = filter_footprint(q, tree, 0.05, &FilterOptions::default()).expect("lookup");
            f.colour.map(f32::to_bits)
        })
        .collect()
}

/// Whole-tile and small lookups on a tree that was accepted: they must
/// succeed and give finite colours.
fn probe(tree: &Texture) {
    for c in probe_bits(tree) {
        assert!(c.iter().all(|c| f32::from_bits(*c).is_finite()), "{c:?}");
    }
    let t = tree.tree();
    let _ = t.cell(t.width() - 1, t.height() / 2);
}

/// Packed-file loader: accepted files are valid trees and write back to the
/// same bytes (but for the minor version, which readers ignore and the
/// writer sets to its own, and so the header checksum). A version-2 file
/// is written back as version 3 (its checkpoints in blocks of strips),
/// which must open to the same lookups and write back to itself.
pub fn packed(data: &[u8]) {
    let Ok((texture, header)) = packed::from_bytes(data, Path::new("fuzz.ftree")) else {
        return;
    };
    let mut again = Vec::with_capacity(data.len());
    if header.version_major == 1 {
        packed::write_v1(texture.tree(), header.encoding, &mut again)
    } else {
        packed::write(&texture, header.encoding, &mut again)
    }
    .expect("write to memory");
    if header.version_major == packed::VERSION_MAJOR_STRIP_ORDER {
        let (v3, h3) =
            packed::from_bytes(&again, Path::new("fuzz-v3.ftree")).expect("rewrite accepted");
        assert_eq!(h3.version_major, packed::VERSION_MAJOR);
        assert_eq!(probe_bits(&v3), probe_bits(&texture), "version 3 differs");
        return packed(&again);
    }
    let mut want = data.to_vec();
    // the version-1 writer writes minor version 0
    let minor = if header.version_major == 1 {
        0
    } else {
        packed::VERSION_MINOR
    };
    want[10..12].copy_from_slice(&minor.to_le_bytes());
    let crc = crc32fast::hash(&want[..60]);
    want[60..64].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(again, want, "accepted file does not round-trip");
    let tree = texture.tree();
    assert_eq!(tree.nodes().len(), tree.node_count());
    probe(&texture);
}

/// A texture for the lookup targets and the range of its texels per
/// channel: every lookup's colour is a convex combination of texels (box or
/// bilinear), so it lies in that range.
struct Fixture {
    texture: Texture,
    lo: [f32; 4],
    hi: [f32; 4],
}

impl Fixture {
    /// `values` straight alpha (as `Texels::from_f32` takes them); the
    /// range is of the premultiplied texels the tree holds. Channels past
    /// the tree's are 0 in every lookup.
    fn raster(values: &[f32], width: u32, height: u32, channels: u32) -> Fixture {
        let c = channels as usize;
        let mut lo = [0.0f32; 4];
        let mut hi = [0.0f32; 4];
        for k in 0..c {
            let (mut l, mut h) = (f32::INFINITY, f32::NEG_INFINITY);
            for px in values.chunks_exact(c) {
                let alpha = if c == 2 || c == 4 { px[c - 1] } else { 1.0 };
                let v = if k + 1 < c && (c == 2 || c == 4) {
                    px[k] * alpha
                } else {
                    px[k]
                };
                (l, h) = (l.min(v), h.max(v));
            }
            (lo[k], hi[k]) = (l, h);
        }
        let texels = Texels::from_f32(values, width, height, channels, (width * channels) as usize)
            .expect("fixture texels");
        Fixture {
            texture: build_texture(&texels, None).expect("fixture tree"),
            lo,
            hi,
        }
    }
}

/// SplitMix64, for reproducible fixture texels.
fn mix(i: u64) -> f32 {
    let mut z = i.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
}

/// The `filter_extreme` target's small trees, built once (values in
/// [0, 1], colour never above alpha).
fn extreme_fixtures() -> &'static [Fixture; 3] {
    static T: OnceLock<[Fixture; 3]> = OnceLock::new();
    T.get_or_init(|| {
        let grey: Vec<f32> = (0..13 * 9).map(|i| ((i * 7) % 11) as f32 / 10.0).collect();
        let rgba: Vec<f32> = (0..4 * 5 * 4).map(|i| ((i * 5) % 9) as f32 / 8.0).collect();
        // grey + alpha, premultiplied: opaque white, clear, half-grey at half alpha
        let vector = fragtex::VectorTexture::checker(3, [1.0, 1.0, 0.0, 0.0], [0.0; 4], 2)
            .with_polygon(&[[0.1, 0.1], [0.8, 0.3], [0.4, 0.9]], [0.25, 0.5, 0.0, 0.0]);
        [
            Fixture::raster(&grey, 13, 9, 1),
            Fixture::raster(&rgba, 4, 5, 4),
            Fixture {
                texture: Texture::new(fragtex::build_vector_tree(&vector, 6, None).unwrap()),
                lo: [0.0; 4],
                hi: [1.0, 1.0, 0.0, 0.0],
            },
        ]
    })
}

/// The `filter` target's textures, built once: a 64x64 grey of values in
/// [0.25, 0.7] (a full-depth tree), a 37x23 RGBA whose channels have
/// distinct ranges, and a vector texture.
fn host_fixtures() -> &'static [Fixture; 3] {
    static T: OnceLock<[Fixture; 3]> = OnceLock::new();
    T.get_or_init(|| {
        let grey: Vec<f32> = (0..64 * 64u64)
            .map(|i| {
                let (x, y) = (i % 64, i / 64);
                let smooth = if (x / 8 + y / 8) % 2 == 0 { 0.6 } else { 0.35 };
                smooth + 0.15 * (mix(i) - 0.5) * 2.0 / 1.5
            })
            .collect();
        let rgba: Vec<f32> = (0..37 * 23u64)
            .flat_map(|i| {
                let a = 0.6 + 0.4 * mix(4 * i + 3);
                [
                    0.1 + 0.3 * mix(4 * i),
                    0.3 + 0.25 * mix(4 * i + 1),
                    0.2 * mix(4 * i + 2),
                    a,
                ]
            })
            .collect();
        let vector =
            fragtex::VectorTexture::checker(5, [0.9, 0.9, 0.0, 0.0], [0.2, 0.2, 0.0, 0.0], 1)
                .with_polygon(
                    &[[0.1, 0.2], [0.9, 0.35], [0.45, 0.95]],
                    [0.5, 0.5, 0.0, 0.0],
                );
        [
            Fixture::raster(&grey, 64, 64, 1),
            Fixture::raster(&rgba, 37, 23, 4),
            Fixture {
                texture: Texture::new(fragtex::build_vector_tree(&vector, 9, None).unwrap()),
                lo: [0.2, 0.0, 0.0, 0.0],
                hi: [0.9, 0.0, 0.0, 0.0],
            },
        ]
    })
}

/// Little-endian reader that yields zeros past the end of the input.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut b = [0u8; N];
        let n = N.min(self.0.len());
        b[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        b
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
    /// A coordinate: raw bits (any float, NaN and huge included) or, when
    /// `small`, a fixed-point value within +-32768 in steps of 2^-16.
    fn coord(&mut self, small: bool) -> f64 {
        if small {
            f64::from(i32::from_le_bytes(self.take())) / 65536.0
        } else {
            self.f64()
        }
    }
}

/// Which modes [`compare_modes`] runs beside the adaptive one, and their
/// budgets (the paper's strips cost about 2 µs a strip, so fuzzing caps
/// them to keep millions of executions an hour).
#[derive(Clone, Copy)]
struct Plan {
    descent: Option<u32>,
    strips: Option<u32>,
}

/// One footprint in the adaptive mode (with `budget`) and the modes `plan`
/// names: all fail alike (with an input error) or all succeed; each colour
/// is finite and within the texels' range (0 included where an axis wraps
/// black); the adaptive and descent modes, which integrate the same
/// level-`g` means with exact coverage, agree within 1e-5 when both cut at
/// the same level (`outline_matches_descent` asks 1e-6 of ordinary
/// footprints); on area footprints, strips, whose over-cover and
/// truncation stay within `3 delta` of the exact integral as the adaptive
/// mode's stay within `2 delta` (`error_within_what_delta_allows`), within
/// `5 delta` times the channel's contrast of the descent (else of the
/// adaptive result) when neither was coarsened.
fn compare_modes(
    quad: &fragtex::Quad,
    fx: &Fixture,
    delta: f64,
    wrap: [Wrap; 2],
    magnification: Magnification,
    budget: u32,
    plan: Plan,
) {
    let run_weighted = |mode, budget, weighting| {
        let o = FilterOptions {
            wrap,
            mode,
            magnification,
            budget,
            weighting,
        };
        (o, filter_footprint(quad, &fx.texture, delta, &o))
    };
    let run = |mode, budget| run_weighted(mode, budget, Weighting::Uniform);
    let a = run(Mode::Adaptive, budget);
    // the pixel's measure: bands of the quad, each an adaptive lookup, or
    // the uniform weight where the quad has none; held to the same range
    // and to failing exactly when the others fail
    let p = run_weighted(Mode::Adaptive, budget, Weighting::Projective);
    // Where the adaptive mode took the descent for every piece (no strip
    // family) with the same budget, the descent mode is the same
    // computation, so it is not run again (4 % of the `filter` target's
    // time on a grown corpus).
    let same_as_adaptive = |b: u32| b == budget && a.1.as_ref().is_ok_and(|f| f.family.is_none());
    let d = plan
        .descent
        .filter(|&b| !same_as_adaptive(b))
        .map(|b| run(Mode::Descent, b));
    let s = plan.strips.map(|b| run(Mode::Strips, b));
    let what = |o: &FilterOptions| format!("{quad:?} delta {delta:e} {o:?}");
    // outside the unit square a black axis reads transparent black
    let lo = if wrap.contains(&Wrap::Black) {
        fx.lo.map(|l| l.min(0.0))
    } else {
        fx.lo
    };
    let mut ok = 0;
    let runs = [Some(&a), d.as_ref(), s.as_ref(), Some(&p)];
    for (o, r) in runs.iter().flatten().map(|x| (&x.0, &x.1)) {
        match r {
            Ok(f) => {
                for (k, (&c, (&l, &h))) in f.colour.iter().zip(lo.iter().zip(&fx.hi)).enumerate() {
                    assert!(
                        c.is_finite() && c >= l - 2e-4 && c <= h + 2e-4,
                        "channel {k} = {c} outside the texels' [{l}, {h}] for {}: {f:?}",
                        what(o)
                    );
                }
                ok += 1;
            }
            Err(Error::NonFinite(_) | Error::InvalidArgument(_)) => {}
            Err(e) => panic!("unexpected error kind for {}: {e}", what(o)),
        }
    }
    let ran = runs.iter().flatten().count();
    assert!(
        ok == 0 || ok == ran,
        "some modes fail, some succeed for {}: {a:?} {d:?} {s:?} {p:?}",
        what(&a.0)
    );
    let Ok(fa) = &a.1 else { return };
    let fd = d.as_ref().and_then(|d| d.1.as_ref().ok());
    let fs = s.as_ref().and_then(|s| s.1.as_ref().ok());
    if let Some(fd) = fd
        && !fa.coarsened
        && !fd.coarsened
        && fa.level_used == fd.level_used
    {
        let tol = 1e-5 + rounding_spread(quad);
        for k in 0..4 {
            assert!(
                f64::from((fa.colour[k] - fd.colour[k]).abs()) <= tol,
                "adaptive {:?} and descent {:?} differ for {}",
                fa.colour,
                fd.colour,
                what(&a.0)
            );
        }
    }
    let reference = fd
        .filter(|f| !f.coarsened)
        .or((!fa.coarsened).then_some(fa));
    // the 3 delta over-cover bound is of an area's strips: a line or point
    // footprint (a quad of no area) is integrated along its segment, and
    // strips and the descent split a segment that ends a hair past a texel
    // edge differently (filter_extreme's `line-ends-a-hair-past-an-edge`:
    // 5e-5 apart at delta 4e-309)
    if let (Some(fs), Some(r)) = (fs, reference)
        && !fs.coarsened
        && delta <= 0.5
        && fa.kind == fragtex::lookup::quad::Kind::Area
    {
        for (k, (&l, &h)) in lo.iter().zip(&fx.hi).enumerate() {
            let bound = 5.0 * delta * f64::from(h - l) + 1e-5;
            assert!(
                f64::from((fs.colour[k] - r.colour[k]).abs()) <= bound,
                "strips {:?} and the exact-coverage modes' {:?} differ by more than 5 delta for {}",
                fs.colour,
                r.colour,
                what(&a.0)
            );
        }
    }
}

/// How far two exact-coverage integrations of one footprint may drift
/// apart by rounding alone, relative to the texels' contrast (at most 1
/// in the fixtures). Each outline coordinate is rounded to about
/// `ε ext` (ext: the bounding box's larger side), which moves the outline
/// and sweeps up to `ε ext P` of area against a mean that divides by `S`.
/// A sliver (`S` far below `ext P`) is ill-conditioned this way:
/// `fuzz/regressions/filter_extreme/sliver-modes-differ-by-rounding` (0.42
/// long, 1e-10 wide at one end) has `ε ext P / S = 4.3e-6` and its modes
/// differ by 1.2e-5. Ordinary footprints get about `1e-13`.
fn rounding_spread(quad: &fragtex::Quad) -> f64 {
    let Ok(fp) = fragtex::lookup::quad::Footprint::new(quad) else {
        return 0.0;
    };
    let b = fp.bbox;
    let ext = (b.x1 - b.x0).max(b.y1 - b.y0);
    64.0 * f64::EPSILON * ext * fp.perimeter / fp.area
}

const WRAPS: [Wrap; 4] = [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror, Wrap::Black];

/// `filter_footprint` over footprints of the sizes hosts send: a
/// parallelogram from a sixteenth of a texel to 512 texels long, up to 64
/// times thinner, at any angle, its corners moved by up to 0.4 of its
/// width (or, one input in eight, of its length: any quad), within three
/// tiles of the origin; the deltas renderers use; the default budget
/// (one input in eight a small one). Every input runs the adaptive mode
/// (what hosts call); the descent runs on every footprint up to 32 texels
/// long and one longer in 16 (unless the adaptive mode took the descent
/// itself), the strips on one input in 32 ([`compare_modes`]): cheap per
/// input, so the lookup's paths get millions of executions a minute
/// (`scripts/fuzz.sh` builds this target without compare tracing).
pub fn filter(data: &[u8]) {
    let mut b = Bytes(data);
    let sel = b.u8();
    let fx = &host_fixtures()[usize::from(sel & 3) % 3];
    let wrap = [
        WRAPS[usize::from((sel >> 2) & 3)],
        WRAPS[usize::from((sel >> 4) & 3)],
    ];
    let magnification = if sel & 0x40 == 0 {
        Magnification::Box
    } else {
        Magnification::Bilinear
    };
    let wild = sel & 0x80 != 0 && b.0.first().is_some_and(|x| x & 7 == 0);
    let dsel = b.u8();
    let delta = [0.5, 0.2, 0.1, 0.05, 0.05, 0.02, 0.01, 0.005][usize::from(dsel & 7)];
    let budget = if dsel >> 3 >= 28 {
        1 << (dsel >> 3 & 3)
    } else {
        fragtex::lookup::filter::DEFAULT_BUDGET
    };
    let tree = fx.texture.tree();
    let (w, h) = (f64::from(tree.width()), f64::from(tree.height()));
    let centre = [
        f64::from(b.u16()) / 65536.0 * 6.0 - 3.0,
        f64::from(b.u16()) / 65536.0 * 6.0 - 3.0,
    ];
    // long side 2^-4 .. 2^9 texels, short side down to 1/64 of it
    let long = (f64::from(b.u8()) / 255.0 * 13.0 - 4.0).exp2();
    let short = long / (f64::from(b.u8()) / 255.0 * 6.0).exp2();
    let angle = f64::from(b.u16()) / 65536.0 * std::f64::consts::TAU;
    let (c, s) = (angle.cos(), angle.sin());
    let u = [c * long / 2.0, s * long / 2.0];
    let v = [-s * short / 2.0, c * short / 2.0];
    let jitter = if wild { long } else { short } * 0.4 / 128.0;
    let mut quad = [[0.0; 2]; 4];
    for (k, (su, sv)) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .into_iter()
        .enumerate()
    {
        let j = [f64::from(b.u8() as i8), f64::from(b.u8() as i8)];
        let texels = [
            su * u[0] + sv * v[0] + j[0] * jitter,
            su * u[1] + sv * v[1] + j[1] * jitter,
        ];
        quad[k] = [centre[0] + texels[0] / w, centre[1] + texels[1] / h];
    }
    // descent on every footprint up to 32 texels long and one in 16
    // longer; strips on one in 32 (up to 64 texels, delta >= 0.02)
    let p = b.u8();
    let plan = Plan {
        descent: (long <= 32.0 || p & 15 == 0).then_some(budget),
        strips: (p & 31 == 1 && long <= 64.0 && delta >= 0.02).then_some(budget.min(256)),
    };
    compare_modes(&quad, fx, delta, wrap, magnification, budget, plan);
    // the quad's right neighbour in a row of pixels (its side `d a` is this
    // quad's `b c`), a little wider or narrower, as perspective makes it
    let (ga, gb) = (
        1.0 + f64::from(b.u8() as i8) / 512.0,
        1.0 + f64::from(b.u8() as i8) / 512.0,
    );
    let [qa, qb, qc, qd] = quad;
    let right = [
        qb,
        [qb[0] + ga * (qb[0] - qa[0]), qb[1] + ga * (qb[1] - qa[1])],
        [qc[0] + gb * (qc[0] - qd[0]), qc[1] + gb * (qc[1] - qd[1])],
        qc,
    ];
    compare_shared(&quad, &right, fx, delta, wrap, magnification, budget);
}

/// A row of two pixels looked up with [`filter_footprint_shared`] (the
/// second taking the side it shares with the first) gives each pixel what
/// [`filter_footprint`] gives, to rounding, and fails exactly when it does.
fn compare_shared(
    left: &fragtex::Quad,
    right: &fragtex::Quad,
    fx: &Fixture,
    delta: f64,
    wrap: [Wrap; 2],
    magnification: Magnification,
    budget: u32,
) {
    for weighting in [Weighting::Uniform, Weighting::Projective] {
        let o = FilterOptions {
            wrap,
            mode: Mode::Adaptive,
            magnification,
            budget,
            weighting,
        };
        let mut sides = SharedSides::new();
        for q in [left, right] {
            let alone = filter_footprint(q, &fx.texture, delta, &o);
            let with = filter_footprint_shared(q, &fx.texture, delta, &o, &mut sides);
            match (&alone, &with) {
                (Ok(a), Ok(w)) => {
                    let tol = 1e-5 + rounding_spread(q);
                    for k in 0..4 {
                        assert!(
                            f64::from((a.colour[k] - w.colour[k]).abs()) <= tol,
                            "alone {:?} and with shared sides {:?} differ for {q:?} \
                             (row {left:?}, {right:?}) delta {delta:e} {o:?}",
                            a.colour,
                            w.colour
                        );
                    }
                }
                (Err(_), Err(_)) => {}
                _ => panic!("alone {alone:?}, shared {with:?} for {q:?} delta {delta:e} {o:?}"),
            }
        }
    }
}

/// `filter_footprint` with arbitrary quads (raw f64 bits: NaN, huge, tiny,
/// far away), delta and options. Every input runs the three modes
/// ([`compare_modes`]; the descent's budget capped at 4096, the strips' at
/// 128); the input's mode byte, which chose one mode before the comparison
/// existed, is unused.
pub fn filter_extreme(data: &[u8]) {
    let mut b = Bytes(data);
    let sel = b.u8();
    let small = sel & 0x80 != 0;
    let fx = &extreme_fixtures()[usize::from(sel & 0x7f) % 3];
    let mut quad = [[0.0; 2]; 4];
    for p in &mut quad {
        *p = [b.coord(small), b.coord(small)];
    }
    let delta = if small {
        f64::from(b.u8()) / 64.0 + f64::from(b.u8()) / 16384.0
    } else {
        b.f64()
    };
    let w = b.u8();
    let m = b.u8();
    // Budgets up to 2^13 squares (8x the default): larger ones run the same
    // code for longer, and took four fifths of the target's time (`perf`,
    // the descent's squares) when they reached 2^16.
    let budget = u32::from(u16::from_le_bytes(b.take()) >> 3);
    let wrap = [WRAPS[usize::from(w & 3)], WRAPS[usize::from((w >> 2) & 3)]];
    let magnification = if m & 2 == 0 {
        Magnification::Box
    } else {
        Magnification::Bilinear
    };
    // the descent's and the strips' budgets capped (strips cost ~2 us each)
    let plan = Plan {
        descent: Some(budget.min(4096)),
        strips: Some(budget.min(128)),
    };
    compare_modes(&quad, fx, delta, wrap, magnification, budget, plan);
}

/// SVG parser and vector tree builder. The tree has depth 4 and is built
/// for documents of up to 16 shapes: on the hour-long campaign's corpus
/// (4032 inputs, docs/fuzzing.md) building at depth 6 took 0.83 ms an
/// input against 0.09 ms parsing, 2/3 of it on the 9 % of documents with
/// over 16 shapes, and the rate fell below the 2.8 k a second that 10^7
/// an hour needs. The 17th layer runs the builder's code the 16th does,
/// and depth 4 reaches full-depth leaves, sweeps and chains as depth 6
/// does; every document is still parsed whole.
pub fn svg(data: &[u8]) {
    const DEPTH: u8 = 4;
    const MAX_BUILD_SHAPES: usize = 16;
    let Ok((tex, _warnings)) = fragtex::texture::svg::parse_svg_for_depth(data, DEPTH) else {
        return;
    };
    if tex.shapes.len() > MAX_BUILD_SHAPES {
        return;
    }
    if let Ok(tree) = fragtex::build_vector_tree(&tex, DEPTH, None) {
        assert!(tree.mean().iter().all(|c| c.is_finite()));
        probe(&Texture::new(tree));
    }
}

/// Image decoders (PNG, JPEG, EXR, TIFF and `.tx`) and the raster tree builder. Inputs whose
/// header claims more than 2^16 pixels (256 x 256: several TIFF tiles and
/// PNG rows of every filter still fit) are skipped: decoding them is slow,
/// not wrong, and costs the campaign most of its executions (34 k a minute
/// at 2^20, docs/fuzzing.md).
pub fn image(data: &[u8]) {
    const MAX_PIXELS: u64 = 1 << 16;
    if data.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        if let Some((w, h)) = fragtex::load::exr_dimensions(data)
            && w as u64 * h as u64 > MAX_PIXELS
        {
            return;
        }
    } else if fragtex::texture::tiff::is_tiff(data) {
        if let Some((w, h)) = fragtex::texture::tiff::tiff_dimensions(data)
            && u64::from(w) * u64::from(h) > MAX_PIXELS
        {
            return;
        }
    } else if let Ok(r) = image::ImageReader::new(std::io::Cursor::new(data)).with_guessed_format()
        && let Ok((w, h)) = r.into_dimensions()
        && u64::from(w) * u64::from(h) > MAX_PIXELS
    {
        return;
    }
    // Both colour spaces decode; the tree is built once, and only for
    // images up to 2^12 pixels (64 x 64): building and tabling took 70 % of
    // the target's time (`perf`, still at 2^14) and runs the same code for
    // every image of a shape, while the decoders are what the bytes steer.
    const MAX_BUILD_PIXELS: u64 = 1 << 12;
    let decode = |space| fragtex::load::texels_from_bytes(data, Path::new("fuzz"), space);
    let Ok(srgb) = decode(fragtex::ColourSpace::Srgb) else {
        return;
    };
    let linear = decode(fragtex::ColourSpace::Linear).expect("decodes in one colour space only");
    assert_eq!(
        (srgb.width(), srgb.height(), srgb.channels()),
        (linear.width(), linear.height(), linear.channels())
    );
    if u64::from(srgb.width()) * u64::from(srgb.height()) <= MAX_BUILD_PIXELS
        && let Ok(tree) = build_texture(&srgb, None)
    {
        probe(&tree);
    }
}
