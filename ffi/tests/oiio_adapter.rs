//! The OpenImageIO adapter (`include/fragtex_oiio.hpp`,
//! `ffi/oiio/fragtex_oiio.cpp`) under AddressSanitizer and
//! UndefinedBehaviorSanitizer: writes the PNG fixtures, turns them into
//! `.tx` files with `maketx`, builds `tests/c/test_oiio.cpp` with the
//! adapter's source against Debian's OpenImageIO 2.4 and the static
//! library of this test run, runs it and fails on any failed check.
//!
//! Needs `libopenimageio-dev`, `pkg-config` and `maketx`
//! (`openimageio-tools`; `FRAGTEX_MAKETX` names another). Without them the
//! test prints SKIPPED and passes, unless `FRAGTEX_REQUIRE_OIIO=1` (CI sets
//! it). `ASAN_OPTIONS` has `new_delete_type_mismatch=0`: OpenImageIO 2.4's
//! own `TextureSystem::destroy` frees its 184-byte implementation through
//! the 1-byte interface type, which ASan reports with or without fragtex.

mod support;

use std::path::Path;
use std::process::Command;

use support::{Artefacts, compile, count_results, run, workspace_root};

fn pkg_config(args: &[&str]) -> Option<String> {
    let out = Command::new("pkg-config").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

fn skip_or_fail(msg: &str) {
    assert!(
        std::env::var_os("FRAGTEX_REQUIRE_OIIO").is_none(),
        "FRAGTEX_REQUIRE_OIIO is set but {msg}"
    );
    eprintln!("SKIPPED oiio_adapter: {msg}");
}

/// `maketx` the fixture `ts/NAME.png` into `ts/NAME.tx`.
fn maketx(exe: &str, ts: &Path, name: &str) {
    let (ok, out) = run(
        Command::new(exe)
            .arg("-o")
            .arg(ts.join(format!("{name}.tx")))
            .arg(ts.join(format!("{name}.png"))),
        &format!("maketx {name}.png"),
    );
    assert!(ok, "maketx {name}.png failed:\n{out}");
}

#[test]
fn oiio_adapter_under_sanitizers() {
    let Some(flags) = pkg_config(&["--cflags", "--libs", "OpenImageIO"]) else {
        return skip_or_fail(
            "OpenImageIO not found by pkg-config (apt-get install -y libopenimageio-dev pkg-config)",
        );
    };
    let exe = std::env::var("FRAGTEX_MAKETX").unwrap_or_else(|_| "maketx".into());
    if Command::new(&exe).arg("--help").output().is_err() {
        return skip_or_fail(&format!(
            "{exe} cannot run (apt-get install -y openimageio-tools)"
        ));
    }
    let art = Artefacts::locate();
    let root = workspace_root();
    let dir = support::scratch("oiio-adapter");
    support::write_fixtures(&dir);
    let ts = dir.join("ts");
    for name in [
        "red",
        "udim.1001",
        "udim.1002",
        "udim.1011",
        "v",
        "v_next",
        "ramp",
        "n0",
        "n1",
        "n2",
        "n3",
        "rgba",
    ] {
        maketx(&exe, &ts, name);
    }

    let bin = dir.join("test_oiio");
    let mut args: Vec<String> = ["-std=c++17", "-Wall", "-Wextra", "-Werror", "-g", "-O1"]
        .map(String::from)
        .to_vec();
    args.extend(support::sanitize_flags());
    args.push(format!("-I{}", root.join("include").display()));
    args.push(format!("-I{}", root.join("tests/c").display()));
    args.push(root.join("tests/c/test_oiio.cpp").display().to_string());
    args.push(root.join("ffi/oiio/fragtex_oiio.cpp").display().to_string());
    args.extend(flags.split_whitespace().map(String::from));
    args.push(art.staticlib.display().to_string());
    args.extend(support::NATIVE_STATIC_LIBS.iter().map(|s| s.to_string()));
    args.push("-pthread".into());
    args.push("-o".into());
    args.push(bin.display().to_string());
    compile(true, &args);

    let (ok, out) = run(
        Command::new(&bin)
            .arg(&dir)
            .env(
                "ASAN_OPTIONS",
                "detect_leaks=1:halt_on_error=1:new_delete_type_mismatch=0",
            )
            .env("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1"),
        "test_oiio",
    );
    match count_results(&out) {
        Some((passed, 0)) if ok && passed > 0 => {}
        other => panic!("test_oiio: {other:?} (exit ok: {ok})\n{out}"),
    }
}
