//! The scene loader's fuzz target body, shared by `fuzz/fuzz_targets/usd.rs`
//! (libFuzzer) and by `render/tests/fuzz_corpus_usd.rs`, which replays its
//! corpus and regressions on each test run.

/// USD scene loader (.usda text),
/// through a scratch file since the loader opens paths. The loader catches
/// panics inside openusd and returns them as errors; libFuzzer's panic hook
/// would abort on those caught panics too, so the fuzz binary installs a
/// quiet hook first (`fuzz_targets/usd.rs`): a panic that escapes the
/// loader still fails the run.
///
/// Binary crate files (and usdz packages, which hold them) are skipped:
/// openusd 0.6 aborts on allocation failure for a crafted usdc, which no
/// caller can catch (`fuzz/known-issues/README.md`); fuzzing them would
/// only find that again.
pub fn usd(data: &[u8]) {
    if data.starts_with(b"PXR-USDC") || data.starts_with(b"PK\x03\x04") {
        return;
    }
    let ext = "usda";
    let path = std::env::temp_dir().join(format!("fragtex-fuzz-{}.{ext}", std::process::id()));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let _ = fragtex_render::scene::usd::load(&path);
    let _ = std::fs::remove_file(&path);
}
