"""Conformance: scenes authored with Pixar's USD (pxr, PyPI usd-core) must be
understood by `fragtex inspect` exactly as pxr computes them (world-space
points via ComputeLocalToWorldTransform, st via PrimvarsAPI.ComputeFlattened,
camera frustum via Gf.Camera), in .usda, .usdc and .usdz; and `fragtex
render` must run on each."""

import json
import math
import pathlib
import shutil
import subprocess

import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, UsdUtils

ROOT = pathlib.Path(__file__).resolve().parents[2]
CHECKER = ROOT / "examples" / "scenes" / "textures" / "checker.png"


def author(path: pathlib.Path) -> pathlib.Path:
    """Nested transforms, a polygon mesh with indexed faceVarying st, a
    sphere, a transform2d'd texture and a camera."""
    shutil.copy(CHECKER, path.parent / "checker.png")
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    a = UsdGeom.Xform.Define(stage, "/World/A")
    a.AddTranslateOp().Set(Gf.Vec3d(1.0, 2.0, -3.0))
    a.AddRotateXYZOp().Set(Gf.Vec3f(10.0, 20.0, 30.0))
    a.AddScaleOp().Set(Gf.Vec3f(1.5, 0.5, 2.0))
    b = UsdGeom.Xform.Define(stage, "/World/A/B")
    b.AddOrientOp().Set(Gf.Quatf(0.9238795, 0.0, 0.3826834, 0.0))
    b.AddTranslateOp().Set(Gf.Vec3d(0.25, 0.0, 0.5))
    b.AddRotateZOp(opSuffix="tilt").Set(15.0)
    mesh = UsdGeom.Mesh.Define(stage, "/World/A/B/Quads")
    mesh.CreateSubdivisionSchemeAttr("none")
    mesh.CreatePointsAttr(
        [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0.5)]
    )
    mesh.CreateFaceVertexCountsAttr([4, 3, 3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3, 1, 4, 5, 1, 5, 2])
    pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
        "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
    )
    pv.Set([(0, 0), (1, 0), (1, 1), (0, 1), (0.5, 0.25), (0.75, 0.9)])
    pv.SetIndices([0, 1, 2, 3, 1, 4, 5, 1, 5, 2])
    sphere = UsdGeom.Sphere.Define(stage, "/World/A/Ball")
    sphere.CreateRadiusAttr(0.75)
    sphere.AddTranslateOp().Set(Gf.Vec3d(-2.0, 0.0, 0.0))

    mat = UsdShade.Material.Define(stage, "/World/Looks/M")
    surf = UsdShade.Shader.Define(stage, "/World/Looks/M/Surface")
    surf.CreateIdAttr("UsdPreviewSurface")
    tex = UsdShade.Shader.Define(stage, "/World/Looks/M/Tex")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set("checker.png")
    tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
    tex.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("mirror")
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw")
    xf = UsdShade.Shader.Define(stage, "/World/Looks/M/Place")
    xf.CreateIdAttr("UsdTransform2d")
    xf.CreateInput("scale", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(2.0, 3.0))
    xf.CreateInput("rotation", Sdf.ValueTypeNames.Float).Set(40.0)
    xf.CreateInput("translation", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(0.1, -0.2))
    rd = UsdShade.Shader.Define(stage, "/World/Looks/M/St")
    rd.CreateIdAttr("UsdPrimvarReader_float2")
    rd.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    rd_out = rd.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    xf.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(rd_out)
    xf_out = xf.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(xf_out)
    rgb = tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    surf.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(rgb)
    mat.CreateSurfaceOutput().ConnectToSource(surf.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)
    # bound on the parent: the sphere inherits it
    UsdShade.MaterialBindingAPI.Apply(a.GetPrim()).Bind(mat)

    cam = UsdGeom.Camera.Define(stage, "/World/Rig/Cam")
    rig = UsdGeom.Xform.Define(stage, "/World/Rig")
    rig.AddTranslateOp().Set(Gf.Vec3d(0.5, 1.0, 9.0))
    cam.AddRotateXOp().Set(-8.0)
    cam.AddRotateYOp().Set(5.0)
    cam.CreateFocalLengthAttr(28.0)
    cam.CreateHorizontalApertureAttr(32.0)
    cam.CreateVerticalApertureAttr(24.0)
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.05, 500.0))
    stage.GetRootLayer().Save()
    return path


@pytest.fixture(scope="module", params=["usda", "usdc", "usdz"])
def scene(request, tmp_path_factory):
    d = tmp_path_factory.mktemp(request.param)
    usda = author(d / "scene.usda")
    if request.param == "usda":
        return usda
    if request.param == "usdc":
        out = d / "scene.usdc"
        Usd.Stage.Open(str(usda)).Export(str(out))
        return out
    out = d / "scene.usdz"
    assert UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(usda)), str(out))
    return out


def inspect(fragtex_bin, path):
    r = subprocess.run(
        [str(fragtex_bin), "inspect", "--json", str(path)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def close(a, b, tol=1e-5):
    return all(abs(x - y) <= tol * (1.0 + abs(y)) for x, y in zip(a, b, strict=True))


def test_world_points_and_st(fragtex_bin, scene):
    got = inspect(fragtex_bin, scene)
    stage = Usd.Stage.Open(str(scene))
    prims = {p["path"]: p for p in got["prims"]}
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/A/B/Quads"))
    m = mesh.ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    q = prims["/World/A/B/Quads"]
    for row_got, i in zip(q["world_transform"], range(4), strict=True):
        assert close(row_got, list(m.GetRow(i))), (row_got, m.GetRow(i))
    pts = [m.Transform(Gf.Vec3d(p)) for p in mesh.GetPointsAttr().Get()]
    assert len(q["points_world"]) == len(pts)
    for a, b in zip(q["points_world"], pts, strict=True):
        assert close(a, list(b)), (a, b)
    pv = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
    flat = pv.ComputeFlattened()
    assert q["st"]["interpolation"] == pv.GetInterpolation()
    assert len(q["st"]["values"]) == len(flat)
    for a, b in zip(q["st"]["values"], flat, strict=True):
        assert close(a, list(b)), (a, b)
    assert q["triangles"] == 4  # a quad and two triangles

    ball = prims["/World/A/Ball"]
    bm = UsdGeom.Xformable(stage.GetPrimAtPath("/World/A/Ball")).ComputeLocalToWorldTransform(
        Usd.TimeCode.Default()
    )
    assert close(ball["centre_world"], list(bm.Transform(Gf.Vec3d(0, 0, 0))))
    assert ball["radius"] == pytest.approx(0.75)
    assert ball["material"]["path"] == "/World/Looks/M", "binding inherited from /World/A"


def test_material_and_transform2d(fragtex_bin, scene):
    got = inspect(fragtex_bin, scene)
    q = next(p for p in got["prims"] if p["path"] == "/World/A/B/Quads")
    t = q["material"]["texture"]
    assert t["wrap"] == ["repeat", "mirror"]
    assert t["colour_space"] == "Linear"
    assert t["exists"] or scene.suffix == ".usdz"
    assert t["varname"] == "st"
    # UsdTransform2d: st' = R(rot) (scale * st) + translation
    c, s = math.cos(math.radians(40)), math.sin(math.radians(40))
    want = [c * 2.0, s * 2.0, -s * 3.0, c * 3.0]
    assert close(t["transform2d"]["linear"], want)
    assert close(t["transform2d"]["translation"], [0.1, -0.2])


def test_camera_frustum(fragtex_bin, scene):
    got = inspect(fragtex_bin, scene)
    stage = Usd.Stage.Open(str(scene))
    gcam = UsdGeom.Camera(stage.GetPrimAtPath("/World/Rig/Cam")).GetCamera(Usd.TimeCode.Default())
    fr = gcam.frustum
    c = got["camera"]
    assert c["path"] == "/World/Rig/Cam"
    assert close(c["eye"], list(fr.GetPosition()))
    assert close(c["forward"], list(fr.ComputeViewDirection()))
    assert close(c["up"], list(fr.ComputeUpVector()))
    assert c["fov_deg"][0] == pytest.approx(gcam.GetFieldOfView(Gf.Camera.FOVHorizontal), rel=1e-5)
    assert c["fov_deg"][1] == pytest.approx(gcam.GetFieldOfView(Gf.Camera.FOVVertical), rel=1e-5)
    near, far = gcam.clippingRange.min, gcam.clippingRange.max
    assert close(c["clipping_range"], [near, far])
    # resolution follows the aperture aspect (32:24) with the default width
    assert c["resolution"] == [512, 384]


def test_render_runs(fragtex_bin, scene, tmp_path):
    out = tmp_path / "out.png"
    stats = tmp_path / "stats.json"
    r = subprocess.run(
        [
            str(fragtex_bin), "render", str(scene), "-o", str(out),
            "--width", "48", "--height", "36", "--stats", str(stats), "--quiet",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 0
    st = json.loads(stats.read_text())
    assert st["rays"]["corner"] == 49 * 37
    assert st["rays"]["shadow"] == 0 and not st["effects"]["shading"]
    assert not any("can't be read" in w for w in st["warnings"]), st["warnings"]
