//! Build and run `examples/oiio_host` (the OpenImageIO drop-in proof: every
//! lookup through `OIIO::TextureSystem::texture()`, the fragtex modes on
//! the adapter of `ffi/oiio`) against the static library of this test run,
//! and assert, measured, that fragtex's RMSE on the checker (pixels below
//! the horizon) is below OpenImageIO trilinear's (`oiio_host --check`).
//!
//! Needs Debian's `libopenimageio-dev` and `pkg-config`. Without them the
//! test prints SKIPPED and passes, unless `FRAGTEX_REQUIRE_OIIO=1` (CI sets
//! it), which turns a missing OpenImageIO into a failure.
//! It renders both textures with a 32 x 32 reference (self-error ~0.003
//! checker, ~0.005 zoneplate), about a minute on 2 cores (75 s on a loaded
//! one); `FRAGTEX_OIIO_REF_N` and `FRAGTEX_OIIO_TEXTURES` (e.g. `checker`)
//! override, e.g.
//! `FRAGTEX_OIIO_REF_N=16 FRAGTEX_OIIO_TEXTURES=checker` for a ~10 s run.

mod support;

use std::process::Command;

use support::{Artefacts, compile, run, workspace_root};

fn pkg_config(args: &[&str]) -> Option<String> {
    let out = Command::new("pkg-config").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

#[test]
fn oiio_host_fragtex_beats_trilinear_on_checker() {
    let Some(flags) = pkg_config(&["--cflags", "--libs", "OpenImageIO"]) else {
        let msg = "OpenImageIO not found by pkg-config (apt-get install -y libopenimageio-dev pkg-config)";
        assert!(
            std::env::var_os("FRAGTEX_REQUIRE_OIIO").is_none(),
            "FRAGTEX_REQUIRE_OIIO is set but {msg}"
        );
        eprintln!("SKIPPED oiio_host: {msg}");
        return;
    };
    let art = Artefacts::locate();
    let root = workspace_root();
    let dir = support::scratch("oiio-host");
    let exe = dir.join("oiio_host");
    let mut args: Vec<String> = ["-std=c++17", "-O2", "-Wall", "-Wextra"]
        .map(String::from)
        .to_vec();
    args.push(format!("-I{}", root.join("include").display()));
    args.push(
        root.join("examples/oiio_host/oiio_host.cpp")
            .display()
            .to_string(),
    );
    args.push(root.join("ffi/oiio/fragtex_oiio.cpp").display().to_string());
    args.extend(flags.split_whitespace().map(String::from));
    args.push(art.staticlib.display().to_string());
    args.extend(support::NATIVE_STATIC_LIBS.iter().map(|s| s.to_string()));
    args.push("-pthread".into());
    args.push("-o".into());
    args.push(exe.display().to_string());
    compile(true, &args);

    let ref_n = std::env::var("FRAGTEX_OIIO_REF_N").unwrap_or_else(|_| "32".into());
    let textures =
        std::env::var("FRAGTEX_OIIO_TEXTURES").unwrap_or_else(|_| "checker,zoneplate".into());
    let (ok, out) = run(
        Command::new(&exe).arg("--out").arg(dir.join("out")).args([
            "--ref-n",
            &ref_n,
            "--textures",
            &textures,
            "--check",
        ]),
        "oiio_host",
    );
    assert!(
        out.contains("CHECK fragtex RMSE below horizon < oiio-trilinear on checker: PASS"),
        "fragtex did not beat OpenImageIO trilinear on the checker:\n{out}"
    );
    assert!(ok, "oiio_host failed:\n{out}");
}
