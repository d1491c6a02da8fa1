//! `scene::usd::load_at`: time-sampled attributes read at a given time code
//! (`fragtex render --time T`), overriding `startTimeCode`; samples
//! interpolated linearly between, held outside; a frame rendered at two
//! times differs where the samples say.

use std::path::PathBuf;

use fragtex_render::frame::{RenderOptions, render};
use fragtex_render::scene::usd::load_at;
use fragtex_render::scene::{Scene, Shape};
use glam::DVec3;

/// A sphere whose radius and position are sampled at time codes 1 and 11,
/// a stage that says startTimeCode = 1, and a camera looking at it.
fn scene_file(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fragtex-time-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("samples.usda");
    std::fs::write(
        &p,
        r#"#usda 1.0
(
    startTimeCode = 1
    endTimeCode = 11
)
def Sphere "Ball"
{
    double radius.timeSamples = { 1: 0.5, 11: 1.5 }
    double3 xformOp:translate.timeSamples = { 1: (0, 0, 0), 11: (1, 0, 0) }
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
def Camera "Cam"
{
    double3 xformOp:translate = (0, 0, 10)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
"#,
    )
    .unwrap();
    p
}

fn ball(s: &Scene) -> (DVec3, f64) {
    let r = match s.prims[0].shape {
        Shape::Sphere { radius } => radius,
        _ => panic!("not a sphere"),
    };
    (s.prims[0].to_world.w_axis.truncate(), r)
}

#[test]
fn given_time_overrides_start_time_and_interpolates() {
    let p = scene_file("interp");
    let cases = [
        (None, DVec3::ZERO, 0.5),                      // startTimeCode 1
        (Some(1.0), DVec3::ZERO, 0.5),                 // first sample
        (Some(6.0), DVec3::new(0.5, 0.0, 0.0), 1.0),   // halfway: linear
        (Some(8.5), DVec3::new(0.75, 0.0, 0.0), 1.25), // three quarters
        (Some(11.0), DVec3::new(1.0, 0.0, 0.0), 1.5),  // last sample
        (Some(-3.0), DVec3::ZERO, 0.5),                // before: held
        (Some(40.0), DVec3::new(1.0, 0.0, 0.0), 1.5),  // after: held
    ];
    for (t, pos, radius) in cases {
        let s = load_at(&p, t).unwrap_or_else(|e| panic!("time {t:?}: {e}"));
        let (got_pos, got_r) = ball(&s);
        assert!(
            (got_pos - pos).length() < 1e-12 && (got_r - radius).abs() < 1e-12,
            "time {t:?}: position {got_pos} radius {got_r}, expected {pos} {radius}"
        );
    }
    let s = load_at(&p, Some(6.0)).unwrap();
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("2 time-sampled") && w.contains("at time code 6")),
        "{:?}",
        s.warnings
    );
    let _ = std::fs::remove_dir_all(p.parent().unwrap());
}

#[test]
fn non_finite_time_is_an_error() {
    let p = scene_file("nan");
    for t in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let e = load_at(&p, Some(t)).unwrap_err();
        assert!(e.contains("time code must be a finite number"), "{e}");
    }
    let _ = std::fs::remove_dir_all(p.parent().unwrap());
}

#[test]
fn frames_at_two_times_differ_as_the_samples_say() {
    let p = scene_file("frames");
    let o = RenderOptions {
        width: 48,
        height: 36,
        threads: Some(1),
        ..RenderOptions::default()
    };
    let coverage = |t: f64| -> f64 {
        let s = load_at(&p, Some(t)).unwrap();
        let (img, _) = render(&s, &o, None).unwrap();
        img.pixels.iter().map(|px| f64::from(px[3])).sum()
    };
    // the ball grows (radius 0.5 -> 1.5) and slides right, still in view: more coverage
    let (a, b) = (coverage(1.0), coverage(11.0));
    assert!(a > 0.0, "ball visible at time 1");
    assert!(b > 2.0 * a, "ball larger at time 11: coverage {a} then {b}");
    // same time, same frame
    assert_eq!(coverage(6.0), coverage(6.0));
    let _ = std::fs::remove_dir_all(p.parent().unwrap());
}
