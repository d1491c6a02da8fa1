"""A farm run: cut frames into tiles, render each tile as a Dask task (the
``fragtex`` binary on one ``--region``, see ``task``), assemble the tiles.

Dask distributed is the engine: a ``LocalCluster`` on this machine, or any
running cluster joined by its scheduler address. Dask re-runs a task whose
worker died (up to ``distributed.scheduler.allowed-failures`` times) and
retries a task that raised (``retries``); tiles already in the output folder
from an earlier run of the same job are skipped (resume).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import shutil
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from . import task as task_module
from .images import assemble
from .stats import merge_frame
from .tiles import FarmError, Region, frame_output, grid, tile_name

#: Render options the farm sets itself for every tile (given to
#: ``render`` as its own arguments instead).
OWN_OPTIONS = ("-o", "--output", "--region", "--time", "--stats", "--width", "--height", "-q", "--quiet")


@dataclass
class Report:
    """What a run did. Tile names are file names in ``out_dir``."""

    outputs: list[Path]
    out_dir: Path
    width: int
    height: int
    tiles_per_frame: int
    #: Tiles rendered by this run, with the host and process that ran each.
    rendered: list[dict] = field(default_factory=list)
    #: Tiles found finished and valid from an earlier run.
    skipped: list[str] = field(default_factory=list)
    #: Tiles that failed after every retry: name -> error.
    failed: dict[str, str] = field(default_factory=dict)
    #: Frame images written by this run (a frame whose tiles were all kept
    #: and whose image is newer than all of them is left as it is).
    assembled: list[Path] = field(default_factory=list)
    wall_s: float = 0.0
    workers: int = 0
    #: Address of the scheduler the tiles ran on (None: nothing to render).
    scheduler: str | None = None
    #: The merged stats (also written to ``stats`` when given).
    stats: dict = field(default_factory=dict)


def _run(cmd: Sequence[str]) -> str:
    try:
        p = subprocess.run(list(cmd), capture_output=True, text=True, stdin=subprocess.DEVNULL)
    except OSError as e:
        raise FarmError(f"cannot run {cmd[0]!r}: {e}") from None
    if p.returncode != 0:
        raise FarmError(f"{' '.join(cmd)}: {(p.stderr or p.stdout).strip()}")
    return p.stdout


def find_fragtex(fragtex: str | os.PathLike | None) -> tuple[str, str]:
    """(path this process runs, name or path the workers run). Without
    ``fragtex`` the workers look ``fragtex`` up on their own PATH."""
    if fragtex is None:
        local = shutil.which("fragtex")
        if local is None:
            raise FarmError("fragtex is not on PATH: put it there or pass --fragtex PATH")
        return local, "fragtex"
    p = Path(fragtex)
    if p.parent == Path(".") and not p.exists():
        local = shutil.which(str(p))
        if local is None:
            raise FarmError(f"--fragtex {fragtex}: not found on PATH")
        return local, str(p)
    if not p.is_file() or not os.access(p, os.X_OK):
        raise FarmError(f"--fragtex {fragtex}: not an executable file")
    return str(p.resolve()), str(p.resolve())


def check_args(args: Sequence[str]) -> list[str]:
    """The pass-through render options, refusing those the farm sets."""
    for a in args:
        name = a.split("=", 1)[0]
        if name in OWN_OPTIONS:
            raise FarmError(
                f"{a}: the farm sets {name} itself for each tile "
                "(use fragtex-farm's own -o, --width, --height, --frames, --stats)"
            )
    return list(args)


def image_size(fragtex: str, scene: Path, t: float | None, width: int | None, height: int | None) -> tuple[int, int]:
    """The frame size a render with these options has, from ``fragtex inspect``."""
    cmd = [fragtex, "inspect", "--json", str(scene)]
    if t is not None:
        cmd += ["--time", repr(float(t))]
    if width is not None:
        cmd += ["--width", str(width)]
    if height is not None:
        cmd += ["--height", str(height)]
    try:
        w, h = json.loads(_run(cmd))["camera"]["resolution"]
    except (KeyError, ValueError, TypeError) as e:
        raise FarmError(f"{scene}: fragtex inspect gave no resolution ({e})") from None
    return int(w), int(h)


@dataclass
class Job:
    """Everything that decides the tiles' pixels, and where they go."""

    scene: Path
    output: Path
    out_dir: Path
    width: int
    height: int
    regions: list[Region]
    #: Time codes of the frames; ``[None]``: one frame at the scene's own time.
    times: list[float | None]
    args: list[str]
    fragtex: str
    threads: int | None
    key: str

    @property
    def ext(self) -> str:
        return self.output.suffix.lower().lstrip(".")

    def frame_output(self, t: float | None) -> Path:
        return self.output if t is None else frame_output(self.output, t)

    def spec(self, region: Region, t: float | None) -> dict:
        return {
            "fragtex": self.fragtex,
            "scene": str(self.scene),
            "out_dir": str(self.out_dir),
            "name": tile_name(region, t, self.ext),
            "region": region.as_list(),
            "time": t,
            "width": self.width,
            "height": self.height,
            "args": self.args,
            "threads": self.threads,
            "key": self.key,
        }


def job_key(scene: Path, fragtex_version: str, width: int, height: int, args: list[str], ext: str) -> str:
    """Fingerprint of what decides a tile's pixels besides its window and
    time: the scene path and root layer's bytes, the fragtex version, frame
    size, options and file type. A tile written under another key is
    rendered again."""
    h = hashlib.sha256()
    h.update(scene.read_bytes())
    h.update(
        json.dumps(
            [str(scene), fragtex_version.strip(), width, height, args, ext], sort_keys=True
        ).encode()
    )
    return h.hexdigest()[:32]


def tile_is_valid(spec: dict) -> bool:
    """A tile from an earlier run can be kept: image and stats present, the
    stats of this job, window and time, and the image file has the size and
    SHA-256 its task recorded (so a cut-short or damaged file is rendered
    again, without decoding every tile of a shot to find out)."""
    image, stats = task_module.tile_paths(spec)
    try:
        st = json.loads(stats.read_text())
        farm = st.get("farm") or {}
        return (
            farm.get("key") == spec["key"]
            and st.get("region") == spec["region"]
            and st.get("time_code") == spec["time"]
            and image.stat().st_size == farm.get("bytes")
            and task_module.file_digest(image) == farm.get("sha256")
        )
    except (OSError, ValueError, AttributeError):
        return False


def plan(
    scene: str | os.PathLike,
    output: str | os.PathLike,
    *,
    tiles: tuple[int, int] | None = None,
    tile_size: tuple[int, int] | None = None,
    frames: list[float] | None = None,
    fragtex: str | os.PathLike | None = None,
    out_dir: str | os.PathLike | None = None,
    width: int | None = None,
    height: int | None = None,
    args: Sequence[str] = (),
    threads: int | None = None,
) -> Job:
    """Check the inputs and lay out the job (runs ``fragtex`` here twice:
    ``--version`` and ``inspect``)."""
    scene = Path(scene).resolve()
    if not scene.is_file():
        raise FarmError(f"{scene}: no such scene file")
    output = Path(output).resolve()
    ext = output.suffix.lower()
    if ext not in (".exr", ".png"):
        raise FarmError(f"{output}: output must be .exr or .png")
    args = check_args(args)
    local, remote = find_fragtex(fragtex)
    version = _run([local, "--version"])
    times: list[float | None] = list(frames) if frames else [None]
    w, h = image_size(local, scene, times[0], width, height)
    regions = grid(w, h, tiles=tiles, tile_size=tile_size)
    out_dir = Path(out_dir).resolve() if out_dir else output.with_name(output.stem + ".tiles")
    return Job(
        scene=scene,
        output=output,
        out_dir=out_dir,
        width=w,
        height=h,
        regions=regions,
        times=times,
        args=args,
        fragtex=remote,
        threads=threads,
        key=job_key(scene, version, w, h, args, ext),
    )


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int | None, threads: int | None):
    """A Dask client: joined to ``scheduler``, else on a fresh LocalCluster
    of ``workers`` single-slot worker processes. Yields (client, threads per
    fragtex or None to let each worker decide)."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            # Dask's connect timeout (default 30 s; DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT)
            c = Client(scheduler)
        except (OSError, TimeoutError, ValueError) as e:
            raise FarmError(f"cannot reach the Dask scheduler {scheduler}: {e}") from None
        with c:
            if workers:
                try:
                    c.wait_for_workers(workers, timeout=600)
                except TimeoutError:
                    n = len(c.scheduler_info(n_workers=-1)["workers"])
                    raise FarmError(
                        f"{scheduler}: {n} of the {workers} workers asked for joined in 600 s"
                    ) from None
            yield c, threads
        return
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    n = workers or cores
    with LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0",
        # failures are reported with fragtex's own message at the end; the
        # engine's log (shutdown heartbeats, per-attempt tracebacks) is noise
        silence_logs=logging.CRITICAL,
    ) as cluster, Client(cluster) as c:
        yield c, threads or max(1, cores // n)


def render(
    scene: str | os.PathLike,
    output: str | os.PathLike,
    *,
    tiles: tuple[int, int] | None = None,
    tile_size: tuple[int, int] | None = None,
    frames: list[float] | None = None,
    scheduler: str | None = None,
    client=None,
    workers: int | None = None,
    fragtex: str | os.PathLike | None = None,
    out_dir: str | os.PathLike | None = None,
    width: int | None = None,
    height: int | None = None,
    args: Sequence[str] = (),
    threads: int | None = None,
    retries: int = 3,
    resume: bool = True,
    stats: str | os.PathLike | None = None,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
) -> Report:
    """Render ``scene`` to ``output`` (``.exr`` or ``.png``) tile by tile on
    Dask; with ``frames`` (time codes), one output per frame named by
    ``tiles.frame_output``. ``client`` (a ``distributed.Client``) is used as
    is; else ``scheduler`` is joined, else a LocalCluster of ``workers``
    processes is started for the run. ``args`` are further ``fragtex render``
    options (``--delta``, ``--filter``, ...). Raises ``FarmError`` on bad
    input or when tiles still fail after ``retries``; finished tiles stay
    in ``out_dir`` for the next run either way."""
    t0 = time.monotonic()
    say = log or (lambda m: print(m, file=sys.stderr))
    job = plan(
        scene,
        output,
        tiles=tiles,
        tile_size=tile_size,
        frames=frames,
        fragtex=fragtex,
        out_dir=out_dir,
        width=width,
        height=height,
        args=args,
        threads=threads,
    )
    job.out_dir.mkdir(parents=True, exist_ok=True)
    job.output.parent.mkdir(parents=True, exist_ok=True)
    (job.out_dir / "job.json").write_text(
        json.dumps(
            {
                "scene": str(job.scene),
                "width": job.width,
                "height": job.height,
                "tiles": [r.as_list() for r in job.regions],
                "times": job.times,
                "args": job.args,
                "key": job.key,
            },
            indent=1,
        )
    )
    report = Report(
        outputs=[job.frame_output(t) for t in job.times],
        out_dir=job.out_dir,
        width=job.width,
        height=job.height,
        tiles_per_frame=len(job.regions),
    )
    # (frame index, spec) of every tile; pending = not valid from before
    all_specs = [(i, job.spec(r, t)) for i, t in enumerate(job.times) for r in job.regions]
    pending = []
    for i, spec in all_specs:
        if resume and tile_is_valid(spec):
            report.skipped.append(spec["name"])
        else:
            pending.append((i, spec))
    left = {i: 0 for i in range(len(job.times))}
    for i, _ in pending:
        left[i] += 1
    frame_failed: set[int] = set()

    def tiles_of(i: int) -> list[Path]:
        return [task_module.tile_paths(s)[0] for j, s in all_specs if j == i]

    def finish_frame(i: int) -> None:
        out = job.frame_output(job.times[i])
        assemble(
            job.width,
            job.height,
            [(Region(*s["region"]), task_module.tile_paths(s)[0]) for j, s in all_specs if j == i],
            out,
        )
        report.assembled.append(out)

    def is_current(i: int) -> bool:
        out = job.frame_output(job.times[i])
        try:
            return out.stat().st_mtime_ns >= max(p.stat().st_mtime_ns for p in tiles_of(i))
        except OSError:
            return False

    for i, n in left.items():
        if n == 0 and not is_current(i):
            finish_frame(i)

    if pending:
        from tqdm import tqdm

        bar = tqdm(
            total=len(all_specs),
            initial=len(report.skipped),
            unit="tile",
            desc="fragtex-farm",
            disable=None if progress else True,
            file=sys.stderr,
        )
        ctx = contextlib.nullcontext((client, threads)) if client is not None else _client(scheduler, workers, threads)
        with bar, ctx as (c, task_threads):
            import cloudpickle
            from distributed import as_completed

            # workers need Dask and fragtex, not this package
            cloudpickle.register_pickle_by_value(task_module)
            report.workers = len(c.scheduler_info(n_workers=-1)["workers"])
            report.scheduler = c.scheduler.address
            run = uuid.uuid4().hex[:8]
            futures = {}
            for i, spec in pending:
                spec = dict(spec, threads=task_threads)
                f = c.submit(
                    task_module.render_tile,
                    spec,
                    key=f"fragtex-tile-{run}-{spec['name']}",
                    retries=retries,
                    pure=False,
                    priority=-i,
                )
                futures[f] = (i, spec["name"])
            try:
                for f in as_completed(list(futures)):
                    i, name = futures[f]
                    if f.status == "finished":
                        report.rendered.append(f.result())
                    else:
                        e = f.exception()
                        # TileFailed names the tile and says what fragtex said;
                        # others (KilledWorker, ...) need their type
                        msg = str(e) if type(e).__name__ == "TileFailed" else f"{type(e).__name__}: {e}"
                        report.failed[name] = msg.removeprefix(f"{name}: ")
                        frame_failed.add(i)
                    bar.update(1)
                    left[i] -= 1
                    if left[i] == 0 and i not in frame_failed:
                        finish_frame(i)
            except BaseException:
                c.cancel(list(futures))
                raise
    report.wall_s = time.monotonic() - t0
    report.stats = _merged_stats(job, report, all_specs, frame_failed)
    if stats:
        Path(stats).write_text(json.dumps(report.stats, indent=1))
    done = len(job.times) - len(frame_failed)
    say(
        f"fragtex-farm: {len(all_specs)} tiles of {len(job.times)} frame(s) "
        f"({len(report.rendered)} rendered, {len(report.skipped)} kept from an earlier run, "
        f"{len(report.failed)} failed) in {report.wall_s:.2f} s"
        + (f" on {report.workers} worker(s)" if pending else "")
        + (f" -> {report.outputs[0] if len(report.outputs) == 1 else job.output.parent}" if done else "")
    )
    if report.failed:
        lines = "\n".join(f"  {k}: {v}" for k, v in sorted(report.failed.items()))
        raise FarmError(
            f"{len(report.failed)} tile(s) failed after {retries} retries, "
            f"{done} of {len(job.times)} frame(s) written; rerun to render only the missing tiles:\n{lines}"
        )
    return report


def _merged_stats(job: Job, report: Report, all_specs, frame_failed: set[int]) -> dict:
    frames = []
    for i, t in enumerate(job.times):
        if i in frame_failed:
            frames.append({"time_code": t, "output": None, "failed": True})
            continue
        tile_stats = [
            json.loads(task_module.tile_paths(s)[1].read_text()) for j, s in all_specs if j == i
        ]
        m = merge_frame(tile_stats, job.width, job.height)
        m["output"] = str(job.frame_output(t))
        frames.append(m)
    return {
        "farm": {
            "scene": str(job.scene),
            "width": job.width,
            "height": job.height,
            "tiles_per_frame": len(job.regions),
            "frames": len(job.times),
            "tiles_rendered": len(report.rendered),
            "tiles_kept": len(report.skipped),
            "tiles_failed": sorted(report.failed),
            "workers": report.workers,
            "scheduler": report.scheduler,
            "wall_s": report.wall_s,
            "out_dir": str(job.out_dir),
            "render_args": job.args,
        },
        "frames": frames,
    }
