//! Camera rays, corner sharing, and the planar quad (horizon.md formulas
//! evaluated directly).

use std::path::Path;

use fragtex_render::camera::Camera;
use fragtex_render::frame::{Filter, RenderOptions, render};
use fragtex_render::mapping::to_filter;
use fragtex_render::trace::Tracer;
use glam::DVec3;

fn horizon() -> fragtex_render::scene::Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes/horizon.usda");
    fragtex_render::scene::usd::load(&p).expect("horizon.usda loads")
}

const T: f64 = 0.577_350_269_189_625_8; // tan 30°
const A: f64 = 4.0 / 3.0;

/// horizon.md: D(x, y) = f + a r + b u'.
fn d_formula(x: f64, y: f64) -> DVec3 {
    let f = DVec3::new(0.0, -0.25, 1.0).normalize();
    let r = f.cross(DVec3::Y).normalize();
    let u = r.cross(f);
    let a = (2.0 * x / 512.0 - 1.0) * A * T;
    let b = (1.0 - 2.0 * y / 384.0) * T;
    f + a * r + b * u
}

#[test]
fn usd_camera_matches_horizon_md() {
    let s = horizon();
    assert_eq!(s.resolution, Some([512, 384]));
    let c = Camera::from_usd(&s.camera, 512, 384).unwrap();
    assert!((c.eye - DVec3::new(0.0, 1.0, 0.0)).length() < 1e-12);
    assert!(
        (c.right - DVec3::new(-1.0, 0.0, 0.0)).length() < 1e-12,
        "right = -x"
    );
    assert!((c.forward - DVec3::new(0.0, -0.242535625, 0.970142500)).length() < 1e-9);
    assert!((c.up - DVec3::new(0.0, 0.970142500, 0.242535625)).length() < 1e-9);
    // the scene's float apertures have the ratio tan 30° to double precision
    assert!((c.tan_half_h - T).abs() < 1e-14, "{}", c.tan_half_h - T);
    assert!(
        (c.tan_half_w - A * T).abs() < 1e-14,
        "{}",
        c.tan_half_w - A * T
    );
    // 2 atan(A T) = 75.1782° (horizon.md's "75.1806" disagrees with its own
    // formulas; the scene follows the formulas)
    assert!(
        (c.fov_deg()[0] - 75.178_178_937_95).abs() < 1e-9,
        "{:?}",
        c.fov_deg()
    );
    for (x, y) in [
        (0.0, 0.0),
        (512.0, 384.0),
        (100.5, 200.25),
        (256.0, 108.861561),
    ] {
        let d = c.direction(x, y);
        let e = d_formula(x, y);
        assert!(
            (d - e).length() < 1e-13 * e.length(),
            "D({x},{y}) {d} vs {e}"
        );
    }
    // the horizon row: D.y = 0 at y_h
    assert!(c.direction(300.0, 192.0 * (1.0 - 0.25 / T)).y.abs() < 1e-13);
}

#[test]
fn corner_rays_are_shared() {
    let s = horizon();
    let opts = RenderOptions {
        width: 64,
        height: 48,
        filter: Filter::Fragment,
        threads: Some(2),
        ..RenderOptions::default()
    };
    let (img, st) = render(&s, &opts, None).unwrap();
    assert_eq!((img.width, img.height), (64, 48));
    assert_eq!(st.rays.corner, 65 * 49, "(M+1) x (N+1) corner rays");
    // a region: its own corner grid, and the same pixels as the full frame
    let r = RenderOptions {
        region: Some([10, 20, 30, 40]),
        ..opts.clone()
    };
    let (crop, st2) = render(&s, &r, None).unwrap();
    assert_eq!(st2.rays.corner, 21 * 21);
    // and the column left of it, whose pixels hand the region's first ones
    // their shared sides (a whole frame has none)
    assert!(st2.rays.region_edge >= 21, "{}", st2.rays.region_edge);
    assert_eq!(st.rays.region_edge, 0);
    let alone = RenderOptions {
        shared_sides: false,
        ..r.clone()
    };
    assert_eq!(render(&s, &alone, None).unwrap().1.rays.region_edge, 0);
    for y in 0..20 {
        for x in 0..20 {
            let a = crop.pixels[y * 20 + x];
            let b = img.pixels[(y + 20) * 64 + x + 10];
            assert_eq!(a, b, "region pixel ({x},{y}) differs from the full frame");
        }
    }
    // only pixels straddling the horizon row are subdivided (rows never mix otherwise)
    assert!(st.pixels_subdivided <= 64, "{}", st.pixels_subdivided);
}

#[test]
fn planar_quad_is_the_exact_projected_pixel() {
    let s = horizon();
    let c = Camera::from_usd(&s.camera, 512, 384).unwrap();
    let tracer = Tracer::new(&s).unwrap();
    let tex = s.prims[0].material.texture.as_ref().unwrap();
    // the projection of the pixel by this camera (USD stores the apertures
    // as float, so its frame differs from horizon.md's by ~1e-8 relative)
    let exact = |x: f64, y: f64| {
        let d = c.direction(x, y);
        let t = -c.eye.y / d.y;
        let p = c.eye + t * d;
        [p.x / 4.0, p.z / 4.0]
    };
    for (i, j) in [
        (0u32, 383u32),
        (255, 200),
        (511, 109),
        (17, 150),
        (400, 300),
    ] {
        let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
        let mut quad = [[0.0; 2]; 4];
        for (k, &(x, y)) in corners.iter().enumerate() {
            let h = tracer
                .closest(&c.ray(f64::from(x), f64::from(y)))
                .expect("below the horizon");
            quad[k] = to_filter(tex.transform.apply(h.chart.st));
            let e = exact(f64::from(x), f64::from(y));
            let tol = 1e-9 * (1.0 + e[0].abs().max(e[1].abs()));
            assert!(
                (quad[k][0] - e[0]).abs() < tol && (quad[k][1] - e[1]).abs() < tol,
                "corner {k} of pixel ({i},{j}): {:?} vs {e:?}",
                quad[k]
            );
        }
        // a pinhole maps lines to lines on the plane: the image of each
        // pixel edge's points lies on the quad's edge, so abcd is exact
        for k in 0..4 {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            for f in [0.25, 0.5, 0.9] {
                let x = f64::from(a.0) + f * (f64::from(b.0) - f64::from(a.0));
                let y = f64::from(a.1) + f * (f64::from(b.1) - f64::from(a.1));
                let p = exact(x, y);
                let (qa, qb) = (quad[k], quad[(k + 1) % 4]);
                let cross = (qb[0] - qa[0]) * (p[1] - qa[1]) - (qb[1] - qa[1]) * (p[0] - qa[0]);
                let len = ((qb[0] - qa[0]).powi(2) + (qb[1] - qa[1]).powi(2)).sqrt();
                assert!(
                    cross.abs() / len < 1e-9 * (1.0 + len),
                    "edge {k} of ({i},{j}) bends"
                );
            }
        }
    }
}

#[test]
fn point_filter_hits_the_texels_horizon_md_names() {
    // geomcheck texture: the colour says which texel was hit
    let mut s = horizon();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes/textures");
    let t = s.prims[0].material.texture.as_mut().unwrap();
    assert_eq!(
        t.colour_space,
        fragtex::ColourSpace::Linear,
        "sourceColorSpace raw"
    );
    assert_eq!(t.wrap, [fragtex::Wrap::Repeat; 2]);
    t.file = dir.join("geomcheck.png");
    let opts = RenderOptions {
        width: 512,
        height: 384,
        filter: Filter::Point,
        ..RenderOptions::default()
    };
    let (img, st) = render(&s, &opts, None).unwrap();
    assert!(st.warnings.is_empty(), "{:?}", st.warnings);
    let cam = Camera::from_usd(&s.camera, 512, 384).unwrap();
    let (mut wrong, mut checked, mut ambiguous) = (0, 0, 0);
    for j in 0..384u32 {
        for i in 0..512u32 {
            let px = img.pixels[(j * 512 + i) as usize];
            let d = d_formula(f64::from(i) + 0.5, f64::from(j) + 0.5);
            if d.y >= 0.0 {
                assert_eq!(px, [0.0; 4], "miss at ({i},{j}) must be 0");
                assert!(j < 109);
                continue;
            }
            let texel = |d: DVec3| {
                let t = -1.0 / d.y;
                let p = DVec3::new(0.0, 1.0, 0.0) + t * d;
                let (u, v) = (p.x / 4.0, p.z / 4.0);
                (
                    ((1024.0 * u).floor() as i64).rem_euclid(1024),
                    ((1024.0 * v).floor() as i64).rem_euclid(1024),
                )
            };
            let (col, row) = texel(d);
            checked += 1;
            // the float apertures of USD move far rays by a texel or so: those
            // pixels are ambiguous, not wrong
            let dc = cam.direction(f64::from(i) + 0.5, f64::from(j) + 0.5);
            if dc.y >= 0.0 || texel(dc) != (col, row) {
                ambiguous += 1;
                continue;
            }
            let want = [
                (col & 255) as f32 / 255.0,
                (row & 255) as f32 / 255.0,
                ((col >> 8) + 16 * (row >> 8)) as f32 / 255.0,
            ];
            if (0..3).any(|k| (px[k] - want[k]).abs() > 1e-6) {
                wrong += 1;
            }
        }
    }
    assert_eq!(checked, 140_800, "pixels below the horizon");
    // only texel-boundary ties may differ (double rounding of u, v)
    assert!(wrong <= 10, "{wrong} of {checked} pixels hit another texel");
    assert!(ambiguous < checked / 100, "{ambiguous} ambiguous pixels");
    eprintln!("point filter: {wrong} wrong, {ambiguous} ambiguous of {checked}");
}

/// Tiles of the zoneplate horizon (an outline texture, whose lookups share
/// most sides) at widths that cut pixel rows anywhere are the whole frame's
/// pixels bit for bit: a region's first pixel of a row takes its shared
/// side from the pixel left of the region, as in the whole frame. The
/// shared sides are used (the stats count them), and the frame looked up
/// pixel by pixel has the same pixels too.
#[test]
fn tiles_are_the_frame_with_shared_sides() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes/horizon_zoneplate.usda");
    let s = fragtex_render::scene::usd::load(&p).expect("horizon_zoneplate.usda loads");
    let opts = RenderOptions {
        width: 160,
        height: 120,
        threads: Some(2),
        ..RenderOptions::default()
    };
    let (img, st) = render(&s, &opts, None).unwrap();
    assert!(st.shared_side_pieces > 5000, "{}", st.shared_side_pieces);
    let alone = RenderOptions {
        shared_sides: false,
        ..opts.clone()
    };
    let (img1, st1) = render(&s, &alone, None).unwrap();
    assert_eq!(st1.shared_side_pieces, 0);
    assert_eq!(img.pixels, img1.pixels);
    for [x0, x1] in [[0u32, 37], [37, 81], [81, 160]] {
        for [y0, y1] in [[0u32, 50], [50, 120]] {
            let r = RenderOptions {
                region: Some([x0, y0, x1, y1]),
                ..opts.clone()
            };
            let (tile, _) = render(&s, &r, None).unwrap();
            let w = (x1 - x0) as usize;
            for y in 0..(y1 - y0) as usize {
                for x in 0..w {
                    let (a, b) = (
                        tile.pixels[y * w + x],
                        img.pixels[(y + y0 as usize) * 160 + x + x0 as usize],
                    );
                    assert_eq!(
                        a.map(f32::to_bits),
                        b.map(f32::to_bits),
                        "tile [{x0}, {x1}) x [{y0}, {y1}) pixel ({x}, {y})"
                    );
                }
            }
        }
    }
}
