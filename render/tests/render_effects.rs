//! The effects a scene may call for, each against a closed form or an
//! independent count: area lights (disk, rect and sphere form factors, a
//! penumbra), the dome's ambient light (exact for a constant dome) and its
//! occlusion, shadow rays through cutouts and transparency, partial
//! transparency over what lies behind, and that each runs only where the
//! scene has it. (tests/usd/test_effects.py checks cutout coverage, the dome
//! background, emission, normal maps and instancing against pxr.)

use std::path::{Path, PathBuf};

use fragtex_render::frame::{Filter, Image, RenderOptions, render};
use fragtex_render::scene::Scene;

/// Write `body` (and PNGs made by `files`) in a fresh directory; load it.
/// Textures are read at render time, so the directory lives as long as the
/// returned guard.
fn load(name: &str, body: &str, files: impl FnOnce(&Path)) -> (Scene, tempfile::TempDir) {
    let dir = tempfile::Builder::new()
        .prefix(&format!("fragtex-effects-{name}-"))
        .tempdir()
        .unwrap();
    files(dir.path());
    let p: PathBuf = dir.path().join(format!("{name}.usda"));
    std::fs::write(&p, format!("#usda 1.0\n{body}")).unwrap();
    let s = fragtex_render::scene::usd::load(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
    (s, dir)
}

fn opts(w: u32, h: u32) -> RenderOptions {
    RenderOptions {
        width: w,
        height: h,
        threads: Some(1),
        ..RenderOptions::default()
    }
}

fn px(img: &Image, x: u32, y: u32) -> [f32; 4] {
    img.pixels[(y * img.width + x) as usize]
}

/// A large white ground in the XY plane (facing +Z), an orthographic camera
/// looking down at `(cx, cy)` with half-width `half`, and `extra` prims.
fn ground_scene(cx: f64, cy: f64, half: f64, albedo: f64, extra: &str) -> String {
    format!(
        r#"(
    upAxis = "Z"
)
def Mesh "Ground" (prepend apiSchemas = ["MaterialBindingAPI"])
{{
    uniform token subdivisionScheme = "none"
    point3f[] points = [(-50, -50, 0), (50, -50, 0), (50, 50, 0), (-50, 50, 0)]
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    rel material:binding = </Looks/White>
}}
def Scope "Looks"
{{
    def Material "White"
    {{
        token outputs:surface.connect = </Looks/White/S.outputs:surface>
        def Shader "S"
        {{
            uniform token info:id = "UsdPreviewSurface"
            color3f inputs:diffuseColor = ({albedo}, {albedo}, {albedo})
            token outputs:surface
        }}
    }}
}}
def Camera "Cam"
{{
    double3 xformOp:translate = ({cx}, {cy}, 20)
    uniform token[] xformOpOrder = ["xformOp:translate"]
    token projection = "orthographic"
    float horizontalAperture = {ap}
    float verticalAperture = {ap}
    float2 clippingRange = (0.1, 100)
}}
{extra}
"#,
        ap = 20.0 * half
    )
}

#[test]
fn area_lights_match_their_closed_forms() {
    let (h, r, l) = (2.0f64, 0.75f64, 3.0f64);
    let cases: Vec<(&str, String, f64)> = vec![
        (
            "disk",
            format!(
                r#"def DiskLight "L" {{ float inputs:intensity = {l}
    float inputs:radius = {r}
    double3 xformOp:translate = (0, 0, {h})
    uniform token[] xformOpOrder = ["xformOp:translate"] }}"#
            ),
            // a disk facing the point on its axis: L R² / (h² + R²)
            l * r * r / (h * h + r * r),
        ),
        (
            "sphere",
            format!(
                r#"def SphereLight "L" {{ float inputs:intensity = {l}
    float inputs:radius = {r}
    double3 xformOp:translate = (0, 0, {h})
    uniform token[] xformOpOrder = ["xformOp:translate"] }}"#
            ),
            // a sphere above the horizon: L sin²α = L (R/d)²
            l * (r / h).powi(2),
        ),
        (
            "rect",
            format!(
                r#"def RectLight "L" {{ float inputs:intensity = {l}
    float inputs:width = 1.5
    float inputs:height = 0.8
    double3 xformOp:translate = (0, 0, {h})
    uniform token[] xformOpOrder = ["xformOp:translate"] }}"#
            ),
            {
                // the form factor to a parallel rectangle, four corner
                // rectangles of half its sides
                let corner = |x: f64, y: f64| {
                    let (x, y) = (x / h, y / h);
                    let (a, b) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
                    (x / a * (y / a).atan() + y / b * (x / b).atan()) / (2.0 * std::f64::consts::PI)
                };
                l * 4.0 * corner(0.75, 0.4)
            },
        ),
    ];
    for (name, light, want) in cases {
        let (s, _dir) = load(name, &ground_scene(0.0, 0.0, 0.002, 1.0, &light), |_| {});
        assert_eq!(s.lights.len(), 1, "{name}");
        let mut o = opts(3, 3);
        o.light_samples = 1024;
        let (img, st) = render(&s, &o, None).unwrap();
        assert_eq!(st.effects.area_lights, 1);
        assert_eq!(st.effects.light_samples, 1024);
        assert!(st.rays.shadow > 0, "{name}: soft shadow rays");
        let got = f64::from(px(&img, 1, 1)[0]);
        assert!(
            (got - want).abs() < 0.01 * want,
            "{name}: {got} vs closed form {want}"
        );
        // the stated number of rays: samples per shaded point (9 pixels'
        // 16 corners, all lit)
        assert_eq!(st.rays.shadow, 16 * 1024, "{name}");
    }
}

#[test]
fn an_area_light_casts_a_penumbra() {
    // a disk light above a wall edge: the ground across the edge goes from
    // shadow to light through intermediate values
    let blocker = r#"def Mesh "Wall" {
    uniform token subdivisionScheme = "none"
    point3f[] points = [(-10, -10, 1), (0, -10, 1), (0, 10, 1), (-10, 10, 1)]
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
}
def DiskLight "L" { float inputs:intensity = 1
    float inputs:radius = 1
    double3 xformOp:translate = (0, 0, 3)
    uniform token[] xformOpOrder = ["xformOp:translate"] }"#;
    let (mut s, _dir) = load(
        "penumbra",
        &ground_scene(0.0, 0.0, 1.6, 1.0, blocker),
        |_| {},
    );
    // look up from under the wall (z = 1) at the ground; from x <= -0.5
    // the wall hides the whole disk, from x >= 0.5 none of it
    s.camera.to_world = glam::DMat4::from_translation(glam::DVec3::new(0.0, 0.0, 0.5));
    let mut o = opts(32, 32);
    o.light_samples = 256;
    let (img, _) = render(&s, &o, None).unwrap();
    // pixel i spans x in [-1.6 + 0.1 i, -1.5 + 0.1 i]
    let row: Vec<f32> = (0..32).map(|x| px(&img, x, 16)[0]).collect();
    let (lo, hi) = (row[5], row[21]);
    assert!(row[..10].iter().all(|&v| v < 1e-6), "umbra: {row:?}");
    // the full disk on its axis would give L R² / (h² + R²) = 0.1
    assert!(hi > 0.05 && hi < 0.1, "{row:?}");
    let between = row[10..21]
        .iter()
        .filter(|&&v| v > lo + 0.05 * (hi - lo) && v < hi - 0.05 * (hi - lo))
        .count();
    assert!(between >= 7, "penumbra pixels {between}: {row:?}");
    for w in row[..22].windows(2) {
        assert!(
            w[1] >= w[0] - 0.01 * hi,
            "monotone across the penumbra: {row:?}"
        );
    }
}

#[test]
fn a_constant_dome_lights_a_surface_by_its_albedo_exactly() {
    let dome = r#"def DomeLight "Sky" {
    color3f inputs:color = (0.5, 0.6, 0.7)
    float inputs:intensity = 1
}"#;
    let (s, _dir) = load("dome", &ground_scene(0.0, 0.0, 1.0, 0.8, dome), |_| {});
    assert!(s.dome.is_some() && s.lights.is_empty());
    let (img, st) = render(&s, &opts(8, 8), None).unwrap();
    assert!(st.effects.dome && !st.effects.dome_texture && st.effects.shading);
    assert_eq!(st.effects.dome_samples, 16);
    assert!(st.rays.ambient > 0 && st.rays.shadow == 0);
    for (k, want) in [0.5, 0.6, 0.7].into_iter().enumerate() {
        let got = f64::from(px(&img, 4, 4)[k]);
        assert!((got - 0.8 * want).abs() < 1e-6, "{got} vs {}", 0.8 * want);
    }
    // an overhang occludes part of the sky
    let roof = r#"def DomeLight "Sky" { float inputs:intensity = 1 }
def Mesh "Roof" {
    uniform token subdivisionScheme = "none"
    point3f[] points = [(-1, -1, 0.3), (1, -1, 0.3), (1, 1, 0.3), (-1, 1, 0.3)]
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
}"#;
    let (mut s, _dir) = load("roof", &ground_scene(0.0, 0.0, 0.1, 1.0, roof), |_| {});
    // look from below the roof, at the ground under its centre
    s.camera.to_world = glam::DMat4::from_translation(glam::DVec3::new(0.0, 0.0, 0.2));
    let (img, st) = render(&s, &opts(4, 4), None).unwrap();
    let under = px(&img, 2, 2)[0];
    // the unoccluded sky through the roof's sides: the cosine-weighted
    // share of the hemisphere below 0.3 / sqrt(1 + 0.09) elevation...
    // bounded: well below 1, above 0
    assert!(under > 0.02 && under < 0.3, "{under}");
    assert!(st.rays.ambient > 0);
    // without dome shadows: unoccluded, exactly 1
    let mut o = opts(4, 4);
    o.dome_samples = 0;
    let (img, st) = render(&s, &o, None).unwrap();
    assert_eq!(st.rays.ambient, 0);
    assert!((px(&img, 2, 2)[0] - 1.0).abs() < 1e-6);
}

/// A 2 x 2 RGBA texture: alpha 255 on the diagonal, 0 off it; white.
fn checker_alpha(dir: &Path) {
    image::RgbaImage::from_fn(2, 2, |x, y| {
        image::Rgba([255, 255, 255, if x == y { 255 } else { 0 }])
    })
    .save(dir.join("mask.png"))
    .unwrap();
}

fn card(opacity: &str) -> String {
    format!(
        r#"def Mesh "Card" (prepend apiSchemas = ["MaterialBindingAPI"])
{{
    uniform token subdivisionScheme = "none"
    point3f[] points = [(-0.5, -0.5, 1), (0.5, -0.5, 1), (0.5, 0.5, 1), (-0.5, 0.5, 1)]
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    texCoord2f[] primvars:st = [(0, 0), (1, 0), (1, 1), (0, 1)] (interpolation = "vertex")
    rel material:binding = </CardLook>
}}
def Material "CardLook"
{{
    token outputs:surface.connect = </CardLook/S.outputs:surface>
    def Shader "S"
    {{
        uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor = (1, 1, 1)
        {opacity}
        token outputs:surface
    }}
    def Shader "T"
    {{
        uniform token info:id = "UsdUVTexture"
        asset inputs:file = @mask.png@
        token inputs:sourceColorSpace = "raw"
        token inputs:wrapS = "clamp"
        token inputs:wrapT = "clamp"
        float outputs:a
    }}
}}
def DistantLight "Sun"
{{
    float inputs:intensity = 1
    float3 xformOp:rotateXYZ = (0, -45, 0)
    uniform token[] xformOpOrder = ["xformOp:rotateXYZ"]
}}
"#
    )
}

#[test]
fn shadow_rays_see_cutouts_and_transparency() {
    // the light is towards (-1, 0, 1) / sqrt 2 (rotateY -45 turns +Z to
    // -X): the card (z = 1, x in [-0.5, 0.5]) shadows the ground at x in
    // [0.5, 1.5], where the camera looks (and the card is out of view)
    let lit_share = |opacity: &str, name: &str| {
        let (s, _dir) = load(
            name,
            &ground_scene(1.0, 0.0, 0.45, 1.0, &card(opacity)),
            checker_alpha,
        );
        let (img, st) = render(&s, &opts(24, 24), None).unwrap();
        let full = std::f32::consts::FRAC_1_SQRT_2;
        let lit = img
            .pixels
            .iter()
            .filter(|p| (p[0] - full).abs() < 0.01)
            .count();
        let dark = img.pixels.iter().filter(|p| p[0] < 0.01).count();
        (lit, dark, img, st)
    };
    let (l0, d0, _, st) = lit_share("", "opaque");
    assert!(!st.effects.cutouts && !st.effects.transparency);
    let (l1, d1, _, st1) = lit_share(
        r#"float inputs:opacity.connect = </CardLook/T.outputs:a>
            float inputs:opacityThreshold = 0.5"#,
        "cutout",
    );
    assert!(st1.effects.cutouts);
    let n = 24 * 24;
    // opaque: the view is all shadow; the cutout's diagonal mask lets half
    // the light through
    assert!(
        d0 > n * 9 / 10 && l0 == 0,
        "opaque card: {l0} lit, {d0} dark"
    );
    assert!(
        (l1 as f64 - n as f64 / 2.0).abs() < 0.1 * n as f64,
        "cutout: {l1} lit"
    );
    assert!(
        (d1 as f64 - n as f64 / 2.0).abs() < 0.1 * n as f64,
        "cutout: {d1} dark"
    );
    // a constant opacity of 0.3 passes 70 % of the light
    let (_, _, img, st) = lit_share("float inputs:opacity = 0.3", "partial");
    assert!(st.effects.transparency && !st.effects.cutouts);
    let want = 0.7 * std::f32::consts::FRAC_1_SQRT_2;
    let centre = px(&img, 12, 12)[0];
    assert!((centre - want).abs() < 1e-4, "{centre} vs {want}");
}

#[test]
fn partial_transparency_composites_over_what_lies_behind() {
    let body = r#"def Mesh "Ground" (prepend apiSchemas = ["MaterialBindingAPI"])
{
    uniform token subdivisionScheme = "none"
    point3f[] points = [(-50, -50, 0), (50, -50, 0), (50, 50, 0), (-50, 50, 0)]
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    rel material:binding = </Red>
}
def Mesh "Pane" (prepend apiSchemas = ["MaterialBindingAPI"])
{
    uniform token subdivisionScheme = "none"
    point3f[] points = [(-5, -5, 1), (5, -5, 1), (5, 5, 1), (-5, 5, 1)]
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    rel material:binding = </Glass>
}
def Material "Red" {
    token outputs:surface.connect = </Red/S.outputs:surface>
    def Shader "S" { uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor = (1, 0, 0)
        token outputs:surface }
}
def Material "Glass" {
    token outputs:surface.connect = </Glass/S.outputs:surface>
    def Shader "S" { uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor = (0.2, 0.4, 1)
        float inputs:opacity = 0.25
        token outputs:surface }
}
def Camera "Cam" {
    double3 xformOp:translate = (0, 0, 10)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}"#;
    let (s, _dir) = load("glass", body, |_| {});
    for filter in [Filter::Fragment, Filter::Point, Filter::Mip] {
        let mut o = opts(8, 6);
        o.filter = filter;
        let (img, st) = render(&s, &o, None).unwrap();
        assert!(st.effects.transparency);
        let p = px(&img, 4, 3);
        let want = [0.25 * 0.2 + 0.75, 0.25 * 0.4, 0.25 * 1.0, 1.0];
        for k in 0..4 {
            assert!(
                (p[k] - want[k]).abs() < 1e-6,
                "{filter:?}: {p:?} vs {want:?}"
            );
        }
        if filter == Filter::Fragment {
            assert!(st.rays.continuation > 0);
        }
    }
}

#[test]
fn effects_run_only_when_the_scene_calls_for_them() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes");
    let horizon = fragtex_render::scene::usd::load(&dir.join("horizon.usda")).unwrap();
    let (_, st) = render(&horizon, &opts(64, 48), None).unwrap();
    let e = &st.effects;
    assert!(
        !(e.shading || e.shadows || e.dome || e.cutouts || e.transparency || e.emission)
            && !(e.normal_maps || e.default_camera)
            && e.instances == 0
            && e.area_lights == 0
    );
    assert_eq!(
        (st.rays.shadow, st.rays.continuation, st.rays.ambient),
        (0, 0, 0)
    );
    let foliage = fragtex_render::scene::usd::load(&dir.join("foliage.usda")).unwrap();
    assert!(foliage.warnings.is_empty(), "{:?}", foliage.warnings);
    let mut o = opts(48, 32);
    o.dome_samples = 4;
    let (img, st) = render(&foliage, &o, None).unwrap();
    let e = &st.effects;
    assert!(e.cutouts && e.dome && e.dome_texture && e.normal_maps && e.shadows);
    assert_eq!((e.instances, e.prototypes, e.area_lights), (7, 1, 0));
    assert!(st.rays.continuation > 0 && st.rays.ambient > 0 && st.rays.shadow > 0);
    assert!(
        img.pixels
            .iter()
            .flatten()
            .all(|v| v.is_finite() && *v >= 0.0)
    );
    // the sky is the background: every pixel is covered
    assert!(img.pixels.iter().all(|p| p[3] == 1.0));
    // the same scene through the sampling and MIP filters
    for f in [Filter::Supersample(2), Filter::Mip] {
        let mut o = o.clone();
        o.filter = f;
        let (img, _) = render(&foliage, &o, None).unwrap();
        assert!(
            img.pixels
                .iter()
                .flatten()
                .all(|v| v.is_finite() && *v >= 0.0),
            "{f:?}"
        );
    }
}
