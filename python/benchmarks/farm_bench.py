"""Wall time of fragtex-farm against one `fragtex render` of the same frame,
and the cost of a tile, on this machine. Prints a Markdown table.

    cargo build --release --bin fragtex
    python3 python/benchmarks/farm_bench.py --fragtex target/release/fragtex [--repeats 3]

Every configuration runs once per round, rounds interleaved, so slow
phases of a shared machine hit them alike; the table gives the median
round. Farm runs start their own LocalCluster (`--workers N`) and render
every tile (`--no-resume`); their wall time includes the cluster's start.
Each farm image is checked bit-identical to the single render.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HORIZON = ROOT / "examples" / "scenes" / "horizon.usda"


def timed(cmd: list[str]) -> float:
    t0 = time.monotonic()
    subprocess.run(cmd, check=True, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
    return time.monotonic() - t0


def same_pixels(a: Path, b: Path) -> bool:
    import numpy as np

    from fragtex_farm.images import read_tile

    pa, pb = read_tile(a).pixels, read_tile(b).pixels
    return pa.shape == pb.shape and np.array_equal(pa.view(np.uint32), pb.view(np.uint32))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fragtex", default=str(ROOT / "target" / "release" / "fragtex"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--small-tile", type=int, default=32, help="tile size of the per-tile cost runs")
    ap.add_argument("--no-heavy", action="store_true", help="skip the supersample:32 frame")
    a = ap.parse_args()
    fragtex = str(Path(a.fragtex).resolve())
    load_before = os.getloadavg()[0]
    work = Path(tempfile.mkdtemp(prefix="fragtex-farm-bench-"))
    try:
        # the horizon scene with its texture packed (.ftree, opened in place)
        tex = work / "textures"
        tex.mkdir()
        subprocess.run([fragtex, "pack", "--raw", str(HORIZON.parent / "textures" / "checker.png"),
                        "-o", str(tex / "checker.ftree")], check=True, capture_output=True)
        packed = work / "horizon_ftree.usda"
        packed.write_text(HORIZON.read_text().replace("@textures/checker.png@", "@textures/checker.ftree@"))
        ref = work / "single.exr"
        subprocess.run([fragtex, "render", str(HORIZON), "-o", str(ref), "--quiet"], check=True)
        ref_packed = work / "single_ftree.exr"
        subprocess.run([fragtex, "render", str(packed), "-o", str(ref_packed), "--quiet"], check=True)

        def farm(scene: Path, name: str, workers: int, *grid: str) -> tuple[list[str], Path]:
            out = work / f"{name}.exr"
            return [sys.executable, "-m", "fragtex_farm", "render", str(scene), "-o", str(out),
                    "--workers", str(workers), "--fragtex", fragtex, "--no-resume", "--quiet",
                    *grid], out

        def single(name: str, *opts: str) -> list[str]:
            return [fragtex, "render", str(HORIZON), "-o", str(work / f"{name}.exr"), "--quiet", *opts]

        def cluster(workers: int) -> list[str]:
            # what every farm run pays first: Python, Dask, a LocalCluster up and down
            return [sys.executable, "-c",
                    "import fragtex_farm, logging; from distributed import Client, LocalCluster\n"
                    f"with LocalCluster(n_workers={workers}, threads_per_worker=1, host='127.0.0.1', "
                    "dashboard_address=':0', silence_logs=logging.ERROR) as c, Client(c): pass"]

        ss = ["--filter", "supersample:32"]
        ref_ss = work / "single_ss.exr"
        subprocess.run(single("single_ss", *ss), check=True)
        n_small = len(range(0, 512, a.small_tile)) * len(range(0, 384, a.small_tile))
        configs: list[tuple[str, list[str], Path | None, Path | None]] = [
            ("fragtex render, 2 threads (all cores)", single("s2"), None, None),
            ("fragtex render, 1 thread", single("s1", "--threads", "1"), None, None),
            ("LocalCluster start and stop, 1 worker", cluster(1), None, None),
            ("LocalCluster start and stop, 2 workers", cluster(2), None, None),
        ]
        farms = [
            ("farm, 1 worker (2 threads), 4x4 tiles", HORIZON, ref, 1, ["--tiles", "4x4"]),
            ("farm, 2 workers (1 thread each), 4x4 tiles", HORIZON, ref, 2, ["--tiles", "4x4"]),
            ("farm, 1 worker, 1 tile", HORIZON, ref, 1, ["--tiles", "1x1"]),
            (f"farm, 1 worker, {n_small} tiles of {a.small_tile}^2", HORIZON, ref, 1, ["--tile-size", str(a.small_tile)]),
            ("farm, 1 worker, 1 tile, .ftree texture", packed, ref_packed, 1, ["--tiles", "1x1"]),
            (f"farm, 1 worker, {n_small} tiles, .ftree texture", packed, ref_packed, 1, ["--tile-size", str(a.small_tile)]),
        ]
        for label, scene, r, w, g in farms:
            cmd, out = farm(scene, f"f{len(configs)}", w, *g)
            configs.append((label, cmd, out, r))
        if not a.no_heavy:
            configs.append(("supersample:32: fragtex render, 2 threads", single("ss2", *ss), None, None))
            configs.append(("supersample:32: fragtex render, 1 thread", single("ss1", *ss, "--threads", "1"), None, None))
            for w, lab in ((1, "1 worker (2 threads)"), (2, "2 workers (1 thread each)")):
                cmd, out = farm(HORIZON, f"ss_farm{w}", w, "--tiles", "4x4")
                configs.append((f"supersample:32: farm, {lab}, 4x4 tiles", cmd + ["--"] + ss, out, ref_ss))
        times: dict[str, list[float]] = {c[0]: [] for c in configs}
        for _ in range(a.repeats):
            for label, cmd, out, r in configs:
                times[label].append(timed(cmd))
                if out is not None and not same_pixels(out, r):
                    raise SystemExit(f"{label}: image differs from the single render")
        med = {k: statistics.median(v) for k, v in times.items()}
        # one tile's own fragtex phases, from a small-tile run's merged stats
        stats = work / "tile_stats.json"
        cmd, _ = farm(HORIZON, "stats", 1, "--tile-size", str(a.small_tile))
        subprocess.run(cmd + ["--stats", str(stats)], check=True)
        tiles = json.loads(stats.read_text())["frames"][0]
        phases = {k: v / n_small for k, v in tiles["time_s"].items()}
        task_wall = statistics.median(t["wall_s"] for t in tiles["tiles"])

        print(f"| configuration | wall s (median of {a.repeats}) | all runs |")
        print("|---|---|---|")
        for k, v in times.items():
            print(f"| {k} | {med[k]:.2f} | {' '.join(f'{x:.2f}' for x in v)} |")
        keys = list(times)
        per_tile = (med[keys[7]] - med[keys[6]]) / (n_small - 1)
        per_tile_packed = (med[keys[9]] - med[keys[8]]) / (n_small - 1)
        print()
        print(f"- per tile, one worker: {per_tile * 1000:.0f} ms (PNG texture), "
              f"{per_tile_packed * 1000:.0f} ms (.ftree), from ({n_small} tiles - 1 tile) / {n_small - 1}")
        print(f"- one {a.small_tile}^2 tile's task: median wall {task_wall * 1000:.0f} ms; fragtex phases (mean): "
              + ", ".join(f"{k} {v * 1000:.1f} ms" for k, v in phases.items()))
        print(f"- machine: {os.cpu_count()} cores, 1-min load average {load_before:.2f} "
              f"before, {os.getloadavg()[0]:.2f} after")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
