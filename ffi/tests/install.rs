//! `ffi/install.sh PREFIX` into a temporary prefix, then build
//! `examples/c_host/c_host.c` and `examples/c_render/c_render.c` exactly as
//! a host would: `cc c_host.c $(pkg-config --cflags --libs fragtex)`, and
//! run them.
//! Needs `pkg-config` on PATH (Debian: `apt-get install -y pkg-config`).

mod support;

use std::process::Command;

use support::{Artefacts, run, workspace_root};

#[test]
fn install_and_build_a_host_with_pkg_config() {
    let art = Artefacts::locate();
    let root = workspace_root();
    let dir = support::scratch("install");
    let prefix = dir.join("prefix");

    let (ok, out) = run(
        Command::new("sh")
            .arg(root.join("ffi/install.sh"))
            .arg(&prefix)
            .env("FRAGTEX_LIB_DIR", &art.dir),
        "install.sh",
    );
    assert!(ok, "install.sh failed:\n{out}");
    for f in [
        "include/fragtex.h",
        "lib/libfragtex.a",
        "lib/libfragtex.so",
        "lib/pkgconfig/fragtex.pc",
        "libexec/fragtex/fragtex-scene-loader",
    ] {
        assert!(prefix.join(f).exists(), "{f} not installed");
    }

    let pc = prefix.join("lib/pkgconfig");
    let host = root.join("examples/c_host/c_host.c");
    let exe = dir.join("c_host");
    let cc = support::compiler(false);
    // the README's command, through a shell so $(...) is expanded as a
    // host's build would
    let script = format!(
        "{cc} -std=c99 -Wall -Wextra -Werror '{}' $(pkg-config --cflags --libs fragtex) -o '{}'",
        host.display(),
        exe.display()
    );
    let (ok, out) = run(
        Command::new("sh")
            .arg("-c")
            .arg(&script)
            .env("PKG_CONFIG_PATH", &pc),
        "cc c_host.c $(pkg-config ...)",
    );
    assert!(ok, "building c_host failed:\n{script}\n{out}");

    let lib = prefix.join("lib");
    let (ok, out) = run(Command::new(&exe).env("LD_LIBRARY_PATH", &lib), "c_host");
    assert!(ok, "c_host failed:\n{out}");
    // the sliver over the 8-texel checker: a grey between black and white
    let v: f32 = out
        .split("rgba = ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no rgba in c_host output:\n{out}"));
    assert!(v > 0.0 && v < 1.0, "{out}");

    // the installed shared library is the one that ran
    let (ok, out) = run(
        Command::new("sh")
            .arg("-c")
            .arg(format!("ldd '{}'", exe.display()))
            .env("LD_LIBRARY_PATH", &lib),
        "ldd c_host",
    );
    assert!(ok && out.contains(&lib.display().to_string()), "{out}");

    // the renderer example, through the installed library: the horizon
    // scene at 64 x 48 has no lights, so no shadow rays. The scene loads
    // in the installed isolated loader, which the shared library finds
    // from its own location (../libexec/fragtex/)
    if !cfg!(feature = "render") {
        eprintln!("c_render not built: the `render` feature is off");
        return;
    }
    let exe = dir.join("c_render");
    let script = format!(
        "{cc} -std=c99 -Wall -Wextra -Werror '{}' $(pkg-config --cflags --libs fragtex) -o '{}'",
        root.join("examples/c_render/c_render.c").display(),
        exe.display()
    );
    let (ok, out) = run(
        Command::new("sh")
            .arg("-c")
            .arg(&script)
            .env("PKG_CONFIG_PATH", &pc),
        "cc c_render.c $(pkg-config ...)",
    );
    assert!(ok, "building c_render failed:\n{script}\n{out}");
    let png = dir.join("horizon.png");
    let (ok, out) = run(
        Command::new(&exe)
            .arg(root.join("examples/scenes/horizon.usda"))
            .arg(&png)
            .args(["64", "48"])
            .env("LD_LIBRARY_PATH", &lib)
            .env_remove("FRAGTEX_SCENE_LOADER")
            .env_remove("FRAGTEX_SCENE_ISOLATION"),
        "c_render",
    );
    assert!(ok, "c_render failed:\n{out}");
    assert!(out.contains(", 64x48,"), "{out}");
    assert!(out.contains("rays: 3185 corner,"), "{out}");
    assert!(out.contains(" 0 shadow"), "{out}");
    let img = image::open(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
    assert_eq!((img.width(), img.height()), (64, 48));
}
