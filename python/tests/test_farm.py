"""fragtex-farm on Dask LocalClusters: the assembled image equals a single
`fragtex render` bit for bit; a killed worker's tile is rendered again; a
rerun renders only the missing tiles; frames at time codes follow the
scene's samples; the command line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from conftest import SCENES, assert_bit_identical, console, logging_fragtex, pixels, runs, single_render
from fragtex_farm import FarmError, render
from fragtex_farm.tiles import grid

HORIZON = SCENES / "horizon.usda"
SMALL = ["--width", "128", "--height", "96"]


def test_horizon_4x4_tiles_on_2_workers_equal_the_single_render(tmp_path, fragtex_bin, client):
    """The benchmark scene at its own 512 x 384, EXR (linear floats)."""
    ref = single_render(fragtex_bin, HORIZON, tmp_path / "ref.exr", "--stats", tmp_path / "single.json")
    single = json.loads((tmp_path / "single.json").read_text())
    out = tmp_path / "farm.exr"
    rep = render(HORIZON, out, tiles=(4, 4), client=client, progress=False,
                 stats=tmp_path / "stats.json", log=lambda m: None)
    assert (rep.width, rep.height, rep.tiles_per_frame) == (512, 384, 16)
    assert len(rep.rendered) == 16 and not rep.skipped and not rep.failed
    # both workers took tiles
    assert len({r["pid"] for r in rep.rendered}) == 2
    assert_bit_identical(out, ref)
    # merged stats: counts add up to the single render's, borders counted per tile
    st = json.loads((tmp_path / "stats.json").read_text())
    f = st["frames"][0]
    assert f["pixels"] == 512 * 384 == single["pixels"]
    assert f["lookups"] == single["lookups"] and f["fragments"] == single["fragments"]
    assert f["pixels_subdivided"] == single["pixels_subdivided"]
    assert f["rays"]["subdivision"] == single["rays"]["subdivision"]
    assert f["rays"]["corner"] == sum((r.width + 1) * (r.height + 1) for r in grid(512, 384, tiles=(4, 4)))
    assert f["effects"] == single["effects"] and len(f["tiles"]) == 16
    assert st["farm"]["tiles_rendered"] == 16 and st["farm"]["workers"] == 2
    # each fragtex got this machine's cores shared by its worker's one task slot
    assert f["threads_per_tile"] == [len(os.sched_getaffinity(0))]


@pytest.mark.parametrize(
    "scene,ext,extra",
    [
        ("horizon.usda", "png", []),  # 8-bit sRGB codes
        ("horizon.usda", "png", ["--png-bits", "16"]),
        ("horizon.usda", "exr", ["--filter", "supersample:2"]),  # per-pixel jitter seeds
        ("horizon.usda", "exr", ["--filter", "mip"]),
        ("horizon.usda", "exr", ["--filter", "ewa"]),
        ("horizon.usda", "exr", ["--filter", "bilinear"]),
        ("horizon.usda", "exr", ["--filter", "point"]),
        ("horizon.usda", "exr", ["--filter", "supersample-bilinear:2"]),
        ("lit.usda", "exr", []),  # shading and shadow rays
        ("objects.usda", "png", []),  # silhouettes: subdivided pixels on tile borders
    ],
)
def test_uneven_tiles_equal_the_single_render(tmp_path, fragtex_bin, client, scene, ext, extra):
    ref = single_render(fragtex_bin, SCENES / scene, tmp_path / f"ref.{ext}", *SMALL, *extra)
    out = tmp_path / f"farm.{ext}"
    # 3 x 2 tiles: columns of 42, 43 and 43 pixels
    rep = render(SCENES / scene, out, tiles=(3, 2), width=128, height=96, args=extra,
                 client=client, progress=False, log=lambda m: None)
    assert len(rep.rendered) == 6
    assert_bit_identical(out, ref)


def _killer(log, stop):
    """Wait for the first logged render, SIGKILL the worker process running
    it; returns what it killed via the dict."""
    killed = {}

    def run():
        while not stop.is_set():
            r = runs(log)
            if r:
                pid, worker, region, _ = r[0]
                os.kill(worker, signal.SIGKILL)
                killed.update(pid=pid, worker=worker, region=region)
                return
            time.sleep(0.02)

    th = threading.Thread(target=run, daemon=True)
    th.start()
    return th, killed


def _gone(pid: int, timeout: float = 10.0) -> bool:
    """True once `pid` has exited (a zombie waiting for its reaper counts)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X"):
                    return True
        except (FileNotFoundError, ProcessLookupError):
            return True
        time.sleep(0.05)
    return False


def test_a_worker_killed_during_a_tile_and_the_image_is_still_right(tmp_path, fragtex_bin, horizon_packed):
    from distributed import Client, LocalCluster

    ref = single_render(fragtex_bin, horizon_packed, tmp_path / "ref.exr", *SMALL)
    # each render waits 1 s before it starts: the kill lands mid-task
    fake, log = logging_fragtex(tmp_path, fragtex_bin, delay=1.0)
    stop = threading.Event()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=":0") as cluster, Client(cluster) as c:
        worker_pids = set(c.run(os.getpid).values())
        th, killed = _killer(log, stop)
        try:
            rep = render(horizon_packed, tmp_path / "farm.exr", tiles=(2, 2), width=128, height=96,
                         fragtex=fake, client=c, progress=False, log=lambda m: None)
        finally:
            stop.set()
            th.join()
    assert killed, "no render was seen to kill"
    assert killed["worker"] in worker_pids, "the killed process was a Dask worker"
    # the killed attempt's fragtex did not outlive its worker
    assert _gone(killed["pid"]), f"fragtex {killed['pid']} still running after its worker was killed"
    # the tile it was rendering ran again, on another process, and finished
    attempts = [r for r in runs(log) if r[2] == killed["region"]]
    assert len(attempts) == 2 and attempts[1][1] != killed["worker"], attempts
    assert len(rep.rendered) == 4 and not rep.failed
    x0, y0, x1, y1 = killed["region"]
    assert f"still_x{x0}-{x1}_y{y0}-{y1}.exr" in {r["name"] for r in rep.rendered}
    assert killed["worker"] not in {r["pid"] for r in rep.rendered}
    assert_bit_identical(tmp_path / "farm.exr", ref)
    # no temporary file of the killed attempt is left
    assert not [p for p in rep.out_dir.iterdir() if p.name.startswith(".")]


def test_a_rerun_renders_only_the_missing_and_broken_tiles(tmp_path, fragtex_bin, client, horizon_packed):
    ref = single_render(fragtex_bin, horizon_packed, tmp_path / "ref.png", *SMALL)
    fake, log = logging_fragtex(tmp_path, fragtex_bin)
    out = tmp_path / "farm.png"
    kw = dict(tiles=(4, 4), width=128, height=96, fragtex=fake, client=client,
              progress=False, log=lambda m: None)
    first = render(horizon_packed, out, **kw)
    assert len(first.rendered) == 16 and len(runs(log)) == 16
    tiles = sorted(first.out_dir.glob("still_*.png"))
    assert len(tiles) == 16
    # one tile removed, one cut short (as by a full disk): both must go again
    gone, broken = tiles[5], tiles[10]
    gone.unlink()
    broken.write_bytes(broken.read_bytes()[:100])
    out.unlink()
    log.unlink()
    second = render(horizon_packed, out, **kw)
    assert sorted(r["name"] for r in second.rendered) == sorted([gone.name, broken.name])
    assert second.assembled == [out]
    assert len(second.skipped) == 14
    ran = sorted(f"still_x{r[0]}-{r[2]}_y{r[1]}-{r[3]}.png" for _, _, r, _ in runs(log))
    assert ran == sorted([gone.name, broken.name]), "fragtex ran for exactly those two tiles"
    assert_bit_identical(out, ref)
    # everything there: nothing runs, the image is assembled again
    log.unlink()
    out.unlink()
    third = render(horizon_packed, out, **kw)
    assert not third.rendered and len(third.skipped) == 16 and runs(log) == []
    assert third.assembled == [out]
    assert_bit_identical(out, ref)
    # and with the image there and newer than its tiles, not even that
    assert render(horizon_packed, out, **kw).assembled == []
    # other render options: other pixels, so every tile again
    fourth = render(horizon_packed, out, args=["--delta", "0.1"], **kw)
    assert len(fourth.rendered) == 16 and not fourth.skipped


def _moving_camera_scene(tmp_path, base):
    """The horizon scene with the camera moving +0.5 world units along z per
    time code from 1 to 3 (time samples, authored with Pixar's pxr): half a
    checker period (1 unit = 2 squares of the 1024^2 checker) per frame."""
    from pxr import Gf, Usd, UsdGeom

    stage = Usd.Stage.Open(str(base))
    cam = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Camera"))
    ops = cam.GetOrderedXformOps()
    move = cam.AddTranslateOp(opSuffix="move")
    move.Set(Gf.Vec3d(0, 0, 0), 1.0)
    move.Set(Gf.Vec3d(0, 0, 1), 3.0)
    # outermost: the camera's placement, then moved in world space
    cam.SetXformOpOrder([move] + ops)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(3)
    (tmp_path / "textures").symlink_to(base.parent / "textures")
    scene = tmp_path / "moving.usda"
    stage.GetRootLayer().Export(str(scene))
    return scene


def test_three_frames_follow_the_time_samples(tmp_path, fragtex_bin, client, horizon_packed):
    scene = _moving_camera_scene(tmp_path, horizon_packed)
    for t, z in ((1, 0.0), (2, 0.5), (3, 1.0)):
        info = json.loads(subprocess.run(
            [str(fragtex_bin), "inspect", "--json", "--time", str(t), str(scene)],
            check=True, capture_output=True, text=True).stdout)
        assert info["camera"]["eye"] == pytest.approx([0, 1, z], abs=1e-12), t
    fake, log = logging_fragtex(tmp_path, fragtex_bin)
    rep = render(scene, tmp_path / "shot.exr", tiles=(2, 2), frames=[1.0, 2.0, 3.0],
                 width=128, height=96, fragtex=fake, client=client, progress=False,
                 stats=tmp_path / "stats.json", log=lambda m: None)
    assert rep.outputs == [tmp_path / f"shot.000{i}.exr" for i in (1, 2, 3)]
    assert len(rep.rendered) == 12
    assert sorted({r[3] for r in runs(log)}) == ["1.0", "2.0", "3.0"]
    for t, out in zip((1, 2, 3), rep.outputs):
        ref = single_render(fragtex_bin, scene, tmp_path / f"ref{t}.exr", *SMALL, "--time", t)
        assert_bit_identical(out, ref)
    f1, f2, f3 = (pixels(p) for p in rep.outputs)
    covered = (f1[..., 3] == 1) & (f2[..., 3] == 1) & (f3[..., 3] == 1)
    assert covered.sum() > 128 * 40
    g1, g2, g3 = (f[..., 0][covered].astype(np.float64) for f in (f1, f2, f3))
    # half a period later the checker is inverted, a whole period later back
    assert np.abs(g2 - g1).mean() > 0.3
    assert np.abs(g2 - (1 - g1)).mean() < 0.01
    assert np.abs(g3 - g1).mean() < 0.01
    st = json.loads((tmp_path / "stats.json").read_text())
    assert [f["time_code"] for f in st["frames"]] == [1.0, 2.0, 3.0]


def test_the_task_needs_only_dask_on_the_worker(tmp_path):
    """render_tile travels by value: it unpickles in a Python where
    fragtex_farm cannot be imported (a worker with dask and fragtex only)."""
    import cloudpickle

    from fragtex_farm import task

    cloudpickle.register_pickle_by_value(task)
    blob = tmp_path / "f.pkl"
    blob.write_bytes(cloudpickle.dumps(task.render_tile))
    code = (
        "import sys, pickle; sys.modules['fragtex_farm'] = None;"
        f"f = pickle.loads(open({str(blob)!r}, 'rb').read());"
        "print(f.__name__, f.__module__)"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split()[0] == "render_tile"


def test_errors_are_clear_and_failed_tiles_are_reported(tmp_path, fragtex_bin, client):
    with pytest.raises(FarmError, match="sets --region itself"):
        render(HORIZON, tmp_path / "a.exr", args=["--region", "0", "0", "1", "1"], client=client)
    with pytest.raises(FarmError, match="no such scene"):
        render(tmp_path / "missing.usda", tmp_path / "a.exr", client=client)
    with pytest.raises(FarmError, match=".exr or .png"):
        render(HORIZON, tmp_path / "a.tif", client=client)
    with pytest.raises(FarmError, match="cannot reach the Dask scheduler"):
        # a port nothing listens on (bound here, never listened)
        import socket

        import dask

        with socket.socket() as sock, dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
            sock.bind(("127.0.0.1", 0))
            port = sock.getsockname()[1]
            render(HORIZON, tmp_path / "a.exr", width=16, height=12,
                   scheduler=f"tcp://127.0.0.1:{port}", progress=False, log=lambda m: None)
    with pytest.raises(FarmError, match="not an executable"):
        render(HORIZON, tmp_path / "a.exr", fragtex=tmp_path / "nope", client=client)
    # every tile fails in fragtex (a bad option): reported per tile, no image
    with pytest.raises(FarmError, match=r"(?s)4 tile\(s\) failed.*delta must be > 0") as e:
        render(HORIZON, tmp_path / "a.exr", tiles=(2, 2), width=64, height=48, retries=1,
               args=["--delta", "0"], client=client, progress=False, log=lambda m: None)
    assert "still_x0-32_y0-24.exr" in str(e.value)
    assert not (tmp_path / "a.exr").exists()


def test_command_line(tmp_path, fragtex_bin, horizon_packed):
    """`fragtex-farm render` on its own LocalCluster, options passed through."""
    ref = single_render(fragtex_bin, horizon_packed, tmp_path / "ref.png", *SMALL, "--filter", "mip")
    out = tmp_path / "cli.png"
    p = subprocess.run(
        [console("fragtex-farm"), "render", str(horizon_packed), "-o", str(out), "--tile-size", "48x40",
         "--workers", "2", "--width", "128", "--height", "96", "--stats", str(tmp_path / "s.json"),
         "--", "--filter", "mip"],
        capture_output=True, text=True, timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert "9 tiles of 1 frame(s) (9 rendered, 0 kept" in p.stderr and "on 2 worker(s)" in p.stderr
    assert_bit_identical(out, ref)
    assert json.loads((tmp_path / "s.json").read_text())["frames"][0]["filter"] == "mip"
    p = subprocess.run(
        [console("fragtex-farm"), "render", str(HORIZON), "-o", str(out), "--", "--stats", "x.json"],
        capture_output=True, text=True, timeout=300,
    )
    assert p.returncode == 1 and "the farm sets --stats itself" in p.stderr
    p = subprocess.run([console("fragtex-farm"), "render", str(HORIZON), "-o", str(out), "--tiles", "0x2"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "COLUMNSxROWS" in p.stderr


def test_command_line_against_a_running_scheduler_and_worker(tmp_path, fragtex_bin, horizon_packed):
    """The README's cluster recipe on this machine: `dask scheduler`, one
    `dask worker`, and `fragtex-farm render --scheduler ADDRESS`."""
    ref = single_render(fragtex_bin, horizon_packed, tmp_path / "ref.exr", *SMALL)
    sched_file = tmp_path / "scheduler.json"
    procs = []

    def start(*cmd):
        # own session: the process group is stopped whole at the end
        with open(tmp_path / f"dask-{cmd[1]}.log", "w") as err:
            procs.append(subprocess.Popen(
                list(cmd), cwd=tmp_path, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                stderr=err, start_new_session=True,
            ))

    try:
        start(console("dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
              "--dashboard-address", ":0", "--scheduler-file", str(sched_file))
        end = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < end:
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        start(console("dask"), "worker", "--scheduler-file", str(sched_file), "--nworkers", "1",
              "--nthreads", "1", "--host", "127.0.0.1", "--dashboard-address", ":0")
        out = tmp_path / "cluster.exr"
        p = subprocess.run(
            [console("fragtex-farm"), "render", str(horizon_packed), "-o", str(out), "--tiles", "2x2",
             "--scheduler", address, "--workers", "1", "--width", "128", "--height", "96",
             "--out-dir", str(tmp_path / "shared")],
            capture_output=True, text=True, timeout=300,
        )
        assert p.returncode == 0, p.stderr
        assert "4 rendered" in p.stderr and "on 1 worker(s)" in p.stderr
        assert len(list((tmp_path / "shared").glob("still_*.exr"))) == 4
        assert_bit_identical(out, ref)
    finally:
        for pr in procs:
            try:
                os.killpg(pr.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for pr in procs:
            try:
                pr.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(pr.pid, signal.SIGKILL)
                pr.wait()
