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

/// Binary usdc inputs are skipped by the `usd` target (see
/// `fuzz/known-issues/README.md`); the one that made openusd panic is
/// replayed here directly: the loader must turn the panic into an error.
#[test]
fn usdc_reader_panic_is_an_error() {
    let root = fuzz_dir();
    let bad = root.join("regressions/usd/usdc-reader-index-panic.usdc");
    let e = fragtex_render::scene::usd::load(&bad).expect_err("crafted usdc");
    assert!(e.contains("USD reader failed"), "{e}");
    let good = root.join("corpus/usd/tiny.usdc");
    let s = fragtex_render::scene::usd::load(&good).expect("seed usdc loads");
    assert!(!s.prims.is_empty());
}
