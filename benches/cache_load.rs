//! The texture cache's load test at full size (`docs/benchmarks.md`,
//! "Texture cache"): generated RGB textures packed to `.ftree` files
//! (kept in `--dir` between runs), lookups from several threads through
//! one capped cache, every result compared bit for bit with an uncapped
//! single-threaded run. `tests/cache.rs` runs a small version.
//!
//! ```text
//! cargo bench --bench cache_load -- [--textures 200] [--size 2048]
//!     [--cap-mb 256] [--threads 8] [--lookups 400000] [--dir DIR]
//! ```
//!
//! Prints the mismatches (must be 0), the cache's counters, the times and
//! the process's peak RSS (`VmHWM`) against the cap.

mod common;

#[path = "common/load.rs"]
mod load;

use common::{arg, status_mb};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--list") {
        return;
    }
    let l = load::Load {
        textures: arg(&args, "--textures", 200),
        size: arg(&args, "--size", 2048),
        cap_bytes: arg::<u64>(&args, "--cap-mb", 256) << 20,
        threads: arg(&args, "--threads", 8),
        lookups: arg(&args, "--lookups", 400_000),
        dir: arg(
            &args,
            "--dir",
            std::env::temp_dir().join("fragtex-cache-load"),
        ),
    };
    let (horizon, _) = common::horizon_quads(1);
    let r = load::run(&l, &horizon);
    let s = r.stats;
    println!(
        "{} textures {s}^2 RGB ({:.0} MB of files), cap {} MiB, {} threads, {} lookups: \
         {} mismatches; generate {:.1} s, reference (1 thread, uncapped) {:.2} s, \
         capped {:.2} s; hits {}, misses {}, evictions {}, loads {:.2} s; \
         resident texture bytes peak (sampled) {:.1} MB, after trim {:.1} MB; \
         process peak RSS {:.0} MB",
        l.textures,
        r.file_bytes as f64 / 1e6,
        l.cap_bytes >> 20,
        l.threads,
        l.lookups,
        r.mismatches,
        r.generate_s,
        r.reference_s,
        r.capped_s,
        s.hits,
        s.misses,
        s.evictions,
        s.load_seconds,
        s.peak_resident_bytes as f64 / 1e6,
        r.resident_after_trim as f64 / 1e6,
        status_mb("VmHWM:"),
        s = l.size,
    );
    if r.mismatches != 0 {
        std::process::exit(1);
    }
}
