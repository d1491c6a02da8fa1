//! Shared helpers of the integration tests that drive C programs: where the
//! library artefacts are, compiling, running and counting results.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// What `rustc --print native-static-libs` lists for the staticlib on Linux
/// (needed when linking `libfragtex.a` into a C program).
pub const NATIVE_STATIC_LIBS: &[&str] = &[
    "-lgcc_s",
    "-lutil",
    "-lrt",
    "-lpthread",
    "-lm",
    "-ldl",
    "-lc",
];

/// The workspace root (the parent of `ffi/`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("ffi/ has a parent")
        .to_path_buf()
}

/// The C library files cargo built for this test run.
pub struct Artefacts {
    /// Directory holding them (`<target>/<profile>`).
    pub dir: PathBuf,
    pub staticlib: PathBuf,
    pub cdylib: PathBuf,
}

impl Artefacts {
    /// Build (once per test binary) and locate `libfragtex.{a,so}` for the
    /// profile this test runs under.
    ///
    /// `cargo test` builds only the Rust test harness of an rlib-less
    /// crate, not its `cdylib`/`staticlib`; so this runs `cargo build
    /// --workspace --lib --tests` with the same profile and target
    /// directory (cargo releases its build lock while tests run). That is
    /// the package and target selection of `cargo test --workspace` (the
    /// test suite's), so features resolve the same way and every
    /// dependency is already built: only the ffi crate's two libraries are
    /// compiled and linked (7 s, where `-p fragtex-ffi` resolved other
    /// features and rebuilt a dozen crates and the renderer for 3 min).
    /// The files land in `<target>/<profile dir>/`, the parent of this
    /// test binary's `deps/`: the default `target/` or any
    /// `CARGO_TARGET_DIR`.
    ///
    /// `FRAGTEX_LIB_DIR` instead names a directory that already holds the
    /// two files (nothing is built).
    pub fn locate() -> Artefacts {
        let dir = match std::env::var_os("FRAGTEX_LIB_DIR") {
            Some(d) => PathBuf::from(d),
            None => {
                let exe = std::env::current_exe().expect("test executable path");
                let deps = exe.parent().expect("deps dir");
                let dir = deps.parent().expect("profile dir").to_path_buf();
                BUILD.call_once(|| build_library(&dir));
                dir
            }
        };
        let a = Artefacts {
            staticlib: dir.join("libfragtex.a"),
            cdylib: dir.join("libfragtex.so"),
            dir,
        };
        for f in [&a.staticlib, &a.cdylib] {
            assert!(f.exists(), "{} missing", f.display());
        }
        a
    }
}

static BUILD: std::sync::Once = std::sync::Once::new();

fn build_library(profile_dir: &Path) {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
    // <target>/debug holds the dev and test profiles; `cargo test` uses test
    let profile = match profile_dir.file_name().and_then(|n| n.to_str()) {
        Some("release") => "release",
        Some("debug") | None => "test",
        Some(other) => other,
    };
    let target_dir = profile_dir.parent().expect("target dir");
    let status = Command::new(&cargo)
        .current_dir(workspace_root())
        .args([
            "build",
            "--workspace",
            "--lib",
            "--tests",
            "--profile",
            profile,
        ])
        .arg("--target-dir")
        .arg(target_dir)
        .status()
        .unwrap_or_else(|e| panic!("cannot run {cargo}: {e}"));
    assert!(
        status.success(),
        "cargo build --workspace --lib --tests --profile {profile} failed"
    );
}

/// A fresh scratch directory for one test, removed when the test passes
/// (kept for inspection when it panics). Sanitized C builds make these
/// hundreds of MB, so leaving them behind fills a CI disk.
pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

pub fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("fragtex-ffi-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    Scratch(dir)
}

/// `grey4.png` (4 x 4 grey, code 17 (x + 4 y)), `junk.png` (not a PNG),
/// and the texture-system fixtures under `ts/` (see
/// `tests/c/test_texture_system.c` for what each holds).
pub fn write_fixtures(dir: &Path) {
    let img = image::GrayImage::from_fn(4, 4, |x, y| image::Luma([(17 * (x + 4 * y)) as u8]));
    img.save(dir.join("grey4.png")).expect("write grey4.png");
    std::fs::write(dir.join("junk.png"), b"not a png").expect("write junk.png");
    write_texture_system_fixtures(&dir.join("ts"));
}

fn rgb(path: &Path, w: u32, h: u32, c: [u8; 3]) {
    image::RgbImage::from_fn(w, h, |_, _| image::Rgb(c))
        .save(path)
        .unwrap_or_else(|e| panic!("write {}: {e}", path.display()));
}

fn grey(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> u8) {
    image::GrayImage::from_fn(w, h, |x, y| image::Luma([f(x, y)]))
        .save(path)
        .unwrap_or_else(|e| panic!("write {}: {e}", path.display()));
}

/// PNG textures for the texture-system tests (C and C++): `red.png` (8 x 8
/// RGB 255, 51, 0), a UDIM set `udim.1001/1002/1011.png` (red, green,
/// blue; 1012 missing), `v.png` / `v_next.png` (grey 51 / 204, for
/// rewriting a file), `ramp.png` (128 x 4, code 2 x), `n0..n3.png` (64 x
/// 64 patterns for the threads test), `rgba.png` (64 x 64, alpha ramp).
pub fn write_texture_system_fixtures(ts: &Path) {
    std::fs::create_dir_all(ts).expect("create ts/");
    rgb(&ts.join("red.png"), 8, 8, [255, 51, 0]);
    rgb(&ts.join("udim.1001.png"), 4, 4, [255, 0, 0]);
    rgb(&ts.join("udim.1002.png"), 4, 4, [0, 255, 0]);
    rgb(&ts.join("udim.1011.png"), 4, 4, [0, 0, 255]);
    grey(&ts.join("v.png"), 4, 4, |_, _| 51);
    grey(&ts.join("v_next.png"), 4, 4, |_, _| 204);
    grey(&ts.join("ramp.png"), 128, 4, |x, _| (2 * x) as u8);
    for k in 0..4 {
        grey(&ts.join(format!("n{k}.png")), 64, 64, |x, y| {
            ((x * 7 + y * 13 + k * 50) % 256) as u8
        });
    }
    image::RgbaImage::from_fn(64, 64, |x, y| {
        image::Rgba([200, (3 * y) as u8, 40, (4 * x) as u8])
    })
    .save(ts.join("rgba.png"))
    .expect("write rgba.png");
}

/// Sanitizer flags, unless `FRAGTEX_C_TESTS_NO_SANITIZE` is set.
pub fn sanitize_flags() -> Vec<String> {
    if std::env::var_os("FRAGTEX_C_TESTS_NO_SANITIZE").is_some() {
        eprintln!("FRAGTEX_C_TESTS_NO_SANITIZE set: C tests run without sanitizers");
        return Vec::new();
    }
    [
        "-fsanitize=address,undefined",
        "-fno-sanitize-recover=all",
        "-fno-omit-frame-pointer",
    ]
    .map(String::from)
    .to_vec()
}

/// The C (or C++) compiler: `CC`/`CXX` or `cc`/`c++`.
pub fn compiler(cpp: bool) -> String {
    let (var, default) = if cpp { ("CXX", "c++") } else { ("CC", "cc") };
    std::env::var(var).unwrap_or_else(|_| default.to_owned())
}

/// Compile; panic with the compiler's output on failure.
pub fn compile(cpp: bool, args: &[String]) {
    let cc = compiler(cpp);
    let out = Command::new(&cc)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cc}: {e}"));
    assert!(
        out.status.success(),
        "{cc} {} failed:\n{}{}",
        args.join(" "),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Run a program, echo its output, return (exit success, stdout + stderr).
pub fn run(cmd: &mut Command, name: &str) -> (bool, String) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {name}: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("--- {name} ({})\n{text}", out.status);
    (out.status.success(), text)
}

/// The last `N passed, N failed` line of a C test's output.
pub fn count_results(text: &str) -> Option<(u32, u32)> {
    text.lines().rev().find_map(|l| {
        let (p, rest) = l.trim().split_once(" passed, ")?;
        let f = rest.strip_suffix(" failed")?;
        Some((p.parse().ok()?, f.parse().ok()?))
    })
}
