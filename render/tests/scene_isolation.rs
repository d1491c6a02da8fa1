//! Loading through `fragtex_render::scene::isolate`, the loader the CLI and
//! the C ABI use: every hostile input is an error, in a child process and
//! in-process; what only a child can stop (fan-out across layers) ends at
//! its time limit; a scene that loads comes back from the child equal to
//! the in-process one. The child is the `fragtex` command (hidden
//! subcommand), as for `fragtex render`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use fragtex_render::scene::isolate::{self, Isolation, LoadError, LoadOptions, Loader};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn fragtex() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_fragtex"))
}

fn options(isolation: Isolation, seconds: u64) -> LoadOptions {
    LoadOptions {
        isolation,
        time_limit: Duration::from_secs(seconds),
        loader: Some(Loader {
            program: fragtex(),
            args: vec![isolate::SUBCOMMAND.into()],
        }),
        ..LoadOptions::default()
    }
}

fn regressions() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("fuzz/regressions/usd"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    v.sort();
    assert!(v.len() >= 10);
    v
}

#[test]
fn hostile_inputs_are_errors_in_a_child_and_in_process() {
    for isolation in [Isolation::Child, Isolation::InProcess] {
        for p in regressions() {
            // a scene error, not a limit: the guard stopped it, not the
            // child's clock or memory cap (no timing asserted: CI is shared)
            let e = isolate::load(&p, &options(isolation, 20)).expect_err(&p.display().to_string());
            assert!(
                matches!(e, LoadError::Scene(_)),
                "{isolation:?} {}: {e:?}",
                p.display()
            );
        }
    }
}

/// Six small layers, each referencing the next ten times: every layer
/// passes the per-layer checks, and composing them makes 10^6 prims. Only
/// the child's time limit stops it.
#[test]
fn cross_layer_fan_out_ends_at_the_time_limit() {
    let scene = root().join("render/tests/data/cross-layer-fan-out/scene.usda");
    let t = Instant::now();
    let e = isolate::load(&scene, &options(Isolation::Child, 2)).unwrap_err();
    let took = t.elapsed();
    assert!(matches!(e, LoadError::Limit(_)), "{e:?}");
    assert!(e.to_string().contains("time limit"), "{e}");
    assert!(took < Duration::from_secs(10), "{took:?}");
}

/// The memory limit: a layer of half a million points needs more than 40
/// MiB; the child stops with a limit error, the parent goes on; with room
/// the same file loads.
#[test]
fn memory_limit_stops_the_child() {
    let dir = std::env::temp_dir().join(format!("fragtex-iso-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("big.usda");
    let n = 500_000;
    let mut s = String::with_capacity(n * 16);
    s.push_str("#usda 1.0\ndef Camera \"Cam\" {}\ndef Mesh \"M\" {\n    point3f[] points = [");
    for i in 0..n {
        s.push_str(if i == 0 { "(0,0,0)" } else { ",(1,2,3)" });
    }
    s.push_str("]\n    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n}\n");
    std::fs::write(&p, s).unwrap();
    let mut o = options(Isolation::Child, 60);
    o.memory_limit = 40 << 20;
    let e = isolate::load(&p, &o).unwrap_err();
    assert!(matches!(e, LoadError::Limit(_)), "{e:?}");
    assert!(e.to_string().contains("memory limit"), "{e}");
    o.memory_limit = 1 << 30;
    let s = isolate::load(&p, &o).unwrap();
    assert_eq!(s.prims.len(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// What comes back from the child is what loads in-process, byte for byte
/// once encoded.
#[test]
fn scenes_round_trip_through_the_child() {
    let scenes = root().join("examples/scenes");
    let seeds = root().join("fuzz/corpus/usd");
    for p in [
        scenes.join("objects.usda"),
        scenes.join("lit.usda"),
        scenes.join("horizon_zoneplate.usda"),
        // dome light, PointInstancer, cutouts, normal maps (issue 16 types)
        scenes.join("foliage.usda"),
        seeds.join("objects.usdz"),
        seeds.join("arcs.usdc"),
    ] {
        let a = isolate::load(&p, &options(Isolation::Child, 60))
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let b = isolate::load(&p, &options(Isolation::InProcess, 60)).unwrap();
        assert_eq!(
            postcard::to_allocvec(&a).unwrap(),
            postcard::to_allocvec(&b).unwrap(),
            "{}",
            p.display()
        );
        assert!(!a.prims.is_empty());
    }
}

/// `--time` reaches the child: a sphere sampled at time codes 1 and 11,
/// loaded at 6 (and at a time that is not a whole number), comes back from
/// the child as the in-process load at that time gives it, halfway.
#[test]
fn the_time_code_reaches_the_child() {
    let dir = std::env::temp_dir().join(format!("fragtex-isolate-time-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("samples.usda");
    std::fs::write(
        &p,
        "#usda 1.0\n(\n    startTimeCode = 1\n)\ndef Sphere \"Ball\"\n{\n    double radius.timeSamples = { 1: 0.5, 11: 1.5 }\n}\ndef Camera \"Cam\" {}\n",
    )
    .unwrap();
    let radius = |s: &fragtex_render::scene::Scene| match s.prims[0].shape {
        fragtex_render::scene::Shape::Sphere { radius } => radius,
        _ => panic!("not a sphere"),
    };
    for (time, want) in [
        (None, 0.5),
        (Some(6.0), 1.0),
        (Some(1.0 + 1.0 / 3.0), 0.5 + 1.0 / 30.0),
    ] {
        let mut o = options(Isolation::Child, 60);
        o.time = time;
        let a = isolate::load(&p, &o).unwrap();
        o.isolation = Isolation::InProcess;
        let b = isolate::load(&p, &o).unwrap();
        assert_eq!(radius(&a).to_bits(), radius(&b).to_bits(), "{time:?}");
        assert!(
            (radius(&a) - want).abs() < 1e-12,
            "{time:?}: {}",
            radius(&a)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn missing_files_fifos_and_missing_loaders_are_errors() {
    let o = options(Isolation::Child, 10);
    let e = isolate::load(Path::new("/no/such/scene.usda"), &o).unwrap_err();
    assert!(matches!(e, LoadError::Io(_)), "{e:?}");
    let e = isolate::load(Path::new("/dev/zero"), &o).unwrap_err();
    assert!(matches!(e, LoadError::Io(_)), "{e:?}");
    let scene = root().join("examples/scenes/objects.usda");
    let mut bad = o.clone();
    bad.loader = Some(Loader::executable("/no/such/fragtex-scene-loader"));
    let e = isolate::load(&scene, &bad).unwrap_err();
    assert!(matches!(e, LoadError::Loader(_)), "{e:?}");
    // a program that is not a loader: no frame
    bad.loader = Some(Loader::executable("/bin/true"));
    let e = isolate::load(&scene, &bad).unwrap_err();
    assert!(matches!(e, LoadError::Loader(_)), "{e:?}");
    bad.loader = None;
    let e = isolate::load(&scene, &bad).unwrap_err();
    assert!(matches!(e, LoadError::Loader(_)), "{e:?}");
    let e = isolate::find_loader(None, Some(Path::new("/no/such/dir/libfragtex.so"))).unwrap_err();
    assert!(e.contains("not found"), "{e}");
}

/// The CLI: every hostile input makes `fragtex inspect` and `fragtex
/// render` exit with an error, isolated or `--trusted-scene`, well within
/// the time limit; the child's limits are the CLI's options.
#[test]
fn cli_exits_with_an_error_on_every_hostile_input() {
    let out = std::env::temp_dir().join(format!("fragtex-iso-cli-{}.png", std::process::id()));
    for p in regressions() {
        for args in [
            vec!["inspect".into(), p.display().to_string()],
            vec![
                "inspect".into(),
                "--trusted-scene".into(),
                p.display().to_string(),
            ],
            vec![
                "render".into(),
                p.display().to_string(),
                "-o".into(),
                out.display().to_string(),
                "--scene-timeout".into(),
                "20".into(),
            ],
        ] {
            let r = Command::new(fragtex()).args(&args).output().unwrap();
            let err = String::from_utf8_lossy(&r.stderr);
            assert_eq!(r.status.code(), Some(1), "{args:?}: {err}");
            assert!(err.contains("fragtex: error:"), "{args:?}: {err}");
            // the guard's error, not a limit's (see above)
            assert!(!err.contains(" limit"), "{args:?}: {err}");
        }
    }
    let scene = root().join("render/tests/data/cross-layer-fan-out/scene.usda");
    let r = Command::new(fragtex())
        .args(["inspect", "--scene-timeout", "1"])
        .arg(&scene)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("1 s time limit"), "{err}");
    let r = Command::new(fragtex())
        .args(["inspect", "--scene-timeout", "0"])
        .arg(&scene)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1));
}
