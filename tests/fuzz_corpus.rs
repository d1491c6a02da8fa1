//! Replays every seed-corpus and regression input under `fuzz/corpus/TARGET`
//! and `fuzz/regressions/TARGET` through the fuzz targets' own code
//! (`fuzz/targets.rs`), without libFuzzer, on every test run. A target
//! panics if the library misbehaves on an input. (The scene loader's corpus
//! is replayed by `render/tests/fuzz_corpus_usd.rs`.)

#[path = "../fuzz/targets.rs"]
mod targets;

use std::path::Path;

fn replay(target: &str, run: fn(&[u8])) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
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
fn packed_corpus() {
    replay("packed", targets::packed);
}

#[test]
fn filter_corpus() {
    replay("filter", targets::filter);
}

#[test]
fn filter_extreme_corpus() {
    replay("filter_extreme", targets::filter_extreme);
}

#[test]
fn svg_corpus() {
    replay("svg", targets::svg);
}

#[test]
fn image_corpus() {
    replay("image", targets::image);
}
