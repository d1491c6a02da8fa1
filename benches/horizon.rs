//! The horizon frame's lookups, timed on one thread: every pixel quad below
//! the horizon of `shared/docs/horizon.md` (512 x 384, computed from its
//! formulas, no renderer), one `filter_footprint` each, for a texture of a
//! chosen kind and size, built in memory or opened from a packed file.
//!
//! ```text
//! cargo bench --bench horizon -- [--texture zoneplate|photo|checker|noise]
//!     [--size N] [--channels C] [--packed] [--delta D] [--mode adaptive|descent|strips]
//!     [--reps R] [--rows STEP] [--save FILE.ftree] [--open FILE.ftree]
//!     [--weighting uniform|projective|both] [--shared] [--compare-shared]
//! ```
//!
//! `--shared` looks the quads up row by row with
//! `filter_footprint_shared` (a pixel's side `d a` taking the integral its
//! left neighbour computed along `b c`); `--compare-shared` times both ways
//! on the same quads, interleaved, and prints the largest difference
//! between their colours.
//!
//! `--weighting both` times the two weightings on the same quads, the passes
//! interleaved (uniform, projective, uniform, ...), and prints both frames
//! and their ratio: the figure `docs/study.md` quotes for what the pixel's
//! own measure costs.
//!
//! Prints the frame time (fastest of `--reps` passes), the median and p99
//! lookup, mean fragments, the texture's bytes, the process's peak RSS and
//! a digest of every colour's bits (equal digests: bit-identical lookups).
//! `--packed` saves the built texture to a temporary `.ftree` and opens it
//! mapped; `--save` keeps that file; `--open` skips the build and opens an
//! existing file (then the resident set after the frame is what the frame
//! touched of it: "RSS now").
//! `noise` is the zone plate plus per-texel noise of `examples/big_texture.rs`
//! (detail at every scale, no uniform squares): the texture of the scaling
//! measurements.

mod common;

use std::hint::black_box;
use std::time::Instant;

use common::{arg, horizon_quads, opt_arg, status_mb};
use fragtex::texture::colour::ColourSpace;
use fragtex::{
    FilterOptions, Mode, SharedSides, Texels, Weighting, build_texture, filter_footprint,
    filter_footprint_shared, packed,
};

/// 8-bit code of texel `(x, y)` of an `n x n` texture of `kind`, channel `c`.
fn code(kind: &str, x: u32, y: u32, n: u32, c: u32) -> u8 {
    let half = f64::from(n) / 2.0;
    let (dx, dy) = (f64::from(x) + 0.5 - half, f64::from(y) + 0.5 - half);
    let plate =
        |amp: f64| 0.5 + amp * (std::f64::consts::PI * (dx * dx + dy * dy) / f64::from(n)).cos();
    // splitmix64 of the texel index and channel
    let hash = || {
        let mut z = (u64::from(y) << 32 | u64::from(x))
            .wrapping_add(u64::from(c).wrapping_mul(0x632B_E59B_D9B4_E019))
            .wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    };
    let v = match kind {
        "checker" => {
            let sq = n / 8;
            f64::from(u8::from(((x / sq) + (y / sq)).is_multiple_of(2)))
        }
        "zoneplate" => plate(0.5),
        "photo" => {
            let (u, v) = (f64::from(x) / f64::from(n), f64::from(y) / f64::from(n));
            0.4 + 0.3 * (6.0 * u + f64::from(c)).sin() * (4.0 * v).cos() + 0.3 * hash()
        }
        "noise" => plate(0.4) + 0.2 * hash() - 0.1,
        other => panic!("unknown texture {other}"),
    };
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn texture(kind: &str, n: u32, channels: u32) -> Vec<u8> {
    let mut v = Vec::with_capacity(n as usize * n as usize * channels as usize);
    for y in 0..n {
        for x in 0..n {
            for c in 0..channels {
                v.push(code(kind, x, y, n, c));
            }
        }
    }
    v
}

/// A quad's anisotropy: its longest edge squared over its area (`L / w`
/// for an `L x w` rectangle; 1 for a square).
fn anisotropy(q: &fragtex::Quad) -> f64 {
    let mut area2 = 0.0;
    let mut longest: f64 = 0.0;
    for i in 0..4 {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        area2 += a[0] * b[1] - b[0] * a[1];
        longest = longest.max((b[0] - a[0]).hypot(b[1] - a[1]));
    }
    longest * longest / (0.5 * area2.abs()).max(f64::MIN_POSITIVE)
}

/// Per anisotropy class of the footprints (what OpenImageIO's
/// anisotropic filter caps at 16 probes), the lookups, their share of the
/// frame's time, their mean outline steps and descent nodes (the work of
/// the two constructions) and time: where a frame's time goes.
fn where_the_time_goes(quads: &[fragtex::Quad], ns: &[f64], work: &[(u32, u32, bool)]) {
    let total: f64 = ns.iter().sum();
    let classes = [(0.0, 4.0), (4.0, 16.0), (16.0, 64.0), (64.0, f64::INFINITY)];
    for (lo, hi) in classes {
        let (mut n, mut t, mut st, mut nodes, mut finest) = (0usize, 0.0, 0u64, 0u64, 0usize);
        for ((q, ns), (s, v, at_texels)) in quads.iter().zip(ns).zip(work) {
            let a = anisotropy(q);
            if a >= lo && a < hi {
                n += 1;
                t += ns;
                st += u64::from(*s);
                nodes += u64::from(*v);
                finest += usize::from(*at_texels);
            }
        }
        let d = n.max(1) as f64;
        println!(
            "anisotropy {lo}..{hi}: {n} lookups, {:.1}% of the time, {:.2} us a lookup, \
             {:.1} outline steps and {:.1} descent nodes a lookup, {:.0}% at the texels' level",
            100.0 * t / total,
            t / d / 1e3,
            st as f64 / d,
            nodes as f64 / d,
            100.0 * finest as f64 / d,
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    // `cargo bench` passes --bench; nothing else to do for the test harness
    if args.iter().any(|a| a == "--list") {
        return;
    }
    let kind: String = arg(&args, "--texture", "zoneplate".to_string());
    let n: u32 = arg(&args, "--size", 1024);
    let channels: u32 = arg(&args, "--channels", 1);
    let delta: f64 = arg(&args, "--delta", 0.05);
    let reps: usize = arg(&args, "--reps", 3);
    let step: usize = arg(&args, "--rows", 1);
    let mode = match arg(&args, "--mode", "adaptive".to_string()).as_str() {
        "descent" => Mode::Descent,
        "strips" => Mode::Strips,
        _ => Mode::Adaptive,
    };
    let save: Option<std::path::PathBuf> = opt_arg(&args, "--save");
    let open: Option<std::path::PathBuf> = opt_arg(&args, "--open");
    let packed_file = args.iter().any(|a| a == "--packed") || save.is_some() || open.is_some();

    let t0 = Instant::now();
    let temp = std::env::temp_dir().join(format!("fragtex-horizon-{}.ftree", std::process::id()));
    let path = open.clone().or(save.clone()).unwrap_or(temp);
    let tex = if let Some(p) = &open {
        packed::open(p).expect("open")
    } else {
        let codes = texture(&kind, n, channels);
        let texels = Texels::from_u8(
            &codes,
            n,
            n,
            channels,
            (n * channels) as usize,
            ColourSpace::Linear,
        )
        .expect("texels");
        drop(codes);
        let tex = build_texture(&texels, None).expect("texture");
        drop(texels);
        if packed_file {
            packed::save(&tex, packed::Encoding::Linear, &path).expect("save");
            drop(tex);
            packed::open(&path).expect("open")
        } else {
            tex
        }
    };
    let build_s = t0.elapsed().as_secs_f64();
    let (n, channels) = (tex.tree().width(), u32::from(tex.tree().channels()));
    let depth = i32::from(tex.tree().depth());
    let file_mb = std::fs::metadata(&path).map_or(0.0, |m| m.len() as f64 / 1e6);

    let (quads, _) = horizon_quads(step);
    let weighting = arg(&args, "--weighting", "uniform".to_string());
    if weighting == "both" {
        let o = |weighting| FilterOptions {
            mode,
            weighting,
            ..FilterOptions::default()
        };
        let mut best = [f64::INFINITY; 2];
        for _ in 0..reps.max(1) {
            for (b, w) in best
                .iter_mut()
                .zip([Weighting::Uniform, Weighting::Projective])
            {
                let o = o(w);
                let t = Instant::now();
                for q in &quads {
                    black_box(filter_footprint(black_box(q), &tex, delta, &o).expect("lookup"));
                }
                *b = b.min(t.elapsed().as_secs_f64());
            }
        }
        println!(
            "texture {kind} {n}x{n}x{channels} mode {mode:?} delta {delta}: {} lookups, \
             uniform {:.4} s, projective {:.4} s (best of {reps}, interleaved): {:.3}x",
            quads.len(),
            best[0],
            best[1],
            best[1] / best[0]
        );
        return;
    }
    let o = FilterOptions {
        mode,
        weighting: if weighting == "projective" {
            Weighting::Projective
        } else {
            Weighting::Uniform
        },
        ..FilterOptions::default()
    };
    if args.iter().any(|a| a == "--compare-shared") {
        compare_shared(&quads, &tex, delta, &o, reps);
        return;
    }
    let shared = args.iter().any(|a| a == "--shared");
    let mut sides = SharedSides::new();
    let mut best = f64::INFINITY;
    let mut ns = Vec::with_capacity(quads.len());
    let mut frags = 0u64;
    let mut steps = Vec::with_capacity(quads.len());
    // FNV-1a over every colour's bits in the last pass: equal digests before
    // and after a change show it left every lookup bit-identical
    let mut digest = 0xcbf2_9ce4_8422_2325u64;
    for rep in 0..reps.max(1) {
        let last = rep + 1 == reps.max(1);
        let t = Instant::now();
        for q in &quads {
            let t1 = if last { Some(Instant::now()) } else { None };
            let f = if shared {
                filter_footprint_shared(black_box(q), &tex, delta, &o, &mut sides)
            } else {
                filter_footprint(black_box(q), &tex, delta, &o)
            }
            .expect("lookup");
            if let Some(t1) = t1 {
                ns.push(t1.elapsed().as_nanos() as f64);
                frags += u64::from(f.fragments);
                steps.push((f.outline_steps, f.nodes_visited, f.traversal_level >= depth));
                for v in f.colour {
                    for b in v.to_bits().to_le_bytes() {
                        digest = (digest ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
                    }
                }
            }
            black_box(f);
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    where_the_time_goes(&quads, &ns, &steps);
    ns.sort_by(f64::total_cmp);
    let pct = |p: f64| ns[((ns.len() - 1) as f64 * p).round() as usize] / 1e3;
    println!(
        "texture {kind} {n}x{n}x{channels} {}{} mode {mode:?} delta {delta}: {} lookups, \
         frame {best:.4} s (best of {reps}), median {:.2} us, p99 {:.2} us, \
         {:.1} fragments a lookup, texture {:.1} MB{}, build/open {build_s:.2} s, \
         peak RSS {:.0} MB, RSS now {:.0} MB, colour digest {digest:016x}",
        if packed_file { "packed" } else { "in memory" },
        if shared {
            format!(", shared sides ({} pieces reused)", sides.reused_pieces())
        } else {
            String::new()
        },
        quads.len(),
        pct(0.5),
        pct(0.99),
        frags as f64 / quads.len() as f64,
        tex.bytes() as f64 / 1e6,
        if packed_file {
            format!(" (file {file_mb:.1} MB)")
        } else {
            String::new()
        },
        status_mb("VmHWM:"),
        status_mb("VmRSS:"),
    );
    if packed_file && open.is_none() && save.is_none() {
        drop(tex);
        let _ = std::fs::remove_file(&path);
    }
}

/// The quads looked up one by one and row by row with shared sides,
/// interleaved `reps` times: both frames, their ratio, the pieces reused
/// and the largest colour difference (absolute, and relative to the
/// colour).
fn compare_shared(
    quads: &[fragtex::Quad],
    tex: &fragtex::Texture,
    delta: f64,
    o: &FilterOptions,
    reps: usize,
) {
    let mut best = [f64::INFINITY; 2];
    let (mut diff, mut rel, mut reused) = (0.0f64, 0.0f64, 0);
    let mut alone = Vec::with_capacity(quads.len());
    for rep in 0..reps.max(1) {
        let t = Instant::now();
        alone.clear();
        for q in quads {
            alone.push(filter_footprint(black_box(q), tex, delta, o).expect("lookup"));
        }
        best[0] = best[0].min(t.elapsed().as_secs_f64());
        let mut sides = SharedSides::new();
        let t = Instant::now();
        let mut with = Vec::with_capacity(quads.len());
        for q in quads {
            with.push(
                filter_footprint_shared(black_box(q), tex, delta, o, &mut sides).expect("lookup"),
            );
        }
        best[1] = best[1].min(t.elapsed().as_secs_f64());
        if rep == 0 {
            reused = sides.reused_pieces();
            for (a, b) in alone.iter().zip(&with) {
                for c in 0..4 {
                    let d = f64::from((a.colour[c] - b.colour[c]).abs());
                    diff = diff.max(d);
                    rel = rel.max(d / f64::from(a.colour[c].abs()).max(1e-30));
                }
            }
        }
    }
    println!(
        "{} lookups: alone {:.4} s, shared sides {:.4} s (best of {reps}, interleaved): {:.3}x; \
         {reused} side pieces reused; largest colour difference {diff:.3e} ({rel:.3e} relative)",
        quads.len(),
        best[0],
        best[1],
        best[0] / best[1],
    );
}
