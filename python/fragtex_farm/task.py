"""What a Dask worker runs for one tile: the ``fragtex`` binary on one
``--region`` (and one ``--time``), the tile and its ``--stats`` JSON written
to the shared output folder.

Standard library only, and sent to the workers by value (see
``farm.render``): a worker needs Dask and the ``fragtex`` binary, not this
package. Arguments and results are plain dicts for the same reason.

A tile appears atomically: fragtex writes temporary files next to the tile,
then the stats JSON and, last, the image are renamed into place. A task
killed half-way leaves at most a temporary file (removed by the next
attempt), never a tile that looks finished.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path


class TileFailed(RuntimeError):
    """fragtex failed on a tile (Dask retries it, then reports it)."""


def _die_with_parent_hook():
    """A ``preexec_fn`` (run in the child between fork and exec) asking Linux
    to SIGKILL fragtex when the worker thread that started it dies, so a
    killed worker leaves no fragtex running (prctl PR_SET_PDEATHSIG; the
    setting survives exec). ``None`` where prctl is not available. The
    function is looked up here, in the parent, so the child only calls it."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    pr_set_pdeathsig, sigkill = 1, 9

    def hook() -> None:
        prctl(pr_set_pdeathsig, sigkill, 0, 0, 0)

    return hook


def _threads_for_this_task() -> int:
    """fragtex threads when the job does not say: this machine's cores
    shared among the worker's task slots (one fragtex per slot)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    slots = 1
    try:
        from distributed import get_worker

        slots = max(1, get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        pass
    return max(1, cores // slots)


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes (hex): how a later run recognises a tile
    that is whole without decoding it."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def tile_paths(spec: dict) -> tuple[Path, Path]:
    """The tile image and its stats JSON in the output folder."""
    image = Path(spec["out_dir"]) / spec["name"]
    return image, image.with_name(image.name + ".json")


def render_tile(spec: dict) -> dict:
    """Render one tile. ``spec`` (built by ``farm.Job.task_spec``): ``fragtex``
    (path or name on the worker's PATH), ``scene``, ``out_dir``, ``name``,
    ``region`` [x0, y0, x1, y1], ``time`` (or None), ``width``, ``height``,
    ``args`` (further render options), ``threads`` (or None), ``key`` (the
    job fingerprint, stored in the stats). Returns what ran, for the report.
    Raises ``TileFailed`` with fragtex's message when it fails."""
    t0 = time.time()
    image, stats = tile_paths(spec)
    image.parent.mkdir(parents=True, exist_ok=True)
    # leftovers of an attempt that was killed
    for old in image.parent.glob(f".{image.name}.*"):
        try:
            old.unlink()
        except FileNotFoundError:
            pass
    tag = uuid.uuid4().hex[:12]
    tmp_image = image.with_name(f".{image.name}.{tag}{image.suffix}")
    tmp_stats = image.with_name(f".{image.name}.{tag}.json")
    x0, y0, x1, y1 = spec["region"]
    cmd = [
        spec["fragtex"],
        "render",
        spec["scene"],
        "-o",
        str(tmp_image),
        "--width",
        str(spec["width"]),
        "--height",
        str(spec["height"]),
        "--region",
        str(x0),
        str(y0),
        str(x1),
        str(y1),
        "--stats",
        str(tmp_stats),
        "--quiet",
    ]
    if spec["time"] is not None:
        cmd += ["--time", repr(float(spec["time"]))]
    args = list(spec["args"])
    if not any(a == "--threads" or a.startswith("--threads=") for a in args):
        threads = spec.get("threads") or _threads_for_this_task()
        cmd += ["--threads", str(threads)]
    cmd += args
    try:
        try:
            p = subprocess.run(
                cmd,
                stdin=subprocess.DEVNULL,
                capture_output=True,
                text=True,
                preexec_fn=_die_with_parent_hook(),
            )
        except OSError as e:
            raise TileFailed(f"{spec['name']}: cannot run {spec['fragtex']!r}: {e}") from None
        if p.returncode != 0:
            msg = (p.stderr or p.stdout).strip().splitlines()[-5:]
            raise TileFailed(
                f"{spec['name']}: fragtex exited with {p.returncode}: " + " | ".join(msg)
            )
        st = json.loads(tmp_stats.read_text())
        st["farm"] = {
            "key": spec["key"],
            "name": spec["name"],
            "bytes": tmp_image.stat().st_size,
            "sha256": file_digest(tmp_image),
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "wall_s": time.time() - t0,
            "command": cmd,
        }
        tmp_stats.write_text(json.dumps(st, indent=1))
        os.replace(tmp_stats, stats)
        # the image last: its presence means the tile is finished
        os.replace(tmp_image, image)
    finally:
        for f in (tmp_image, tmp_stats):
            try:
                f.unlink()
            except FileNotFoundError:
                pass
    return {
        "name": spec["name"],
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "wall_s": time.time() - t0,
    }
