//! Renders against supersampled renders of the same scenes, seam and pole
//! pixels, the effects the stats report, and `fragtex inspect`.

use std::path::{Path, PathBuf};

use fragtex_render::frame::{Filter, Image, RenderOptions, render};
use fragtex_render::scene::Scene;
use glam::{DMat4, DVec3, DVec4};

fn scene(name: &str) -> Scene {
    fragtex_render::scene::usd::load(&scenes().join(name)).expect("scene loads")
}

fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes")
}

fn opts(w: u32, h: u32, filter: Filter) -> RenderOptions {
    RenderOptions {
        width: w,
        height: h,
        filter,
        ..RenderOptions::default()
    }
}

/// RMSE over the rows `rows` of the first 3 channels.
fn rmse(a: &Image, b: &Image, rows: std::ops::Range<u32>) -> f64 {
    let mut s = 0.0;
    let mut n = 0.0;
    for j in rows {
        for i in 0..a.width {
            let k = (j * a.width + i) as usize;
            for c in 0..3 {
                let d = f64::from(a.pixels[k][c]) - f64::from(b.pixels[k][c]);
                s += d * d;
                n += 1.0;
            }
        }
    }
    (s / n).sqrt()
}

fn all_plausible(img: &Image, max: f32) {
    for (k, p) in img.pixels.iter().enumerate() {
        assert!(
            p.iter()
                .all(|v| v.is_finite() && *v >= -1e-6 && *v <= max + 1e-5),
            "pixel {k}: {p:?}"
        );
    }
}

#[test]
fn horizon_fragment_close_to_supersampled() {
    let s = scene("horizon.usda");
    let (w, h) = (128, 96);
    let (frag, st) = render(&s, &opts(w, h, Filter::Fragment), None).unwrap();
    let (reference, _) = render(&s, &opts(w, h, Filter::Supersample(16)), None).unwrap();
    let (point, _) = render(&s, &opts(w, h, Filter::Point), None).unwrap();
    all_plausible(&frag, 1.0);
    // rows wholly below the horizon: y_h = 96 (1 - 0.25 / tan 30°) / 2 = 27.2
    let e = rmse(&frag, &reference, 28..h);
    let ep = rmse(&point, &reference, 28..h);
    eprintln!("horizon 128x96: fragment RMSE {e:.4}, point RMSE {ep:.4} vs supersample:16; {st:?}");
    assert!(e < 0.03, "fragment RMSE {e}");
    assert!(e < 0.5 * ep, "fragment {e} should beat point sampling {ep}");
    assert!(st.mean_fragments >= 1.0);
}

#[test]
fn objects_fragment_close_to_supersampled() {
    let s = scene("objects.usda");
    let (w, h) = (120, 80);
    let (frag, st) = render(&s, &opts(w, h, Filter::Fragment), None).unwrap();
    let (reference, _) = render(&s, &opts(w, h, Filter::Supersample(12)), None).unwrap();
    all_plausible(&frag, 1.0);
    let e = rmse(&frag, &reference, 0..h);
    eprintln!("objects 120x80: fragment RMSE {e:.4} vs supersample:12; {st:?}");
    assert!(st.pixels_subdivided > 0, "silhouettes subdivide");
    assert!(st.rays.subdivision > 0);
    assert!(e < 0.04, "fragment RMSE {e}");
}

#[test]
fn curved_surfaces_split_where_their_quad_does_not_fit() {
    let s = scene("objects.usda");
    let (w, h) = (120, 80);
    let (reference, _) = render(&s, &opts(w, h, Filter::Supersample(24)), None).unwrap();
    let (split, st) = render(&s, &opts(w, h, Filter::Fragment), None).unwrap();
    let one_quad = RenderOptions {
        split_curved: false,
        ..opts(w, h, Filter::Fragment)
    };
    let (kept, st1) = render(&s, &one_quad, None).unwrap();
    all_plausible(&split, 1.0);
    let (e, e1) = (
        rmse(&split, &reference, 0..h),
        rmse(&kept, &reference, 0..h),
    );
    eprintln!(
        "objects 120x80: RMSE {e:.5} split ({} probes, {} pixels for curvature), {e1:.5} one quad",
        st.rays.probe, st.pixels_curved
    );
    assert!(st.rays.probe > 0 && st.pixels_curved > 0);
    assert!(st.pixels_curved <= st.pixels_subdivided);
    assert_eq!((st1.rays.probe, st1.pixels_curved), (0, 0));
    assert!(
        e < 0.85 * e1,
        "the split should lower the error: {e} vs {e1}"
    );
    // the uniform weighting keeps the method's one quad a pixel
    let uniform = RenderOptions {
        weighting: fragtex::Weighting::Uniform,
        ..opts(w, h, Filter::Fragment)
    };
    let (_, su) = render(&s, &uniform, None).unwrap();
    assert_eq!(su.rays.probe, 0);
    // a plane's quads are exact: no probe ray at all
    let (_, sh) = render(
        &scene("horizon.usda"),
        &opts(64, 48, Filter::Fragment),
        None,
    )
    .unwrap();
    assert_eq!((sh.rays.probe, sh.pixels_curved), (0, 0));
}

/// Camera looking straight down at the globe's pole (its local +Z is world
/// +Y); the seam meridian runs from the pole across the image.
fn pole_view(s: &mut Scene) {
    let eye = DVec3::new(-2.4, 3.2, 0.0);
    s.camera.to_world = DMat4::from_cols(
        DVec4::new(1.0, 0.0, 0.0, 0.0),
        DVec4::new(0.0, 0.0, -1.0, 0.0),
        DVec4::new(0.0, 1.0, 0.0, 0.0),
        eye.extend(1.0),
    );
}

#[test]
fn seam_and_pole_pixels_are_finite_and_plausible() {
    let mut s = scene("objects.usda");
    pole_view(&mut s);
    let (w, h) = (48, 32);
    let (frag, st) = render(&s, &opts(w, h, Filter::Fragment), None).unwrap();
    let (reference, _) = render(&s, &opts(w, h, Filter::Supersample(16)), None).unwrap();
    all_plausible(&frag, 1.0);
    assert!(st.pixels_subdivided > 0);
    // the pole is at the image centre, the seam runs through it
    let centre: Vec<usize> = (12..20)
        .flat_map(|j| (20..28).map(move |i| (j * w + i) as usize))
        .collect();
    let mut worst: f64 = 0.0;
    for &k in &centre {
        for c in 0..3 {
            worst =
                worst.max((f64::from(frag.pixels[k][c]) - f64::from(reference.pixels[k][c])).abs());
        }
        assert!(frag.pixels[k][3] > 0.99, "pole pixels are covered");
    }
    let e = rmse(&frag, &reference, 0..h);
    eprintln!("pole view: RMSE {e:.4}, worst centre pixel {worst:.4}");
    assert!(e < 0.05, "RMSE {e}");
    assert!(worst < 0.25, "centre pixel off by {worst}");
}

#[test]
fn effects_only_when_the_scene_calls_for_them() {
    let s = scene("horizon.usda");
    let (_, st) = render(&s, &opts(64, 48, Filter::Fragment), None).unwrap();
    assert_eq!(st.rays.shadow, 0, "unlit scene: no shadow rays");
    assert!(!st.effects.shading && !st.effects.shadows && st.effects.lights == 0);
    let (_, st) = render(&s, &opts(64, 48, Filter::Supersample(2)), None).unwrap();
    assert_eq!(st.rays.shadow, 0);

    let mut lit = scene("lit.usda");
    assert_eq!(lit.lights.len(), 1);
    let (img, st) = render(&lit, &opts(96, 64, Filter::Fragment), None).unwrap();
    assert!(st.effects.shading && st.effects.shadows);
    assert!(st.rays.shadow > 0);
    assert!(st.rays.shadow <= st.rays.corner + st.rays.subdivision);
    all_plausible(&img, 2.0);
    // the ball's shadow darkens some floor pixels below their unshadowed value
    lit.lights[0].shadows = false;
    let (img2, st2) = render(&lit, &opts(96, 64, Filter::Fragment), None).unwrap();
    assert_eq!(st2.rays.shadow, 0, "shadows disabled: no shadow rays");
    assert!(st2.effects.shading && !st2.effects.shadows);
    let darker = img
        .pixels
        .iter()
        .zip(&img2.pixels)
        .filter(|(a, b)| a[0] + 0.05 < b[0])
        .count();
    assert!(darker > 20, "shadowed pixels: {darker}");
}

#[test]
fn svg_texture_scene_renders() {
    let s = scene("lit_svg.usda");
    let t = s.prims[0].material.texture.as_ref().unwrap();
    assert!(
        t.authored.ends_with(".svg"),
        "sublayer override of inputs:file"
    );
    let (img, st) = render(&s, &opts(96, 64, Filter::Fragment), None).unwrap();
    assert!(st.warnings.is_empty(), "{:?}", st.warnings);
    assert!(st.lookups > 0 && st.rays.shadow > 0);
    all_plausible(&img, 2.0);
}

#[test]
fn inspect_json_reports_the_scene() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fragtex"))
        .args(["inspect", "--json"])
        .arg(scenes().join("objects.usda"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let prims = v["prims"].as_array().unwrap();
    let types: Vec<&str> = prims.iter().map(|p| p["type"].as_str().unwrap()).collect();
    assert_eq!(types, ["Sphere", "Cylinder", "Mesh"]);
    let globe = &prims[0];
    assert_eq!(globe["centre_world"], serde_json::json!([-2.4, 1.0, 0.0]));
    let bx = &prims[2];
    assert_eq!(bx["path"], "/World/Stand/Box");
    assert_eq!(bx["st"]["interpolation"], "faceVarying");
    assert_eq!(bx["st"]["values"].as_array().unwrap().len(), 24);
    assert_eq!(bx["triangles"], 12);
    assert_eq!(bx["charts"], 6);
    // nested transform: Stand (translate, scale 1.2) * Box (translate, rotateY 30)
    let p0 = &bx["points_world"][0];
    let local = DVec3::new(-0.5, -0.5, 0.5);
    let m = DMat4::from_translation(DVec3::new(2.4, 0.2, 0.0))
        * DMat4::from_scale(DVec3::splat(1.2))
        * DMat4::from_translation(DVec3::new(0.0, 0.5, 0.0))
        * DMat4::from_rotation_y(30f64.to_radians());
    let want = m.transform_point3(local);
    for k in 0..3 {
        assert!((p0[k].as_f64().unwrap() - want[k]).abs() < 1e-6);
    }
    let tex = &bx["material"]["texture"];
    assert_eq!(tex["wrap"], serde_json::json!(["mirror", "mirror"]));
    assert_eq!(
        tex["transform2d"]["translation"],
        serde_json::json!([0.25, 0.0])
    );
    let cam = &v["camera"];
    assert_eq!(cam["path"], "/World/Camera");
    assert_eq!(cam["resolution"], serde_json::json!([480, 320]));
    assert!(
        (cam["fov_deg"][0].as_f64().unwrap() - 2.0 * (18.0f64 / 35.0).atan().to_degrees()).abs()
            < 1e-4
    );
    assert_eq!(v["effects"]["shading"], false);
    assert!(
        v["warnings"].as_array().unwrap().is_empty(),
        "{}",
        v["warnings"]
    );

    // horizon: linear colour space, repeat, the -x screen-right
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fragtex"))
        .args(["inspect", "--json"])
        .arg(scenes().join("horizon.usda"))
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        v["prims"][0]["material"]["texture"]["colour_space"],
        "Linear"
    );
    assert_eq!(v["prims"][0]["infinite"], true);
    assert!((v["camera"]["right"][0].as_f64().unwrap() + 1.0).abs() < 1e-12);
}

/// `fragtex inspect x.usda | head`: output into a pipe its reader closed
/// ends the command by SIGPIPE, as other Unix tools end, not with a panic.
#[test]
fn inspect_into_a_closed_pipe_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_fragtex"))
        .args(["inspect", "--json"])
        .arg(scenes().join("objects.usda"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // the reader leaves before the first line (the scene is still loading)
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {err}",
        out.status
    );
}

#[test]
fn bad_scenes_are_clear_errors() {
    let tmp = tempfile::Builder::new()
        .prefix("fragtex-bad-")
        .tempdir()
        .unwrap();
    let dir = tmp.path();
    let p = dir.join("bad.usda");
    std::fs::write(
        &p,
        "#usda 1.0\ndef Mesh \"M\"\n{\n    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 7]\n    point3f[] points = [(0,0,0), (1,0,0), (0,1,0)]\n}\ndef Camera \"C\"\n{\n}\n",
    )
    .unwrap();
    let e = fragtex_render::scene::usd::load(&p).unwrap_err();
    assert!(e.contains("/M") && e.contains("faceVertexIndices"), "{e}");
    let e = fragtex_render::scene::usd::load(&dir.join("missing.usda")).unwrap_err();
    assert!(e.contains("no such file"), "{e}");
    // no camera: not an error (issue 16) but usdrecord's framing camera,
    // with a warning saying so
    std::fs::write(&p, "#usda 1.0\ndef Cone \"K\"\n{\n}\n").unwrap();
    let s = fragtex_render::scene::usd::load(&p).unwrap();
    assert!(s.default_camera && s.cameras.is_empty());
    assert!(
        s.warnings.iter().any(|w| w.contains("no Camera prim")),
        "{:?}",
        s.warnings
    );
    std::fs::write(
        &p,
        "#usda 1.0\ndef Cone \"K\"\n{\n}\ndef Camera \"C\"\n{\n}\n",
    )
    .unwrap();
    let s = fragtex_render::scene::usd::load(&p).unwrap();
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("/K") && w.contains("Cone")),
        "{:?}",
        s.warnings
    );
}
