//! The study (`fragtex study`) in a reduced form: a small horizon image, the
//! checker and the zoneplate, a few settings. Checks the structure of what it writes and
//! its sanity: the reference's certified bound is below the smallest error it
//! judges, and each method's error falls as its effort rises. The full
//! study is a command (`scripts/study.sh`), not a test.

use std::path::Path;

use fragtex_render::study::{StudyOptions, metrics, run, textures::StudyTexture};

/// The quick study at 64 x 48, quiet, without POV-Ray, the objects scene
/// or the memory table, each method rendered once.
fn small(out: &Path) -> StudyOptions {
    let mut o = StudyOptions::quick(out.to_path_buf());
    o.scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes");
    o.width = 64;
    o.height = 48;
    o.pov.clear();
    o.objects = false;
    o.memory = false;
    o.min_time = 0.0;
    o.verbose = false;
    o
}

#[test]
fn reduced_study_is_sane() {
    let out = std::env::temp_dir().join(format!("fragtex-study-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut o = small(&out);
    o.textures = vec![StudyTexture::Checker, StudyTexture::Zoneplate];
    o.deltas = vec![1.0, 0.2, 0.05];
    o.ss = vec![1, 2, 4];
    o.scaling = false;
    let s = run(&o).expect("study runs");

    // structure: one row per method setting, the files it promises
    let families = [
        "fragtex",
        "fragtex-uniform",
        "supersample-point",
        "supersample-bilinear",
        "mip-trilinear",
        "ewa",
    ];
    // per texture: fragtex and fragtex-uniform at 3 deltas, 2 supersampling
    // filters at 3 rates, MIP and EWA
    assert_eq!(s.rows.len(), 2 * (2 * 3 + 2 * 3 + 2));
    for f in families {
        assert!(s.rows.iter().any(|r| r.method == f), "no {f} row");
    }
    assert_eq!(s.references.len(), 2);
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert!(csv.starts_with("scene,texture,method,setting,"));
    assert_eq!(csv.lines().count(), 1 + s.rows.len());
    for t in ["checker", "zoneplate"] {
        assert!(out.join(format!("error_time_horizon_{t}.svg")).exists());
        assert!(out.join(format!("crops_{t}.png")).exists());
        assert!(out.join(format!("weighting_{t}.png")).exists());
    }
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.contains("| fragtex | delta=0.05 |"), "{md}");

    // sanity: every figure finite and in range, frame times measured
    for r in &s.rows {
        for e in [r.rmse_all, r.rmse_below, r.rmse_near] {
            assert!(e.is_finite() && (0.0..=1.0).contains(&e), "{r:?}");
        }
        assert!(r.frame_s > 0.0, "{r:?}");
    }
    // the horizon reference is exact and its certified bound is below the
    // smallest error it judges, over the same pixels, on the checker
    let rf = &s.references[0];
    assert_eq!((rf.texture.as_str(), rf.exact), ("checker", true));
    assert!(
        rf.self_below < 1e-9,
        "bound below the horizon {}",
        rf.self_below
    );
    let checker = || s.rows.iter().filter(|r| r.texture == "checker");
    let min_below = checker()
        .map(|r| r.rmse_below)
        .fold(f64::INFINITY, f64::min);
    let min_near = checker().map(|r| r.rmse_near).fold(f64::INFINITY, f64::min);
    assert!(
        rf.self_below < min_below,
        "self-error {} vs {min_below}",
        rf.self_below
    );
    assert!(
        rf.self_near < min_near,
        "self-error {} vs {min_near}",
        rf.self_near
    );
    // each method's error falls as its effort rises (fragtex on the
    // zoneplate: on the checker it is exact at every delta)
    for (t, f) in [
        ("zoneplate", "fragtex"),
        ("checker", "supersample-point"),
        ("checker", "supersample-bilinear"),
        ("zoneplate", "supersample-point"),
        ("zoneplate", "supersample-bilinear"),
    ] {
        let mut rows: Vec<_> = s
            .rows
            .iter()
            .filter(|r| r.method == f && r.texture == t)
            .collect();
        rows.sort_by(|a, b| a.effort.total_cmp(&b.effort));
        let errs: Vec<f64> = rows.iter().map(|r| r.rmse_below).collect();
        assert!(metrics::falls_with_effort(&errs, 0.02), "{t} {f}: {errs:?}");
    }
    // the pixel's own measure beats the quad's near the horizon, where the
    // perspective within a pixel is strongest
    let at = |m: &str| {
        checker()
            .find(|r| r.method == m && r.setting == "delta=0.05")
            .map(|r| r.rmse_near)
            .expect("a delta=0.05 row")
    };
    let (p, u) = (at("fragtex"), at("fragtex-uniform"));
    assert!(
        p < 0.5 * u,
        "near-horizon RMSE: projective {p}, uniform {u}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// The scaling section's packed axis (issue 11's "no cliff"): the photo
/// packed to `.ftree` at each size and rendered from the file, one row a
/// size with the file's size and the frame against the first size's, and
/// the files gone afterwards.
#[test]
fn packed_scaling_axis_renders_from_the_file() {
    let out = std::env::temp_dir().join(format!("fragtex-study-packed-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut o = small(&out);
    o.textures = vec![StudyTexture::Checker];
    o.deltas = vec![0.05];
    o.ss = vec![1];
    o.scale_widths = vec![64];
    o.scale_textures = vec![64];
    o.scale_packed = vec![64, 256];
    o.scale_depths = vec![8];
    let s = run(&o).expect("study runs");
    let packed: Vec<_> = s
        .scaling
        .iter()
        .filter(|r| r.axis == "packed texture size")
        .collect();
    assert_eq!(
        packed.iter().map(|r| r.x).collect::<Vec<_>>(),
        [64.0, 256.0]
    );
    for r in &packed {
        assert!(r.frame_s > 0.0 && r.frame_s.is_finite(), "{r:?}");
        assert!(r.note.contains(" MB file, pack "), "{r:?}");
        assert!(r.note.contains("cache cap "), "{r:?}");
    }
    assert!(
        packed[0].note.ends_with("1.00x the 64^2 frame"),
        "{:?}",
        packed[0]
    );
    assert!(out.join("scaling_packed.svg").exists());
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.contains("| packed texture size | 256 |"), "{md}");
    // the packed files are removed once rendered
    let left: Vec<_> = std::fs::read_dir(out.join("work/scaling"))
        .map(|d| {
            d.flatten()
                .filter(|e| e.path().extension().is_some_and(|x| x == "ftree"))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default();
    assert!(left.is_empty(), "left behind: {left:?}");
    let _ = std::fs::remove_dir_all(&out);
}
