//! The scene loader's fuzz target body, shared by `fuzz/fuzz_targets/usd.rs`
//! (libFuzzer) and by `render/tests/fuzz_corpus_usd.rs`, which replays its
//! corpus and regressions on each test run.

use fragtex_render::scene::guard::Limits;

/// The in-process checks' bounds for fuzzing: the defaults but for at most
/// 4096 prim-index nodes per layer (openusd 0.6 composes about 10^4 nodes a
/// second, so a fan-out input is an error within a second, not a timeout)
/// and 1 MiB layers (an input can name files on disk).
pub const FUZZ_LIMITS: Limits = Limits {
    max_depth: 256,
    max_nesting: 320,
    max_nodes: 4096,
    max_layer_bytes: 1 << 20,
};

/// USD scene loader on text, crate and package inputs (by their first
/// bytes: `PXR-USDC` a `.usdc`, `PK\x03\x04` a `.usdz`, anything else a
/// `.usda`), through a scratch file since the loader opens paths; the
/// in-process path of `fragtex render --trusted-scene`: every layer checked
/// ([`fragtex_render::scene::guard`]), then openusd. The loader catches
/// panics inside openusd and returns them as errors; libFuzzer's panic hook
/// would abort on those caught panics too, so the fuzz binary installs a
/// quiet hook first (`fuzz_targets/usd.rs`): a panic that escapes the
/// loader still fails the run, and an abort, a stack overflow or a hang
/// inside openusd (what the checks exist to prevent) fails it too.
pub fn usd(data: &[u8]) {
    let ext = if data.starts_with(b"PXR-USDC") {
        "usdc"
    } else if data.starts_with(b"PK\x03\x04") {
        "usdz"
    } else {
        "usda"
    };
    let path = std::env::temp_dir().join(format!("fragtex-fuzz-{}.{ext}", std::process::id()));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let _ = fragtex_render::scene::usd::load_with(&path, None, &FUZZ_LIMITS);
    let _ = std::fs::remove_file(&path);
}
