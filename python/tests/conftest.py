"""Fixtures of the fragtex-farm tests: the fragtex binary (on PATH for the
workers), Dask LocalClusters, and helpers to compare images bit for bit."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENES = ROOT / "examples" / "scenes"


@pytest.fixture(scope="session")
def fragtex_bin() -> pathlib.Path:
    """The fragtex binary: $FRAGTEX_BIN (python/tests/run.sh sets it), else
    built here with cargo (test profile). Its folder is put first on PATH, so
    the LocalCluster workers, which inherit the environment, find it."""
    b = os.environ.get("FRAGTEX_BIN")
    if b:
        path = pathlib.Path(b).resolve()
    else:
        subprocess.run(["cargo", "build", "--profile", "test", "--bin", "fragtex"], cwd=ROOT, check=True)
        target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
        path = (target / "debug" / "fragtex").resolve()
    assert path.is_file(), f"{path}: no fragtex binary"
    os.environ["PATH"] = f"{path.parent}{os.pathsep}{os.environ.get('PATH', '')}"
    return path


@pytest.fixture(scope="module")
def client(fragtex_bin):
    """A LocalCluster of 2 single-slot worker processes, shared by a module."""
    from distributed import Client, LocalCluster

    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0",
    ) as cluster, Client(cluster) as c:
        yield c


@pytest.fixture(scope="session")
def horizon_packed(tmp_path_factory, fragtex_bin) -> pathlib.Path:
    """The horizon scene with its checker packed as .ftree (`fragtex pack`):
    the same pixels' kind, but a tile opens the texture in milliseconds
    instead of building its tree, which keeps the many-tile tests fast."""
    d = tmp_path_factory.mktemp("horizon_packed")
    (d / "textures").mkdir()
    subprocess.run(
        [str(fragtex_bin), "pack", "--raw", str(SCENES / "textures" / "checker.png"),
         "-o", str(d / "textures" / "checker.ftree")],
        check=True, capture_output=True,
    )
    scene = d / "horizon.usda"
    text = (SCENES / "horizon.usda").read_text()
    assert "@textures/checker.png@" in text
    scene.write_text(text.replace("@textures/checker.png@", "@textures/checker.ftree@"))
    return scene


def console(name: str) -> str:
    """A console script installed beside this Python (pip puts
    `fragtex-farm` and `dask` there), whatever PATH says."""
    p = pathlib.Path(sys.executable).with_name(name)
    return str(p) if p.exists() else name


def single_render(fragtex_bin, scene, out, *args) -> pathlib.Path:
    """One `fragtex render` of the whole frame: the reference."""
    subprocess.run(
        [str(fragtex_bin), "render", str(scene), "-o", str(out), "--quiet", *map(str, args)],
        check=True,
    )
    return pathlib.Path(out)


def pixels(path) -> np.ndarray:
    """Decoded pixels in the file's own type (OpenImageIO)."""
    from fragtex_farm.images import read_tile

    return read_tile(pathlib.Path(path)).pixels


def assert_bit_identical(a, b) -> None:
    """Same size, type and every pixel's bits (floats compared as integers,
    so -0 != 0 and NaN == NaN would show)."""
    pa, pb = pixels(a), pixels(b)
    assert pa.shape == pb.shape and pa.dtype == pb.dtype, (pa.shape, pa.dtype, pb.shape, pb.dtype)
    if pa.dtype.kind == "f":
        pa, pb = pa.view(f"u{pa.dtype.itemsize}"), pb.view(f"u{pb.dtype.itemsize}")
    diff = np.argwhere(pa != pb)
    assert diff.size == 0, f"{len(diff)} channel values differ, first at (y, x, c) {tuple(diff[0])}"


def logging_fragtex(tmp_path, fragtex_bin, delay=0.0) -> tuple[pathlib.Path, pathlib.Path]:
    """A stand-in for fragtex that appends `pid ppid x0 y0 x1 y1 time` to a log
    for every render, waits `delay` seconds, then becomes the real fragtex
    (exec: same process). Returns (script, log)."""
    log = tmp_path / "runs.log"
    script = tmp_path / "fragtex-logged"
    script.write_text(
        f"#!{sys.executable}\n"
        + textwrap.dedent(
            f"""
            import os, sys, time
            args = sys.argv[1:]
            if args[:1] == ["render"]:
                r = args[args.index("--region") + 1 : args.index("--region") + 5]
                t = args[args.index("--time") + 1] if "--time" in args else "-"
                with open({str(log)!r}, "a") as f:
                    f.write(f"{{os.getpid()}} {{os.getppid()}} {{' '.join(r)}} {{t}}\\n")
                time.sleep({delay!r})
            os.execv({str(fragtex_bin)!r}, [{str(fragtex_bin)!r}] + args)
            """
        )
    )
    script.chmod(0o755)
    return script, log


def runs(log: pathlib.Path) -> list[tuple[int, int, tuple[int, int, int, int], str]]:
    """The renders a logging fragtex saw: (pid, parent pid, region, time)."""
    if not log.exists():
        return []
    out = []
    for line in log.read_text().splitlines():
        p = line.split()
        out.append((int(p[0]), int(p[1]), tuple(map(int, p[2:6])), p[6]))
    return out
