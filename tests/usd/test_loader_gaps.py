"""Conformance beyond the basics: an orthographic camera, Cube / Cone /
Capsule, GeomSubset material bindings and time samples, authored with pxr;
`fragtex inspect` must agree with what pxr computes (Gf.Camera frustum,
BBoxCache world bounds, ComputeBoundMaterial, transforms at the time fragtex
reads: startTimeCode, else Usd.TimeCode.EarliestTime()), and `fragtex
render` must run on each scene."""

import json
import pathlib
import subprocess

import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt


def inspect(fragtex_bin, path):
    r = subprocess.run(
        [str(fragtex_bin), "inspect", "--json", str(path)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def render(fragtex_bin, path, tmp_path):
    out, stats = tmp_path / "out.png", tmp_path / "stats.json"
    r = subprocess.run(
        [
            str(fragtex_bin), "render", str(path), "-o", str(out),
            "--width", "40", "--height", "30", "--stats", str(stats), "--quiet",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 0
    return json.loads(stats.read_text())


def close(a, b, tol=1e-5):
    return all(abs(x - y) <= tol * (1.0 + abs(y)) for x, y in zip(a, b, strict=True))


def camera(stage, path="/Cam", z=10.0):
    cam = UsdGeom.Camera.Define(stage, path)
    cam.AddTranslateOp().Set(Gf.Vec3d(0.0, 0.0, z))
    cam.CreateHorizontalApertureAttr(32.0)
    cam.CreateVerticalApertureAttr(24.0)
    return cam


def material(stage, path, rgb):
    mat = UsdShade.Material.Define(stage, path)
    surf = UsdShade.Shader.Define(stage, path + "/S")
    surf.CreateIdAttr("UsdPreviewSurface")
    surf.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*rgb))
    mat.CreateSurfaceOutput().ConnectToSource(surf.ConnectableAPI(), "surface")
    return mat


@pytest.fixture(params=["usda", "usdc"])
def fmt(request):
    return request.param


def save(stage, path, fmt):
    stage.GetRootLayer().Save()
    if fmt == "usda":
        return path
    out = path.with_suffix(".usdc")
    Usd.Stage.Open(str(path)).Export(str(out))
    return out


def test_orthographic_camera(fragtex_bin, tmp_path, fmt):
    p = tmp_path / "ortho.usda"
    stage = Usd.Stage.CreateNew(str(p))
    UsdGeom.Sphere.Define(stage, "/Ball")
    cam = camera(stage)
    cam.AddRotateYOp().Set(12.0)
    cam.CreateProjectionAttr(UsdGeom.Tokens.orthographic)
    cam.CreateHorizontalApertureOffsetAttr(3.0)
    path = save(stage, p, fmt)
    got = inspect(fragtex_bin, path)["camera"]
    stage = Usd.Stage.Open(str(path))
    gcam = UsdGeom.Camera(stage.GetPrimAtPath("/Cam")).GetCamera(Usd.TimeCode.Default())
    fr = gcam.frustum
    assert fr.GetProjectionType() == Gf.Frustum.Orthographic
    assert got["projection"] == "orthographic"
    assert close(got["eye"], list(fr.GetPosition()))
    assert close(got["forward"], list(fr.ComputeViewDirection()))
    assert close(got["up"], list(fr.ComputeUpVector()))
    # the window in scene units: half extents about its (offset) centre
    win = fr.GetWindow()
    half = (win.GetMax() - win.GetMin()) / 2.0
    assert close(got["tan_half_fov"], [half[0], half[1]])
    centre = (win.GetMax() + win.GetMin()) / 2.0
    assert close([got["horizontal_aperture_offset"] / 10.0, 0.0], [centre[0], centre[1]])
    assert got["resolution"] == [512, 384]
    st = render(fragtex_bin, path, tmp_path)
    assert st["rays"]["corner"] == 41 * 31


def test_cube_cone_capsule_bounds(fragtex_bin, tmp_path, fmt):
    p = tmp_path / "shapes.usda"
    stage = Usd.Stage.CreateNew(str(p))
    cube = UsdGeom.Cube.Define(stage, "/World/Box")
    cube.CreateSizeAttr(1.5)
    cube.AddTranslateOp().Set(Gf.Vec3d(-3.0, 0.5, 0.0))
    cube.AddRotateXYZOp().Set(Gf.Vec3f(10.0, 30.0, 0.0))
    cone = UsdGeom.Cone.Define(stage, "/World/Cone")
    cone.CreateRadiusAttr(0.8)
    cone.CreateHeightAttr(2.5)
    cone.CreateAxisAttr(UsdGeom.Tokens.x)
    cap = UsdGeom.Capsule.Define(stage, "/World/Pill")
    cap.CreateRadiusAttr(0.4)
    cap.CreateHeightAttr(1.2)
    cap.CreateAxisAttr(UsdGeom.Tokens.y)
    cap.AddTranslateOp().Set(Gf.Vec3d(3.0, 0.0, 0.0))
    camera(stage, z=12.0)
    path = save(stage, p, fmt)
    got = {q["path"]: q for q in inspect(fragtex_bin, path)["prims"]}
    stage = Usd.Stage.Open(str(path))
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_])
    for prim in ["/World/Box", "/World/Cone", "/World/Pill"]:
        pts = got[prim]["points_world"]
        lo = [min(q[i] for q in pts) for i in range(3)]
        hi = [max(q[i] for q in pts) for i in range(3)]
        # the box's corners are points; the tessellations have vertices on
        # the extremal circles and poles, so the bounds agree exactly
        box = cache.ComputeWorldBound(stage.GetPrimAtPath(prim)).ComputeAlignedRange()
        assert close(lo, list(box.GetMin()), 1e-6), (prim, lo, box)
        assert close(hi, list(box.GetMax()), 1e-6), (prim, hi, box)
    assert got["/World/Box"]["triangles"] == 12
    warns = inspect(fragtex_bin, path)["warnings"]
    assert any(w.startswith("/World/Cone:") for w in warns), warns
    assert any(w.startswith("/World/Pill:") for w in warns), warns
    assert not any(w.startswith("/World/Box:") for w in warns), warns
    render(fragtex_bin, path, tmp_path)


def test_geom_subset_materials(fragtex_bin, tmp_path, fmt):
    p = tmp_path / "subsets.usda"
    stage = Usd.Stage.CreateNew(str(p))
    mesh = UsdGeom.Mesh.Define(stage, "/World/M")
    mesh.CreateSubdivisionSchemeAttr("none")
    mesh.CreatePointsAttr(
        [(-3, -1, 0), (-1, -1, 0), (1, -1, 0), (3, -1, 0), (-3, 1, 0), (-1, 1, 0), (1, 1, 0), (3, 1, 0)]
    )
    mesh.CreateFaceVertexCountsAttr([4, 4, 4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 5, 4, 1, 2, 6, 5, 2, 3, 7, 6])
    red = material(stage, "/World/Looks/Red", (1, 0, 0))
    blue = material(stage, "/World/Looks/Blue", (0, 0, 1))
    grey = material(stage, "/World/Looks/Grey", (0.5, 0.5, 0.5))
    api = UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim())
    api.Bind(grey)
    s_red = api.CreateMaterialBindSubset("Red", Vt.IntArray([0, 2]), UsdGeom.Tokens.face)
    s_blue = api.CreateMaterialBindSubset("Blue", Vt.IntArray([1]), UsdGeom.Tokens.face)
    UsdShade.MaterialBindingAPI.Apply(s_red.GetPrim()).Bind(red)
    UsdShade.MaterialBindingAPI.Apply(s_blue.GetPrim()).Bind(blue)
    camera(stage, z=14.0)
    path = save(stage, p, fmt)
    got = {q["path"]: q for q in inspect(fragtex_bin, path)["prims"]}
    stage = Usd.Stage.Open(str(path))
    faces = {}
    for sub in UsdShade.MaterialBindingAPI(stage.GetPrimAtPath("/World/M")).GetMaterialBindSubsets():
        sp = str(sub.GetPath())
        bound, _ = UsdShade.MaterialBindingAPI(sub.GetPrim()).ComputeBoundMaterial()
        assert got[sp]["material"]["path"] == str(bound.GetPath())
        faces[sp] = len(sub.GetIndicesAttr().Get())
        # each quad is two triangles
        assert got[sp]["triangles"] == 2 * faces[sp]
    # every face in a subset: no prim left for the mesh itself
    assert sum(faces.values()) == 3 and "/World/M" not in got
    assert got["/World/M/Red"]["material"]["diffuse"] == [1.0, 0.0, 0.0]
    render(fragtex_bin, path, tmp_path)


@pytest.mark.parametrize("start", [None, 6.0])
def test_time_samples(fragtex_bin, tmp_path, fmt, start):
    p = tmp_path / "anim.usda"
    stage = Usd.Stage.CreateNew(str(p))
    ball = UsdGeom.Sphere.Define(stage, "/World/Ball")
    op = ball.AddTranslateOp()
    op.Set(Gf.Vec3d(9.0, 9.0, 9.0))  # default, overridden by the samples
    op.Set(Gf.Vec3d(0.0, 0.0, 0.0), 1.0)
    op.Set(Gf.Vec3d(4.0, 2.0, 0.0), 11.0)
    ball.CreateRadiusAttr().Set(0.5, 1.0)
    ball.GetRadiusAttr().Set(1.5, 11.0)
    if start is not None:
        stage.SetStartTimeCode(start)
    camera(stage, z=15.0)
    path = save(stage, p, fmt)
    got = inspect(fragtex_bin, path)
    b = next(q for q in got["prims"] if q["path"] == "/World/Ball")
    stage = Usd.Stage.Open(str(path))
    t = Usd.TimeCode.EarliestTime() if start is None else Usd.TimeCode(start)
    prim = UsdGeom.Sphere(stage.GetPrimAtPath("/World/Ball"))
    m = prim.ComputeLocalToWorldTransform(t)
    assert close(b["centre_world"], list(m.Transform(Gf.Vec3d(0, 0, 0))))
    assert b["radius"] == pytest.approx(prim.GetRadiusAttr().Get(t))
    assert any("time-sampled" in w for w in got["warnings"]), got["warnings"]
    render(fragtex_bin, path, tmp_path)
