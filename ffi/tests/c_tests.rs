//! Builds the C and C++ tests in `tests/c` (the renderer's, `test_render.c`,
//! with the ffi crate's default `render` feature) against the static library cargo
//! built for this test run, runs them under AddressSanitizer and
//! UndefinedBehaviorSanitizer, and fails on any failed C assertion (each
//! program prints `N passed, N failed` alone on a line).
//!
//! Needs a C compiler with libasan/libubsan (`CC`, default `cc`; `CXX`,
//! default `c++`). `FRAGTEX_C_TESTS_NO_SANITIZE=1` drops the sanitizers (for
//! toolchains without them); nothing is skipped silently.

mod support;

use std::process::Command;

use support::{Artefacts, compile, count_results, run, workspace_root};

#[test]
fn c_tests_under_sanitizers() {
    let art = Artefacts::locate();
    let root = workspace_root();
    let dir = support::scratch("c-tests");
    support::write_fixtures(&dir);
    let inc = root.join("include");
    let cdir = root.join("tests/c");
    let san = support::sanitize_flags();

    let mut failures = Vec::new();
    for (src, cpp) in [
        ("test_fragtex.c", false),
        ("test_threads.c", false),
        ("test_packed.c", false),
        ("test_open_threads.c", false),
        ("test_texture_system.c", false),
        ("test_render.c", false),
        ("test_scene_guard.c", false),
        ("test_cpp.cpp", true),
    ] {
        let renders = matches!(src, "test_render.c" | "test_scene_guard.c");
        if renders && !cfg!(feature = "render") {
            eprintln!("{src} not built: the `render` feature is off");
            continue;
        }
        let exe = dir.join(src.split('.').next().unwrap_or(src));
        let std = if cpp { "-std=c++17" } else { "-std=c99" };
        let mut args: Vec<String> = [std, "-Wall", "-Wextra", "-Werror", "-pedantic", "-g", "-O1"]
            .map(String::from)
            .to_vec();
        args.extend(san.iter().cloned());
        args.push(format!("-I{}", inc.display()));
        args.push(format!("-I{}", cdir.display()));
        args.push(cdir.join(src).display().to_string());
        args.push(art.staticlib.display().to_string());
        args.extend(support::NATIVE_STATIC_LIBS.iter().map(|s| s.to_string()));
        args.push("-o".into());
        args.push(exe.display().to_string());
        compile(cpp, &args);

        let mut cmd = Command::new(&exe);
        // test_render.c reads the shipped scenes, test_scene_guard.c the
        // hostile ones too; the others ignore them
        cmd.arg(&dir)
            .arg(root.join("examples/scenes"))
            .arg(root.join("fuzz/regressions/usd"))
            .arg(root.join("render/tests/data/cross-layer-fan-out/scene.usda"))
            .env("ASAN_OPTIONS", "detect_leaks=1:halt_on_error=1")
            .env("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1");
        // the isolated scene loader cargo built beside this test (a static
        // libfragtex cannot find it from its own location)
        if let Some(loader) = option_env!("CARGO_BIN_EXE_fragtex-scene-loader") {
            cmd.env("FRAGTEX_SCENE_LOADER", loader);
        }
        let (ok, out) = run(&mut cmd, src);
        match count_results(&out) {
            Some((passed, 0)) if ok && passed > 0 => {}
            Some((passed, failed)) => failures.push(format!(
                "{src}: {passed} passed, {failed} failed (exit ok: {ok})"
            )),
            None => failures.push(format!(
                "{src}: no `N passed, N failed` line (exit ok: {ok})"
            )),
        }
    }
    assert!(
        failures.is_empty(),
        "C test failures:\n{}",
        failures.join("\n")
    );
}
