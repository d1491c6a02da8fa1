//! Replays the `usd` fuzz target's seed corpus and regressions
//! (`fuzz/corpus/usd`, `fuzz/regressions/usd`) through the target's own code
//! (`fuzz/usd_target.rs`), without libFuzzer, on every test run.

#[path = "../../fuzz/usd_target.rs"]
mod targets;

use std::path::{Path, PathBuf};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz")
}

fn replay(target: &str, run: fn(&[u8])) {
    let root = fuzz_dir();
    let mut count = 0;
    for dir in ["corpus", "regressions"] {
        let d = root.join(dir).join(target);
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        let mut files: Vec<_> = entries.filter_map(|e| e.ok()).map(|e| e.path()).collect();
        files.sort();
        for f in files.iter().filter(|f| f.is_file()) {
            let data = std::fs::read(f).unwrap();
            let name = f.display().to_string();
            let r = std::panic::catch_unwind(|| run(&data));
            assert!(r.is_ok(), "{target}: {name} fails");
            count += 1;
        }
    }
    // the seed corpora are in the repository: an empty one means a bad path
    assert!(
        count > 0,
        "{target}: no corpus files under {}",
        root.display()
    );
}

#[test]
fn usd_corpus() {
    replay("usd", targets::usd);
}

/// The usdc that made openusd's reader panic (an index out of range) is
/// refused before openusd reads it, by name of the table at fault; the
/// seed it was mutated from loads.
#[test]
fn usdc_reader_panic_is_an_error() {
    let root = fuzz_dir();
    let bad = root.join("regressions/usd/usdc-reader-index-panic.usdc");
    let e = fragtex_render::scene::usd::load(&bad).expect_err("crafted usdc");
    assert!(
        e.contains("refused before reading") && e.contains("FIELDSETS"),
        "{e}"
    );
    let good = root.join("corpus/usd/tiny.usdc");
    let s = fragtex_render::scene::usd::load(&good).expect("seed usdc loads");
    assert!(!s.prims.is_empty());
}

/// Every seed loads through the fuzz target's bounds (a seed the checks
/// refused would only teach the fuzzer the error path).
#[test]
fn usd_seeds_load_within_the_fuzz_limits() {
    let dir = fuzz_dir().join("corpus/usd");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        let s = fragtex_render::scene::usd::load_with(&p, None, &targets::FUZZ_LIMITS)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(!s.prims.is_empty(), "{}", p.display());
        n += 1;
    }
    assert!(n >= 10, "{n} seeds");
}
