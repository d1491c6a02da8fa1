"""``fragtex-farm``: render a USD scene's frames tile by tile on a Dask
cluster with the ``fragtex`` renderer.

    fragtex-farm render SCENE -o OUT.{exr,png} [--tiles 4x4 | --tile-size 128]
        [--frames START:END[:STEP]] [--scheduler tcp://HOST:PORT] [--workers N]
        [--fragtex PATH] [--out-dir DIR] [--width W] [--height H]
        [--stats FILE.json] [--retries N] [--no-resume] [--quiet]
        [-- fragtex render options, e.g. --delta 0.02 --filter mip]
"""

from __future__ import annotations

import argparse
import sys

from . import __version__
from .farm import render
from .tiles import FarmError, parse_frames, parse_tile_size, parse_tiles


def _arg(parse):
    """An argparse type from a parser raising FarmError (argparse then says
    `error: argument --tiles: ...` and exits with 2)."""

    def f(text: str):
        try:
            return parse(text)
        except FarmError as e:
            raise argparse.ArgumentTypeError(str(e)) from None

    f.__name__ = parse.__name__
    return f


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="fragtex-farm",
        description="Render fragtex frames tile by tile on a Dask cluster.",
    )
    p.add_argument("--version", action="version", version=f"fragtex-farm {__version__}")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser(
        "render",
        help="render a scene (tiles and frames as Dask tasks, assembled)",
        description="Render SCENE tile by tile with `fragtex render --region` "
        "tasks on Dask and assemble the tiles: the image equals a single "
        "`fragtex render` of the whole frame. Options after `--` go to every "
        "`fragtex render` unchanged.",
    )
    r.add_argument("scene", help="USD scene (.usda, .usdc, .usdz), on storage the workers share")
    r.add_argument("-o", "--output", required=True, help="output image .exr or .png; with --frames, "
                   "#### in the name is the frame number, else .#### is added before the extension")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--tiles", type=_arg(parse_tiles), metavar="CxR", help="cut the frame in C columns and R rows")
    g.add_argument("--tile-size", type=_arg(parse_tile_size), metavar="PX[xPY]",
                   help="tiles of this many pixels (default 128)")
    r.add_argument("--frames", type=_arg(parse_frames), metavar="START:END[:STEP]",
                   help="USD time codes to render, END included (default: one frame at the scene's own time); "
                   "a negative START needs the = form: --frames=-10:10")
    r.add_argument("--scheduler", metavar="ADDRESS",
                   help="join this Dask scheduler (tcp://HOST:PORT) instead of starting a LocalCluster")
    r.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: one per core); with --scheduler, "
                   "wait for N workers before starting")
    r.add_argument("--fragtex", metavar="PATH",
                   help="fragtex binary (default: `fragtex` on PATH, here and on each worker)")
    r.add_argument("--out-dir", metavar="DIR",
                   help="shared folder for the tiles (default: OUT's name + .tiles beside it)")
    r.add_argument("--width", type=int, help="image width (default: the scene's)")
    r.add_argument("--height", type=int, help="image height (default: the scene's)")
    r.add_argument("--threads", type=int, metavar="T",
                   help="threads of each fragtex (default: the worker machine's cores shared by its task slots)")
    r.add_argument("--stats", metavar="FILE.json", help="write the merged per-tile stats here")
    r.add_argument("--retries", type=int, default=3, help="retries of a failing tile (default 3)")
    r.add_argument("--no-resume", action="store_true", help="render every tile even if an earlier run left it")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no summary")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    passthrough: list[str] = []
    if "--" in argv:
        k = argv.index("--")
        argv, passthrough = argv[:k], argv[k + 1 :]
    a = _parser().parse_args(argv)
    try:
        for n, what in ((a.workers, "--workers"), (a.width, "--width"), (a.height, "--height"), (a.threads, "--threads")):
            if n is not None and n < 1:
                raise FarmError(f"{what} must be at least 1, got {n}")
        if a.retries < 0:
            raise FarmError(f"--retries must be >= 0, got {a.retries}")
        render(
            a.scene,
            a.output,
            tiles=a.tiles,
            tile_size=a.tile_size,
            frames=a.frames,
            scheduler=a.scheduler,
            workers=a.workers,
            fragtex=a.fragtex,
            out_dir=a.out_dir,
            width=a.width,
            height=a.height,
            args=passthrough,
            threads=a.threads,
            retries=a.retries,
            resume=not a.no_resume,
            stats=a.stats,
            progress=not a.quiet,
            log=(lambda m: None) if a.quiet else None,
        )
    except FarmError as e:
        print(f"fragtex-farm: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("fragtex-farm: interrupted; finished tiles are kept, rerun to resume", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
