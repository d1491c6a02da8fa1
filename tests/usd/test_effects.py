"""Effects real assets call for, each in a scene authored with pxr and
checked by a computation that does not reuse the renderer: the default
camera of a camera-less stage (usdrecord's framing, from pxr's BBoxCache and
Gf.Camera), `--camera` among several, cutout coverage (the exact integral of
the thresholded mask over each pixel's footprint, by polygon clipping), the
dome's background (the lat-long map integrated over each pixel's direction
quad, across the seam and around a pole), emission, a normal-mapped plane
under a distant light, and instancing (PointInstancer transforms against
ComputeInstanceTransformsAtTime, renders against flattened copies)."""

import json
import math
import subprocess

import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, Vt

from pngio import read_linear, srgb_to_linear, write_png


def inspect(fragtex_bin, path, *args):
    r = subprocess.run(
        [str(fragtex_bin), "inspect", "--json", str(path), *args], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def render(fragtex_bin, path, tmp_path, w, h, *args, name="out"):
    """Render to a 16-bit PNG; (linear rows, stats)."""
    out, stats = tmp_path / f"{name}.png", tmp_path / f"{name}.json"
    r = subprocess.run(
        [
            str(fragtex_bin), "render", str(path), "-o", str(out), "--png-bits", "16",
            "--width", str(w), "--height", str(h), "--stats", str(stats), "--quiet", *args,
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return read_linear(out), json.loads(stats.read_text())


def close(a, b, tol=1e-5):
    return all(abs(x - y) <= tol * (1.0 + abs(y)) for x, y in zip(a, b, strict=True))


def unit(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b, strict=True))


# ---- polygon clipping: exact areas of footprints over texels ----


def clip(poly, x0, y0, x1, y1):
    """Sutherland-Hodgman: the convex-or-not polygon clipped to a box."""

    def side(pts, inside, cut):
        out = []
        for i, p in enumerate(pts):
            q = pts[i - 1]
            if inside(p):
                if not inside(q):
                    out.append(cut(q, p))
                out.append(p)
            elif inside(q):
                out.append(cut(q, p))
        return out

    def cx(x):
        return lambda a, b: (x, a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0]))

    def cy(y):
        return lambda a, b: (a[0] + (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]), y)

    for inside, cut in (
        (lambda p: p[0] >= x0, cx(x0)),
        (lambda p: p[0] <= x1, cx(x1)),
        (lambda p: p[1] >= y0, cy(y0)),
        (lambda p: p[1] <= y1, cy(y1)),
    ):
        poly = side(poly, inside, cut)
        if not poly:
            return []
    return poly


def area(poly):
    return 0.5 * abs(sum(poly[i - 1][0] * p[1] - p[0] * poly[i - 1][1] for i, p in enumerate(poly)))


def integrate(poly, texel, w, h):
    """Mean over `poly` (texture plane, t down, tile units; u repeats, v
    clamps) of the box-filtered texels `texel(i, j)`."""
    us = [p[0] for p in poly]
    vs = [p[1] for p in poly]
    total, acc = area(poly), None
    for i in range(math.floor(min(us) * w), math.ceil(max(us) * w)):
        for j in range(max(0, math.floor(min(vs) * h)), min(h, math.ceil(max(vs) * h))):
            piece = clip(poly, i / w, j / h, (i + 1) / w, (j + 1) / h)
            if not piece:
                continue
            a = area(piece)
            c = texel(i % w, j)
            acc = [a * x for x in c] if acc is None else [s + a * x for s, x in zip(acc, c, strict=True)]
    return [x / total for x in acc]


def corner_dirs(cam, x, y, w, h):
    """World ray direction through image point (x, y) (perspective)."""
    a = (2.0 * x / w - 1.0) * cam["tan_half_fov"][0]
    b = (1.0 - 2.0 * y / h) * cam["tan_half_fov"][1]
    return [f + a * r + b * u for f, r, u in zip(cam["forward"], cam["right"], cam["up"], strict=True)]


def ortho_point(cam, x, y, w, h):
    """World point of image point (x, y) on an orthographic camera's image plane."""
    a = (2.0 * x / w - 1.0) * cam["tan_half_fov"][0]
    b = (1.0 - 2.0 * y / h) * cam["tan_half_fov"][1]
    return [e + a * r + b * u for e, r, u in zip(cam["eye"], cam["right"], cam["up"], strict=True)]


def bind(prim, mat):
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(mat)


def surface(stage, path):
    mat = UsdShade.Material.Define(stage, path)
    surf = UsdShade.Shader.Define(stage, path + "/S")
    surf.CreateIdAttr("UsdPreviewSurface")
    mat.CreateSurfaceOutput().ConnectToSource(surf.ConnectableAPI(), "surface")
    return mat, surf


def uv_texture(stage, path, file, raw=True, wrap="repeat"):
    tex = UsdShade.Shader.Define(stage, path)
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file)
    if raw:
        tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw")
    tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set(wrap)
    tex.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set(wrap)
    return tex


def quad(stage, path, corners, st):
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreateSubdivisionSchemeAttr("none")
    mesh.CreatePointsAttr(corners)
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
        "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex
    )
    pv.Set(st)
    return mesh


def ortho_camera(stage, path, z, half):
    cam = UsdGeom.Camera.Define(stage, path)
    cam.AddTranslateOp().Set(Gf.Vec3d(0.0, 0.0, z))
    cam.CreateProjectionAttr(UsdGeom.Tokens.orthographic)
    cam.CreateHorizontalApertureAttr(20.0 * half)
    cam.CreateVerticalApertureAttr(20.0 * half)
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.01, 100.0))
    return cam


# ---- cameras ----


@pytest.mark.parametrize("up", ["Y", "Z"])
def test_camera_less_stage_is_framed_as_usdrecord_does(fragtex_bin, tmp_path, up):
    p = tmp_path / "nocam.usda"
    stage = Usd.Stage.CreateNew(str(p))
    UsdGeom.SetStageUpAxis(stage, up)
    box = UsdGeom.Cube.Define(stage, "/World/Box")
    box.CreateSizeAttr(2.0)
    box.AddTranslateOp().Set(Gf.Vec3d(3.0, 1.0, -2.0))
    box.AddScaleOp().Set(Gf.Vec3f(1.0, 2.0, 0.5))
    ball = UsdGeom.Sphere.Define(stage, "/World/Ball")
    ball.CreateRadiusAttr(1.5)
    ball.AddTranslateOp().Set(Gf.Vec3d(-4.0, 0.5, 1.0))
    pts = [(0, 0, 0), (2, 0, 0), (2, 1, 3), (0, 1, 3)]
    m = quad(stage, "/World/Sheet", pts, [(0, 0), (1, 0), (1, 1), (0, 1)])
    m.CreateExtentAttr(UsdGeom.PointBased.ComputeExtent(pts))
    m.AddTranslateOp().Set(Gf.Vec3d(0.0, -3.0, 0.5))
    stage.GetRootLayer().Save()

    got = inspect(fragtex_bin, p)
    cam = got["camera"]
    assert cam["default"] and got["cameras"] == []
    assert any("no Camera prim" in w and "usdrecord" in w for w in got["warnings"]), got["warnings"]
    # usdrecord (UsdAppUtilsFrameRecorder::_ComputeCameraToFrameStage)
    cache = UsdGeom.BBoxCache(Usd.TimeCode.EarliestTime(), [UsdGeom.Tokens.default_], True)
    bbox = cache.ComputeWorldBound(stage.GetPseudoRoot())
    centre = bbox.ComputeCentroid()
    dim = bbox.ComputeAlignedRange().GetSize()
    gcam = Gf.Camera()
    corner = (dim[0], dim[1]) if up == "Y" else (dim[0], dim[2])
    radius = math.hypot(corner[0] / 2, corner[1] / 2)
    half = math.radians(gcam.GetFieldOfView(Gf.Camera.FOVHorizontal) / 2)
    dist = radius / math.tan(half) + (dim[2] if up == "Y" else dim[1]) / 2
    xf = Gf.Matrix4d(1.0)
    if up == "Y":
        xf.SetTranslate(centre + Gf.Vec3d(0, 0, dist))
    else:
        xf.SetRotate(Gf.Rotation(Gf.Vec3d(1, 0, 0), 90))
        xf.SetTranslateOnly(centre + Gf.Vec3d(0, -dist, 0))
    gcam.transform = xf
    fr = gcam.frustum
    assert close(cam["eye"], list(fr.GetPosition())), (cam["eye"], fr.GetPosition())
    assert close(cam["forward"], list(fr.ComputeViewDirection()))
    assert close(cam["up"], list(fr.ComputeUpVector()))
    assert cam["fov_deg"][0] == pytest.approx(gcam.GetFieldOfView(Gf.Camera.FOVHorizontal), rel=1e-5)
    assert cam["focal_length"] == pytest.approx(gcam.focalLength)
    # the whole stage is in view: every bounds corner projects inside
    lo, hi = bbox.ComputeAlignedRange().GetMin(), bbox.ComputeAlignedRange().GetMax()
    for k in range(8):
        c = [hi[i] if k >> i & 1 else lo[i] for i in range(3)]
        v = [c[i] - cam["eye"][i] for i in range(3)]
        z = dot(v, cam["forward"])
        assert z > cam["clipping_range"][0]
        assert abs(dot(v, cam["right"]) / z) <= cam["tan_half_fov"][0] * 1.0001
    _, st = render(fragtex_bin, p, tmp_path, 48, 36)
    assert st["effects"]["default_camera"]


def test_camera_option_picks_one_of_several(fragtex_bin, tmp_path):
    p = tmp_path / "cams.usda"
    stage = Usd.Stage.CreateNew(str(p))
    UsdGeom.Sphere.Define(stage, "/Ball")
    for name, z, ry in [("CamA", 8.0, 0.0), ("CamB", 12.0, 20.0)]:
        cam = UsdGeom.Camera.Define(stage, "/" + name)
        cam.AddRotateYOp().Set(ry)
        cam.AddTranslateOp().Set(Gf.Vec3d(0, 0, z))
    stage.GetRootLayer().Save()
    got = inspect(fragtex_bin, p)
    assert [c["path"] for c in got["cameras"]] == ["/CamA", "/CamB"]
    assert got["camera"]["path"] == "/CamA" and not got["camera"]["default"]
    assert any("--camera" in w for w in got["warnings"]), got["warnings"]
    got = inspect(fragtex_bin, p, "--camera", "/CamB")
    fr = UsdGeom.Camera(stage.GetPrimAtPath("/CamB")).GetCamera(Usd.TimeCode.Default()).frustum
    assert got["camera"]["path"] == "/CamB"
    assert close(got["camera"]["eye"], list(fr.GetPosition()))
    assert close(got["camera"]["forward"], list(fr.ComputeViewDirection()))
    r = subprocess.run(
        [str(fragtex_bin), "render", str(p), "-o", str(tmp_path / "x.png"), "--camera", "/Nope"],
        capture_output=True,
        text=True,
    )
    assert r.returncode != 0 and "/CamA" in r.stderr and "/CamB" in r.stderr, r.stderr


# ---- cutouts ----


def test_cutout_coverage_is_the_exact_thresholded_mask_integral(fragtex_bin, tmp_path):
    """A white card with a checker alpha (0.25 / 0.75), opacityThreshold 0.5,
    turned 20 degrees on a red ground, seen by an orthographic camera: each
    pixel's green is its covered share, which must be the exact area of the
    pixel's footprint over the opaque (0.75) texels, not the mean alpha."""
    n = 8
    write_png(
        tmp_path / "alpha.png", n, n,
        [[v for x in range(n) for v in (255, 255, 255, 191 if (x + y) % 2 == 0 else 64)] for y in range(n)],
        channels=4,
    )
    p = tmp_path / "cutout.usda"
    stage = Usd.Stage.CreateNew(str(p))
    ground = UsdGeom.Plane.Define(stage, "/Ground")
    ground.CreateWidthAttr(20.0)
    ground.CreateLengthAttr(20.0)
    ground.AddTranslateOp().Set(Gf.Vec3d(0, 0, -1))
    red, rs = surface(stage, "/Looks/Red")
    rs.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(1, 0, 0))
    bind(ground.GetPrim(), red)
    card = quad(stage, "/Card", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [(0, 0), (1, 0), (1, 1), (0, 1)])
    theta = 20.0
    card.AddTranslateOp().Set(Gf.Vec3d(-0.3, -0.6, 0))
    card.AddRotateZOp().Set(theta)
    leaf, ls = surface(stage, "/Looks/Leaf")
    tex = uv_texture(stage, "/Looks/Leaf/T", "alpha.png", wrap="clamp")
    ls.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    ls.CreateInput("opacity", Sdf.ValueTypeNames.Float).ConnectToSource(
        tex.CreateOutput("a", Sdf.ValueTypeNames.Float)
    )
    ls.CreateInput("opacityThreshold", Sdf.ValueTypeNames.Float).Set(0.5)
    bind(card.GetPrim(), leaf)
    ortho_camera(stage, "/Cam", 5.0, 0.8)
    stage.GetRootLayer().Save()

    got = inspect(fragtex_bin, p)
    mat = next(q for q in got["prims"] if q["path"] == "/Card")["material"]
    assert mat["cutout"] and mat["opacity"]["channel"] == "a"
    w = h = 48
    img, st = render(fragtex_bin, p, tmp_path, w, h, "--delta", "0.01")
    assert st["effects"]["cutouts"] and not st["effects"]["transparency"]
    assert st["rays"]["continuation"] > 0, "the uncovered share looks through to the ground"
    cam = got["camera"]
    c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))

    def st_of(x, y):
        q = ortho_point(cam, x, y, w, h)
        dx, dy = q[0] + 0.3, q[1] + 0.6
        return (c * dx + s * dy, -s * dx + c * dy)

    opaque = [(i, j) for i in range(n) for j in range(n) if (i + j) % 2 == 0]
    checked = discriminating = 0
    for y in range(h):
        for x in range(w):
            corners = [st_of(x, y), st_of(x + 1, y), st_of(x + 1, y + 1), st_of(x, y + 1)]
            if not all(0.0 <= u <= 1.0 and 0.0 <= v <= 1.0 for u, v in corners):
                continue  # the card's own silhouette: subdivided, not exact
            # texture plane (t down): row j covers t_down in [j/n, (j+1)/n]
            poly = [(u, 1.0 - v) for u, v in corners]
            covered = sum(area(clip(poly, i / n, j / n, (i + 1) / n, (j + 1) / n)) for i, j in opaque)
            want = covered / area(poly)
            mean_alpha = 0.25 + 0.5 * want
            got_g = img[y][x][1]
            assert abs(img[y][x][0] - 1.0) < 2e-3, (x, y, img[y][x])
            assert abs(got_g - want) < 2e-3, (x, y, got_g, want)
            checked += 1
            discriminating += abs(mean_alpha - want) > 0.1
    assert checked > 300, checked
    assert discriminating > checked // 4, "the checker must tell mask from mean alpha"


# ---- dome ----


def sky_texture(path, w, h):
    """A lat-long map whose columns next to the seam differ sharply: the
    last column bright, the first dim, the middle a ramp in latitude."""
    rows = []
    for j in range(h):
        row = []
        for i in range(w):
            if i == w - 1:
                c = (255, 230, 40)
            elif i == 0:
                c = (30, 60, 200)
            else:
                c = (int(200 * i / w), int(255 * j / h), 90)
            row.extend(c)
        rows.append(row)
    write_png(path, w, h, rows)
    return [[tuple(srgb_to_linear(v / 255.0) for v in rows[j][3 * i : 3 * i + 3]) for i in range(w)] for j in range(h)]


def lat_long(d):
    d = unit(d)
    lat = math.asin(max(-1.0, min(1.0, d[1])))
    lon = math.atan2(d[0], d[2])
    return (0.5 - lon / (2 * math.pi), 0.5 - lat / math.pi)


def spherical_triangle(a, b, c):
    det = abs(dot(a, cross(b, c)))
    return 2.0 * math.atan2(det, 1.0 + dot(a, b) + dot(b, c) + dot(c, a))


def footprint(dirs):
    """The stated footprint of four corner directions on the lat-long map
    (fragtex_render::environment): unwrap across the seam; a pole inside
    becomes the polar cap of the quad's solid angle; a corner on a pole
    takes the mean longitude of its neighbours."""
    d = [unit(x) for x in dirs]
    uv = [list(lat_long(x)) for x in d]
    pole = [math.hypot(x[0], x[2]) <= 1e-12 for x in d]
    r = pole.index(False)
    wind = 0.0
    if not any(pole):
        for k in range(4):
            s = uv[(k + 1) % 4][0] - uv[k][0]
            wind += s - round(s)
    if abs(wind) > 0.5:
        omega = spherical_triangle(d[0], d[1], d[2]) + spherical_triangle(d[0], d[2], d[3])
        vc = math.acos(1.0 - omega / (2 * math.pi)) / math.pi
        a = uv[r][0] - 0.5
        if sum(x[1] for x in d) > 0:
            return [(a, 0.0), (a + 1.0, 0.0), (a + 1.0, vc), (a, vc)], True
        return [(a, 1.0 - vc), (a + 1.0, 1.0 - vc), (a + 1.0, 1.0), (a, 1.0)], True
    for k in range(4):
        if not pole[k]:
            uv[k][0] -= round(uv[k][0] - uv[r][0])
    for k in range(4):
        if pole[k]:
            a, b = (k + 3) % 4, (k + 1) % 4
            uv[k][0] = (uv[a][0] + uv[b][0]) / 2 if not (pole[a] or pole[b]) else uv[b if pole[a] else a][0]
    return [tuple(p) for p in uv], False


@pytest.mark.parametrize("view", ["seam", "up", "up-even"])
def test_dome_background_is_the_map_over_each_pixels_direction_quad(fragtex_bin, tmp_path, view):
    tw, th = 32, 16
    texels = sky_texture(tmp_path / "sky.png", tw, th)
    p = tmp_path / "dome.usda"
    stage = Usd.Stage.CreateNew(str(p))
    dome = UsdLux.DomeLight.Define(stage, "/Sky")
    dome.CreateTextureFileAttr("sky.png")
    dome.CreateIntensityAttr(1.0)
    cam = UsdGeom.Camera.Define(stage, "/Cam")
    cam.CreateFocalLengthAttr(35.0)
    cam.CreateHorizontalApertureAttr(24.0)
    cam.CreateVerticalApertureAttr(24.0)
    if view != "seam":
        # straight up: the +Y pole in the middle of the image
        cam.AddRotateXOp().Set(90.0)
    stage.GetRootLayer().Save()
    w = h = 32 if view == "up-even" else 33
    img, st = render(fragtex_bin, p, tmp_path, w, h, "--delta", "0.01")
    assert st["effects"]["dome"] and st["effects"]["dome_texture"]
    assert st["rays"]["shadow"] == 0 and st["rays"]["ambient"] == 0, "nothing to shade"
    camj = inspect(fragtex_bin, p)["camera"]
    assert dot(camj["forward"], [0, 1, 0] if view != "seam" else [0, 0, -1]) > 0.999999

    def texel(i, j):
        return texels[j][i]

    seen = {"seam": 0, "pole": 0}
    worst = 0.0
    for y in range(h):
        for x in range(w):
            dirs = [corner_dirs(camj, a, b, w, h) for a, b in [(x, y), (x + 1, y), (x + 1, y + 1), (x, y + 1)]]
            poly, cap = footprint(dirs)
            want = integrate(poly, texel, tw, th)
            got = img[y][x]
            err = max(abs(g - v) for g, v in zip(got, want, strict=True))
            worst = max(worst, err)
            assert err < 2e-3 * (1 + max(want)), (view, x, y, got, want, poly)
            us = [q[0] for q in poly]
            seen["seam"] += math.floor(min(us)) != math.floor(max(us))
            seen["pole"] += cap
    if view == "seam":
        assert seen["seam"] >= h, seen
    elif view == "up":
        assert seen["pole"] == 1, seen
    # "sensible": against screen-space supersampling of the same map
    ref, _ = render(fragtex_bin, p, tmp_path, w, h, "--filter", "supersample:16", name="ref")
    mid = h // 2
    for x in range(w):
        for k in range(3):
            assert abs(img[mid][x][k] - ref[mid][x][k]) < 0.12, (x, img[mid][x], ref[mid][x])


# ---- emission ----


def test_emission_is_added_unlit(fragtex_bin, tmp_path):
    write_png(tmp_path / "glow.png", 4, 4, [[(37 * (x + 4 * y)) % 256 for x in range(4) for _ in range(3)] for y in range(4)])
    p = tmp_path / "emit.usda"
    stage = Usd.Stage.CreateNew(str(p))
    const = quad(stage, "/Const", [(-2, -1, 0), (0, -1, 0), (0, 1, 0), (-2, 1, 0)], [(0, 0), (1, 0), (1, 1), (0, 1)])
    glow = quad(stage, "/Glow", [(0, -1, 0), (2, -1, 0), (2, 1, 0), (0, 1, 0)], [(0, 0), (1, 0), (1, 1), (0, 1)])
    m1, s1 = surface(stage, "/Looks/C")
    s1.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0, 0, 0))
    s1.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.2, 0.5, 0.8))
    bind(const.GetPrim(), m1)
    m2, s2 = surface(stage, "/Looks/G")
    s2.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0, 0, 0))
    t = uv_texture(stage, "/Looks/G/T", "glow.png")
    s2.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        t.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    bind(glow.GetPrim(), m2)
    # 8 x 4 pixels over the 4 x 2 units: each glow texel is one pixel
    cam = UsdGeom.Camera.Define(stage, "/Cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 0, 5))
    cam.CreateProjectionAttr(UsdGeom.Tokens.orthographic)
    cam.CreateHorizontalApertureAttr(40.0)
    cam.CreateVerticalApertureAttr(20.0)
    stage.GetRootLayer().Save()
    img, st = render(fragtex_bin, p, tmp_path, 8, 4)
    assert st["effects"]["emission"] and not st["effects"]["shading"]
    for y in range(4):
        for x in range(4):
            assert close(img[y][x], [0.2, 0.5, 0.8], 2e-3), (x, y, img[y][x])
            code = (37 * ((x) + 4 * y)) % 256
            assert abs(img[y][x + 4][0] - code / 255.0) < 2e-3, (x, y, img[y][x + 4], code)
    # lit: albedo * light + emission
    s1.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.4, 0.4, 0.4))
    sun = UsdLux.DistantLight.Define(stage, "/Sun")
    sun.CreateIntensityAttr(0.5)
    stage.GetRootLayer().Save()
    img, st = render(fragtex_bin, p, tmp_path, 8, 4, name="lit")
    assert st["effects"]["shading"] and st["effects"]["emission"]
    want = [0.4 * 0.5 + e for e in (0.2, 0.5, 0.8)]
    assert close(img[1][1], want, 2e-3), (img[1][1], want)


# ---- normal maps ----


def test_normal_mapped_plane_under_a_distant_light(fragtex_bin, tmp_path):
    """A plane whose st is turned 30 degrees in it, a normal map of two
    normals in a checker, a distant light: each pixel is I max(0, n.l), n
    the renormalised mean of the map's normals over the pixel's footprint
    (their exact area shares, by polygon clipping) in the frame (dP/ds,
    dP/dt, N) of the plane's st."""
    na = unit([0.5, 0.2, 1.0])
    nb = unit([-0.3, 0.6, 1.0])
    enc = [[round(255 * (0.5 + 0.5 * v)) for v in n] for n in (na, nb)]
    tn = 8
    write_png(tmp_path / "normal.png", tn, tn, [[v for x in range(tn) for v in enc[(x + y) % 2]] for y in range(tn)])
    p = tmp_path / "bumps.usda"
    stage = Usd.Stage.CreateNew(str(p))
    pts = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]
    a = math.radians(30.0)
    ca, sa = math.cos(a), math.sin(a)

    def st_at(x, y):
        return (0.5 + 0.5 * (ca * x + sa * y), 0.5 + 0.5 * (-sa * x + ca * y))

    st = [st_at(x, y) for x, y, _ in pts]
    card = quad(stage, "/Card", pts, st)
    mat, s = surface(stage, "/Looks/M")
    s.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(1, 1, 1))
    t = uv_texture(stage, "/Looks/M/N", "normal.png")
    t.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(2, 2, 2, 1))
    t.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(-1, -1, -1, 0))
    s.CreateInput("normal", Sdf.ValueTypeNames.Normal3f).ConnectToSource(
        t.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    bind(card.GetPrim(), mat)
    sun = UsdLux.DistantLight.Define(stage, "/Sun")
    sun.CreateIntensityAttr(0.8)
    sun.AddRotateXYZOp().Set(Gf.Vec3f(-35.0, 20.0, 0.0))
    ortho_camera(stage, "/Cam", 4.0, 1.0)
    stage.GetRootLayer().Save()
    got = inspect(fragtex_bin, p)
    light = got["lights"][0]["to_light"]
    assert "normal_map" in got["prims"][0]["material"]
    # the frame from the mesh: solve [e1 e2] = [dPds dPdt] [d1 d2]
    e1 = [pts[1][i] - pts[0][i] for i in range(3)]
    e2 = [pts[2][i] - pts[0][i] for i in range(3)]
    d1 = (st[1][0] - st[0][0], st[1][1] - st[0][1])
    d2 = (st[2][0] - st[0][0], st[2][1] - st[0][1])
    det = d1[0] * d2[1] - d2[0] * d1[1]
    dps = [(e1[i] * d2[1] - e2[i] * d1[1]) / det for i in range(3)]
    dpt = [(e2[i] * d1[0] - e1[i] * d2[0]) / det for i in range(3)]
    nrm = [0.0, 0.0, 1.0]
    tt = unit(dps)
    bb = unit([dpt[i] - dot(dpt, tt) * tt[i] for i in range(3)])
    dec = [[2.0 * c / 255.0 - 1.0 for c in e] for e in enc]
    w = h = 16
    img, stt = render(fragtex_bin, p, tmp_path, w, h)
    assert stt["effects"]["normal_maps"] and stt["effects"]["shading"]
    cam = got["camera"]
    checked = differ = 0
    for y in range(3, 13):
        for x in range(3, 13):
            corners = [ortho_point(cam, i, j, w, h) for i, j in [(x, y), (x + 1, y), (x + 1, y + 1), (x, y + 1)]]
            poly = [(u, 1.0 - v) for u, v in (st_at(q[0], q[1]) for q in corners)]
            fa = sum(
                area(clip(poly, i / tn, j / tn, (i + 1) / tn, (j + 1) / tn))
                for i in range(tn)
                for j in range(tn)
                if (i + j) % 2 == 0
            ) / area(poly)
            mean = unit([fa * dec[0][k] + (1 - fa) * dec[1][k] for k in range(3)])
            n = unit([mean[0] * tt[k] + mean[1] * bb[k] + mean[2] * nrm[k] for k in range(3)])
            want = 0.8 * max(0.0, dot(n, light))
            flat = 0.8 * max(0.0, dot(nrm, light))
            assert abs(img[y][x][0] - want) < 3e-3, (x, y, img[y][x], want, flat, fa)
            checked += 1
            differ += abs(want - flat) > 0.02
    assert checked == 100 and differ > 50, differ


# ---- instancing ----


def textured_material(stage, path, file):
    mat, s = surface(stage, path)
    t = uv_texture(stage, path + "/T", file)
    s.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        t.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    return mat


def checker_png(path):
    write_png(path, 8, 8, [[v for x in range(8) for v in ((230, 60, 20) if (x + y) % 2 else (20, 90, 220))] for y in range(8)])


def test_point_instancer_matches_pxr_and_its_flattened_copy(fragtex_bin, tmp_path):
    checker_png(tmp_path / "check.png")
    p = tmp_path / "pi.usda"
    stage = Usd.Stage.CreateNew(str(p))
    UsdGeom.SetStageUpAxis(stage, "Y")
    look = textured_material(stage, "/Looks/Check", "check.png")
    red, rs = surface(stage, "/Looks/Red")
    rs.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.9, 0.1, 0.1))
    pi = UsdGeom.PointInstancer.Define(stage, "/World/PI")
    pi.AddTranslateOp().Set(Gf.Vec3d(0.5, 0.0, -1.0))
    pi.AddRotateYOp().Set(15.0)
    box = UsdGeom.Cube.Define(stage, "/World/PI/Protos/Box")
    box.CreateSizeAttr(0.8)
    box.AddTranslateOp().Set(Gf.Vec3d(0.0, 0.4, 0.0))
    box.AddRotateXOp().Set(10.0)
    bind(box.GetPrim(), look)
    ball = UsdGeom.Sphere.Define(stage, "/World/PI/Protos/Ball")
    ball.CreateRadiusAttr(0.35)
    bind(ball.GetPrim(), red)
    pi.CreatePrototypesRel().SetTargets([box.GetPath(), ball.GetPath()])
    pi.CreateProtoIndicesAttr([0, 1, 0, 0, 1, 0])
    pi.CreatePositionsAttr([(-2.0, 0, 0), (-1.0, 0.2, 0.5), (0, 0, 0), (1.0, 0.1, -0.5), (2.0, 0, 0), (0.5, 1.2, 0.3)])
    pi.CreateOrientationsAttr(
        Vt.QuathArray([Gf.Quath(1, 0, 0, 0), Gf.Quath(0.9239, 0, 0.3827, 0), Gf.Quath(0.7071, 0.7071, 0, 0),
                       Gf.Quath(0.9659, 0, 0, 0.2588), Gf.Quath(1, 0, 0, 0), Gf.Quath(0.5, 0.5, 0.5, 0.5)])
    )
    pi.CreateScalesAttr([(1, 1, 1), (1, 1, 1), (1.5, 0.7, 1), (0.6, 0.6, 0.6), (1, 2, 1), (0.8, 0.8, 0.8)])
    pi.CreateIdsAttr(Vt.Int64Array([10, 11, 12, 13, 14, 15]))
    pi.CreateInvisibleIdsAttr(Vt.Int64Array([12]))
    cam = UsdGeom.Camera.Define(stage, "/Cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 1.0, 7.0))
    cam.AddRotateXOp().Set(-8.0)
    stage.GetRootLayer().Save()

    got = inspect(fragtex_bin, p)
    inst = got["instancing"]["instances"]
    t = Usd.TimeCode.EarliestTime()
    xforms = pi.ComputeInstanceTransformsAtTime(t, t)
    world = pi.ComputeLocalToWorldTransform(t)
    assert len(inst) == len(xforms) == 5, "invisibleIds masks id 12"
    for mine, xf in zip(inst, xforms, strict=True):
        m = xf * world
        for i in range(4):
            assert close(mine["world_transform"][i], list(m.GetRow(i)), 1e-6), (mine["path"], i, mine, m)
    assert {q["path"] for q in got["instancing"]["prototypes"]} == {"/World/PI/Protos/Box", "/World/PI/Protos/Ball"}
    # the prototypes under the instancer are not drawn on their own
    assert all(q.get("prototype") for q in got["prims"])

    # the same scene with each instance a copy, placed by pxr's transforms
    flat = tmp_path / "flat.usda"
    fs = Usd.Stage.CreateNew(str(flat))
    UsdGeom.SetStageUpAxis(fs, "Y")
    look2 = textured_material(fs, "/Looks/Check", "check.png")
    red2, rs2 = surface(fs, "/Looks/Red")
    rs2.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.9, 0.1, 0.1))
    indices = pi.GetProtoIndicesAttr().Get()
    visible = [i for i, k in enumerate(pi.GetIdsAttr().Get()) if k != 12]
    for n, (i, xf) in enumerate(zip(visible, xforms, strict=True)):
        x = UsdGeom.Xform.Define(fs, f"/Flat/I{n}")
        x.AddTransformOp().Set(xf * world)
        if indices[i] == 0:
            g = UsdGeom.Cube.Define(fs, f"/Flat/I{n}/Box")
            g.CreateSizeAttr(0.8)
            bind(g.GetPrim(), look2)
        else:
            g = UsdGeom.Sphere.Define(fs, f"/Flat/I{n}/Ball")
            g.CreateRadiusAttr(0.35)
            bind(g.GetPrim(), red2)
    c2 = UsdGeom.Camera.Define(fs, "/Cam")
    c2.AddTranslateOp().Set(Gf.Vec3d(0, 1.0, 7.0))
    c2.AddRotateXOp().Set(-8.0)
    fs.GetRootLayer().Save()
    a, sa = render(fragtex_bin, p, tmp_path, 64, 48, name="inst")
    b, sb = render(fragtex_bin, flat, tmp_path, 64, 48, name="flat")
    assert sa["effects"]["instances"] == 5 and sa["effects"]["prototypes"] == 2
    assert sa["triangles"] == 12 and sb["triangles"] == 36, "one copy of the box's triangles"
    off = [(x, y) for y in range(48) for x in range(64) if max(abs(u - v) for u, v in zip(a[y][x], b[y][x])) > 1e-3]
    covered = sum(1 for row in a for px in row if max(px) > 0.01)
    assert covered > 300, covered
    assert len(off) <= 3, off


def test_native_instances_share_a_prototype(fragtex_bin, tmp_path):
    checker_png(tmp_path / "check.png")
    p = tmp_path / "native.usda"
    stage = Usd.Stage.CreateNew(str(p))
    look = textured_material(stage, "/Looks/Check", "check.png")
    stage.CreateClassPrim("/_tree")
    trunk = UsdGeom.Cylinder.Define(stage, "/_tree/Trunk")
    trunk.CreateRadiusAttr(0.15)
    trunk.CreateHeightAttr(1.0)
    trunk.CreateAxisAttr("Y")
    crown = UsdGeom.Cube.Define(stage, "/_tree/Crown")
    crown.AddTranslateOp().Set(Gf.Vec3d(0, 0.9, 0))
    crown.CreateSizeAttr(0.8)
    bind(crown.GetPrim(), look)
    for k, (x, ry, s) in enumerate([(-2.0, 0.0, 1.0), (0.0, 40.0, 1.3), (2.0, -25.0, 0.8)]):
        t = UsdGeom.Xform.Define(stage, f"/World/Tree{k}")
        t.GetPrim().GetReferences().AddInternalReference("/_tree")
        t.GetPrim().SetInstanceable(True)
        t.AddTranslateOp().Set(Gf.Vec3d(x, 0, 0))
        t.AddRotateYOp().Set(ry)
        t.AddScaleOp().Set(Gf.Vec3f(s, s, s))
    cam = UsdGeom.Camera.Define(stage, "/Cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 0.8, 7.0))
    stage.GetRootLayer().Save()
    assert stage.GetPrimAtPath("/World/Tree1").IsInstance()
    got = inspect(fragtex_bin, p)
    inst = got["instancing"]["instances"]
    assert len(inst) == 3 and len(got["instancing"]["prototypes"]) == 1
    for k, mine in enumerate(inst):
        m = UsdGeom.Xformable(stage.GetPrimAtPath(f"/World/Tree{k}")).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
        assert mine["path"] == f"/World/Tree{k}"
        for i in range(4):
            assert close(mine["world_transform"][i], list(m.GetRow(i)), 1e-6)
    # the same stage with instancing off: each tree its own copy
    flat = tmp_path / "native_flat.usda"
    stage.Flatten().Export(str(flat))
    fstage = Usd.Stage.Open(str(flat))
    for k in range(3):
        fstage.GetPrimAtPath(f"/World/Tree{k}").SetInstanceable(False)
    fstage.GetRootLayer().Save()
    assert not fstage.GetPrimAtPath("/World/Tree1").IsInstance()
    a, sa = render(fragtex_bin, p, tmp_path, 64, 48, name="inst")
    b, sb = render(fragtex_bin, flat, tmp_path, 64, 48, name="flat")
    assert sa["effects"]["instances"] == 3 and sb["effects"]["instances"] == 0
    off = [(x, y) for y in range(48) for x in range(64) if max(abs(u - v) for u, v in zip(a[y][x], b[y][x])) > 1e-3]
    assert sum(1 for row in a for px in row if max(px) > 0.01) > 200
    assert len(off) <= 3, off
