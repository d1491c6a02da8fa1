//! `ffi/install.sh PREFIX` into a temporary prefix, then build
//! `examples/c_host/c_host.c` and `examples/c_render/c_render.c` exactly as
//! a host would: `cc c_host.c $(pkg-config --cflags --libs fragtex)`, and
//! run them; and, with OpenImageIO, `examples/oiio_host` the same way
//! through the installed adapter: `c++ oiio_host.cpp $(pkg-config --cflags
//! --libs fragtex-oiio)`.
//! Needs `pkg-config` on PATH (Debian: `apt-get install -y pkg-config`);
//! the OpenImageIO part is skipped without `libopenimageio-dev` unless
//! `FRAGTEX_REQUIRE_OIIO=1`.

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

    oiio_host_through_pkg_config(&dir, &prefix);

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

/// The OpenImageIO host built against the installed adapter with nothing
/// but `pkg-config --cflags --libs fragtex-oiio`, run on a small texture.
fn oiio_host_through_pkg_config(dir: &std::path::Path, prefix: &std::path::Path) {
    let pc = prefix.join("lib/pkgconfig");
    if !prefix.join("lib/pkgconfig/fragtex-oiio.pc").exists() {
        assert!(
            std::env::var_os("FRAGTEX_REQUIRE_OIIO").is_none(),
            "FRAGTEX_REQUIRE_OIIO is set but install.sh did not install fragtex-oiio"
        );
        eprintln!("SKIPPED fragtex-oiio host: install.sh found no OpenImageIO");
        return;
    }
    for f in [
        "include/fragtex_oiio.hpp",
        "lib/libfragtex_oiio.so",
        "lib/libfragtex_oiio.a",
    ] {
        assert!(prefix.join(f).exists(), "{f} not installed");
    }
    let root = workspace_root();
    let exe = dir.join("oiio_host");
    let cxx = support::compiler(true);
    let script = format!(
        "{cxx} -std=c++17 -O1 -Wall -Wextra '{}' $(pkg-config --cflags --libs fragtex-oiio) -pthread -o '{}'",
        root.join("examples/oiio_host/oiio_host.cpp").display(),
        exe.display()
    );
    let (ok, out) = run(
        Command::new("sh")
            .arg("-c")
            .arg(&script)
            .env("PKG_CONFIG_PATH", &pc),
        "c++ oiio_host.cpp $(pkg-config ... fragtex-oiio)",
    );
    assert!(ok, "building oiio_host failed:\n{script}\n{out}");
    let png = dir.join("small.png");
    image::GrayImage::from_fn(64, 64, |x, y| {
        image::Luma([if ((x >> 3) + (y >> 3)) % 2 == 0 {
            255
        } else {
            0
        }])
    })
    .save(&png)
    .unwrap();
    let lib = prefix.join("lib");
    let (ok, out) = run(
        Command::new(&exe)
            .arg("--out")
            .arg(dir.join("oiio-out"))
            .args([
                "--ref-n",
                "4",
                "--textures",
                "none",
                "--width",
                "64",
                "--height",
                "48",
            ])
            .arg("--texture")
            .arg(format!("small={}", png.display()))
            .env("LD_LIBRARY_PATH", &lib),
        "oiio_host",
    );
    assert!(ok, "oiio_host failed:\n{out}");
    for mode in [
        "oiio-trilinear",
        "oiio-aniso16",
        "fragtex",
        "fragtex-bilinear",
    ] {
        assert!(
            out.lines().any(|l| {
                let mut w = l.split_whitespace();
                w.next() == Some("small") && w.next() == Some(mode)
            }),
            "no line for {mode}:\n{out}"
        );
    }
    let (ok, out) = run(
        Command::new("sh")
            .arg("-c")
            .arg(format!("ldd '{}'", exe.display()))
            .env("LD_LIBRARY_PATH", &lib),
        "ldd oiio_host",
    );
    assert!(
        ok && out.contains(&lib.join("libfragtex_oiio.so.0").display().to_string()),
        "{out}"
    );
}
