//! The USD loader's support beyond the basics: orthographic cameras,
//! `Cube` / `Cone` / `Capsule`, `GeomSubset` per-face materials and time
//! samples, each through a small `.usda` written here, loaded, traced and
//! rendered. (tests/usd/ checks the same against Pixar's own library.)

use std::path::{Path, PathBuf};

use fragtex_render::camera::{Camera, Projection, Ray};
use fragtex_render::frame::{RenderOptions, render};
use fragtex_render::scene::{Scene, Shape};
use fragtex_render::trace::Tracer;
use glam::{DVec2, DVec3};

fn checker() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples/scenes/textures/checker.png")
        .display()
        .to_string()
}

/// Write `body` as a .usda in a fresh directory and load it.
fn load(name: &str, body: &str) -> Scene {
    let dir = std::env::temp_dir().join(format!("fragtex-loader-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p: PathBuf = dir.join(format!("{name}.usda"));
    std::fs::write(&p, format!("#usda 1.0\n{body}")).unwrap();
    let s = fragtex_render::scene::usd::load(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
    let _ = std::fs::remove_dir_all(&dir);
    s
}

fn opts(w: u32, h: u32) -> RenderOptions {
    RenderOptions {
        width: w,
        height: h,
        threads: Some(1),
        ..RenderOptions::default()
    }
}

fn ray(origin: DVec3, dir: DVec3) -> Ray {
    Ray {
        origin,
        dir,
        tmin: 0.0,
        tmax: f64::INFINITY,
    }
}

/// A Looks scope with the checker (raw, repeat) and constant materials.
fn looks() -> String {
    format!(
        r#"
    def Scope "Looks"
    {{
        def Material "Checker"
        {{
            token outputs:surface.connect = </World/Looks/Checker/S.outputs:surface>
            def Shader "S"
            {{
                uniform token info:id = "UsdPreviewSurface"
                color3f inputs:diffuseColor.connect = </World/Looks/Checker/T.outputs:rgb>
                token outputs:surface
            }}
            def Shader "T"
            {{
                uniform token info:id = "UsdUVTexture"
                asset inputs:file = @{}@
                token inputs:sourceColorSpace = "raw"
                token inputs:wrapS = "repeat"
                token inputs:wrapT = "repeat"
                float3 outputs:rgb
            }}
        }}
        def Material "Red"
        {{
            token outputs:surface.connect = </World/Looks/Red/S.outputs:surface>
            def Shader "S"
            {{
                uniform token info:id = "UsdPreviewSurface"
                color3f inputs:diffuseColor = (1, 0, 0)
                token outputs:surface
            }}
        }}
        def Material "Blue"
        {{
            token outputs:surface.connect = </World/Looks/Blue/S.outputs:surface>
            def Shader "S"
            {{
                uniform token info:id = "UsdPreviewSurface"
                color3f inputs:diffuseColor = (0, 0, 1)
                token outputs:surface
            }}
        }}
    }}"#,
        checker()
    )
}

/// An orthographic camera straight down onto a checkered plane: every pixel
/// footprint is the same square, aligned with the checker's squares, so the
/// exact box filter gives only 0 and 1; a perspective camera would not.
#[test]
fn orthographic_camera_gives_parallel_rays_and_equal_footprints() {
    let s = load(
        "ortho",
        &format!(
            r#"
def Xform "World"
{{
    def Plane "Ground" (prepend apiSchemas = ["MaterialBindingAPI"])
    {{
        uniform token axis = "Y"
        double width = 8
        double length = 8
        rel material:binding = </World/Looks/Checker>
    }}
    def Camera "Cam"
    {{
        double3 xformOp:translate = (0, 5, 0)
        float xformOp:rotateX = -90
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateX"]
        token projection = "orthographic"
        float horizontalAperture = 40
        float verticalAperture = 40
        float focalLength = 1000
        float2 clippingRange = (0.1, 100)
    }}
{}
}}"#,
            looks()
        ),
    );
    assert_eq!(s.camera.projection, Projection::Orthographic);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let c = Camera::from_usd(&s.camera, 32, 32).unwrap();
    // window = aperture / 10 scene units: 4 x 4, focal length unused
    assert!((c.tan_half_w - 2.0).abs() < 1e-12 && (c.tan_half_h - 2.0).abs() < 1e-12);
    let (a, b) = (c.ray(0.0, 0.0), c.ray(32.0, 32.0));
    assert_eq!(a.dir, b.dir);
    assert!((a.dir - DVec3::NEG_Y).length() < 1e-12);
    assert!(((b.origin - a.origin).length() - 32f64.sqrt()).abs() < 1e-12);
    let p = a.origin + 3.0 * a.dir;
    let q = c.project(p).unwrap();
    assert!(q[0].abs() < 1e-9 && q[1].abs() < 1e-9, "{q:?}");

    let (img, st) = render(&s, &opts(32, 32), None).unwrap();
    assert_eq!(st.pixels_subdivided, 0);
    let mut ones = 0;
    for p in &img.pixels {
        assert!(p[3] == 1.0);
        assert!(
            p[0].min((1.0 - p[0]).abs()) < 1e-5,
            "pixel {p:?} is not 0 or 1"
        );
        if p[0] > 0.5 {
            ones += 1;
        }
    }
    assert_eq!(ones, 32 * 32 / 2);
}

#[test]
fn cube_faces_carry_the_whole_texture_upright() {
    let s = load(
        "cube",
        r#"
def Xform "World"
{
    def Cube "Box"
    {
        double size = 2
    }
    def Camera "Cam"
    {
        double3 xformOp:translate = (0, 0, 20)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
}"#,
    );
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let Shape::Mesh(m) = &s.prims[0].shape else {
        panic!("Cube is a mesh");
    };
    assert_eq!(m.triangles.len(), 12);
    let t = Tracer::new(&s).unwrap();
    let st = |o: DVec3, d: DVec3| -> DVec2 { t.closest(&ray(o, d)).expect("hit").chart.st };
    // front (+Z) face: s = (x + 1) / 2 to the right, t = (y + 1) / 2 up
    let v = st(DVec3::new(0.8, 0.6, 5.0), DVec3::NEG_Z);
    assert!((v - DVec2::new(0.9, 0.8)).length() < 1e-12, "{v}");
    // top (+Y) face: right +X, up -Z
    let v = st(DVec3::new(0.2, 5.0, -0.6), DVec3::NEG_Y);
    assert!((v - DVec2::new(0.6, 0.8)).length() < 1e-12, "{v}");
    // +X face seen from +X: right is -Z
    let v = st(DVec3::new(5.0, 0.0, -0.5), DVec3::NEG_X);
    assert!((v - DVec2::new(0.75, 0.5)).length() < 1e-12, "{v}");
    // the cube's silhouette subdivides; the faces' quads don't
    let (img, st) = render(&s, &opts(24, 24), None).unwrap();
    assert!(st.pixels_subdivided > 0 && st.pixels_subdivided < 24 * 24 / 2);
    assert!(img.pixels[12 * 24 + 12][3] == 1.0 && img.pixels[0][3] == 0.0);
}

#[test]
fn geom_subsets_bind_materials_per_face() {
    let s = load(
        "subset",
        &format!(
            r#"
def Xform "World"
{{
    def Mesh "M" (prepend apiSchemas = ["MaterialBindingAPI"])
    {{
        uniform token subdivisionScheme = "none"
        point3f[] points = [(-2, -1, 0), (0, -1, 0), (2, -1, 0), (-2, 1, 0), (0, 1, 0), (2, 1, 0)]
        int[] faceVertexCounts = [4, 4]
        int[] faceVertexIndices = [0, 1, 4, 3, 1, 2, 5, 4]
        rel material:binding = </World/Looks/Blue>
        def GeomSubset "Right" (prepend apiSchemas = ["MaterialBindingAPI"])
        {{
            uniform token elementType = "face"
            uniform token familyName = "materialBind"
            int[] indices = [1]
            rel material:binding = </World/Looks/Red>
        }}
        def GeomSubset "Other" (prepend apiSchemas = ["MaterialBindingAPI"])
        {{
            uniform token elementType = "face"
            uniform token familyName = "physics"
            int[] indices = [0]
            rel material:binding = </World/Looks/Red>
        }}
    }}
    def Camera "Cam"
    {{
        double3 xformOp:translate = (0, 0, 10)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }}
{}
}}"#,
            looks()
        ),
    );
    let by_path = |p: &str| s.prims.iter().find(|x| x.path == p).unwrap();
    assert_eq!(s.prims.len(), 2);
    assert_eq!(by_path("/World/M/Right").material.diffuse, [1.0, 0.0, 0.0]);
    assert_eq!(by_path("/World/M").material.diffuse, [0.0, 0.0, 1.0]);
    for p in &s.prims {
        let Shape::Mesh(m) = &p.shape else { panic!() };
        assert_eq!(m.triangles.len(), 2, "{}", p.path);
    }
    assert!(
        s.warnings
            .iter()
            .any(|w| w.starts_with("/World/M/Other:") && w.contains("physics")),
        "{:?}",
        s.warnings
    );
    // left half blue, right half red
    let (w, h) = (40, 30);
    let (img, _) = render(&s, &opts(w, h), None).unwrap();
    let px = |x: u32, y: u32| img.pixels[(y * w + x) as usize];
    assert_eq!(px(15, 15), [0.0, 0.0, 1.0, 1.0]);
    assert_eq!(px(25, 15), [1.0, 0.0, 0.0, 1.0]);
    // bad subset indices are an error naming the subset
    let dir = std::env::temp_dir().join(format!("fragtex-loader-badsub-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.usda");
    std::fs::write(
        &p,
        r#"#usda 1.0
def Mesh "M"
{
    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    def GeomSubset "S"
    {
        uniform token familyName = "materialBind"
        int[] indices = [3]
    }
}
def Camera "C" {}
"#,
    )
    .unwrap();
    let e = fragtex_render::scene::usd::load(&p).unwrap_err();
    assert!(e.starts_with("/M/S:") && e.contains("outside"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn sampled(start: &str) -> Scene {
    let meta = if start.is_empty() {
        String::new()
    } else {
        format!("(\n    {start}\n)\n")
    };
    load(
        "samples",
        &format!(
            r#"{meta}
def Sphere "Ball"
{{
    double radius.timeSamples = {{ 1: 0.5, 11: 1.5 }}
    double3 xformOp:translate = (9, 9, 9)
    double3 xformOp:translate.timeSamples = {{ 1: (0, 0, 0), 11: (5, 0, 0) }}
    uniform token[] xformOpOrder = ["xformOp:translate"]
}}
def Camera "Cam"
{{
    double3 xformOp:translate = (0, 0, 10)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}}"#
        ),
    )
}

#[test]
fn time_samples_are_read_at_start_time_or_earliest() {
    let radius = |s: &Scene| match s.prims[0].shape {
        Shape::Sphere { radius } => radius,
        _ => panic!(),
    };
    // no startTimeCode: the earliest samples (over the default value)
    let s = sampled("");
    assert_eq!(s.prims[0].to_world.w_axis.truncate(), DVec3::ZERO);
    assert_eq!(radius(&s), 0.5);
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("2 time-sampled") && w.contains("earliest")),
        "{:?}",
        s.warnings
    );
    // startTimeCode between samples: linear interpolation
    let s = sampled("startTimeCode = 6");
    assert!((s.prims[0].to_world.w_axis.truncate() - DVec3::new(2.5, 0.0, 0.0)).length() < 1e-12);
    assert!((radius(&s) - 1.0).abs() < 1e-12);
    assert!(
        s.warnings.iter().any(|w| w.contains("startTimeCode 6")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn cone_and_capsule_are_meshes_with_a_warning() {
    let s = load(
        "quadrics",
        r#"
def Xform "World"
{
    def Cone "Cone"
    {
        double radius = 1
        double height = 2
        uniform token axis = "Y"
        double3 xformOp:translate = (-2, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
    def Capsule "Pill"
    {
        double radius = 0.5
        double height = 1
        double3 xformOp:translate = (2, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
    def Points "Dust"
    {
        point3f[] points = [(0, 0, 0)]
    }
    def Camera "Cam"
    {
        double3 xformOp:translate = (0, 0, 10)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
}"#,
    );
    assert_eq!(s.prims.len(), 2);
    for name in ["/World/Cone:", "/World/Pill:", "/World/Dust:"] {
        assert!(
            s.warnings.iter().any(|w| w.starts_with(name)),
            "no warning for {name} in {:?}",
            s.warnings
        );
    }
    let t = Tracer::new(&s).unwrap();
    // the cone (axis Y, apex up) halfway up: radius 1/2, minus the facets'
    // sagitta at most
    let h = t
        .closest(&ray(DVec3::new(-1.99, 0.0, 5.0), DVec3::NEG_Z))
        .unwrap();
    let r = DVec2::new(h.point.x + 2.0, h.point.z).length();
    assert!(r <= 0.5 + 1e-12 && r > 0.5 * (std::f64::consts::PI / 64.0).cos() - 1e-12);
    assert!((h.chart.st.y - 0.5).abs() < 1e-12, "{}", h.chart.st);
    // the capsule (axis Z) seen end-on: next to its pole at z = 1/2 + 1/2
    let h = t
        .closest(&ray(DVec3::new(2.001, 0.0005, 5.0), DVec3::NEG_Z))
        .unwrap();
    assert!((h.point.z - 1.0).abs() < 1e-4, "{}", h.point);
    assert!((h.chart.st.y - 1.0).abs() < 1e-4, "{}", h.chart.st);
    let (img, _) = render(&s, &opts(48, 24), None).unwrap();
    assert!(img.pixels.iter().all(|p| p.iter().all(|v| v.is_finite())));
}
