"""The work of a farm run, as plain data: the tile grid of a frame, the
frame range, and the names of tiles and outputs.

Pixel coordinates are the renderer's: x to the right, y down, pixel (0, 0)
top-left; a region ``(x0, y0, x1, y1)`` is ``fragtex render --region``'s
window, x1/y1 exclusive. Time codes are USD time codes (not seconds).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path


class FarmError(Exception):
    """Bad input or a failed run, with a message meant for the user."""


@dataclass(frozen=True)
class Region:
    """A crop window of the full frame, pixels, ``x1``/``y1`` exclusive."""

    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def width(self) -> int:
        return self.x1 - self.x0

    @property
    def height(self) -> int:
        return self.y1 - self.y0

    def as_list(self) -> list[int]:
        return [self.x0, self.y0, self.x1, self.y1]


def _cuts(n: int, parts: int) -> list[int]:
    """``parts + 1`` ascending cut positions splitting ``0..n`` into parts
    that differ in size by at most one pixel."""
    return [(i * n) // parts for i in range(parts + 1)]


def parse_tiles(text: str) -> tuple[int, int]:
    """``"4x4"`` -> (columns, rows); both >= 1."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m or int(m[1]) < 1 or int(m[2]) < 1:
        raise FarmError(f"--tiles {text!r}: expected COLUMNSxROWS, e.g. 4x4")
    return int(m[1]), int(m[2])


def parse_tile_size(text: str) -> tuple[int, int]:
    """``"128"`` or ``"128x64"`` -> (width, height) in pixels, both >= 1."""
    m = re.fullmatch(r"\s*(\d+)\s*(?:[xX]\s*(\d+)\s*)?", text)
    if not m:
        raise FarmError(f"--tile-size {text!r}: expected PIXELS or WxH, e.g. 128")
    w = int(m[1])
    h = int(m[2]) if m[2] else w
    if w < 1 or h < 1:
        raise FarmError(f"--tile-size {text!r}: tiles must be at least 1 pixel")
    return w, h


def grid(
    width: int,
    height: int,
    *,
    tiles: tuple[int, int] | None = None,
    tile_size: tuple[int, int] | None = None,
) -> list[Region]:
    """The tiles of a ``width x height`` frame, row by row from the top-left.

    ``tiles=(C, R)`` cuts C columns and R rows of near-equal size (clamped to
    the image size, so no tile is empty); ``tile_size=(w, h)`` cuts tiles of
    that size, the last column and row smaller. The tiles cover every pixel
    exactly once.
    """
    if width < 1 or height < 1:
        raise FarmError(f"image size {width}x{height} has no pixels")
    if tiles is not None and tile_size is not None:
        raise FarmError("give --tiles or --tile-size, not both")
    if tiles is not None:
        cols, rows = min(tiles[0], width), min(tiles[1], height)
        xs, ys = _cuts(width, cols), _cuts(height, rows)
    else:
        tw, th = tile_size or (128, 128)
        xs = list(range(0, width, tw)) + [width]
        ys = list(range(0, height, th)) + [height]
    return [
        Region(xs[i], ys[j], xs[i + 1], ys[j + 1])
        for j in range(len(ys) - 1)
        for i in range(len(xs) - 1)
    ]


def _number(s: str, what: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise FarmError(f"--frames: {what} {s!r} is not a number") from None
    if not math.isfinite(v):
        raise FarmError(f"--frames: {what} {s!r} is not finite")
    return v


def parse_frames(text: str) -> list[float]:
    """``START:END[:STEP]`` (END inclusive, STEP > 0, default 1) or a single
    time code -> the time codes, ascending. ``1:3`` is 1, 2, 3;
    ``0:1:0.25`` is 0, 0.25, 0.5, 0.75, 1."""
    parts = text.split(":")
    if len(parts) == 1:
        return [_number(parts[0], "time")]
    if len(parts) not in (2, 3):
        raise FarmError(f"--frames {text!r}: expected START:END[:STEP]")
    start = _number(parts[0], "START")
    end = _number(parts[1], "END")
    step = _number(parts[2], "STEP") if len(parts) == 3 else 1.0
    if step <= 0:
        raise FarmError(f"--frames {text!r}: STEP must be > 0")
    if end < start:
        raise FarmError(f"--frames {text!r}: END is before START")
    # a tolerance so 0:1:0.1 includes 1 despite rounding; times are computed
    # from the index, not accumulated
    n = math.floor((end - start) / step + 1e-9) + 1
    if n > 1_000_000:
        raise FarmError(f"--frames {text!r}: {n} frames is more than a million")
    return [start + i * step for i in range(n)]


def frame_tag(t: float, digits: int = 4) -> str:
    """A file-name tag for time code ``t``: ``0012`` for 12, ``0012.5`` for
    12.5, ``-003`` for -3 (zero-padded to ``digits`` characters before any
    fraction)."""
    sign = "-" if t < 0 else ""
    whole = f"{sign}{int(abs(t)):0{max(1, digits - len(sign))}d}"
    if float(t).is_integer():
        return whole
    return whole + f"{abs(t) % 1:.6f}"[1:].rstrip("0")


def frame_output(output: Path, t: float) -> Path:
    """The output file of the frame at time code ``t``: the first run of
    ``#`` in the file name replaced by the frame tag (as many digits as
    ``#``), else ``.####`` inserted before the extension
    (``out.exr`` -> ``out.0012.exr``)."""
    name = output.name
    m = re.search(r"#+", name)
    if m:
        return output.with_name(name[: m.start()] + frame_tag(t, len(m[0])) + name[m.end():])
    return output.with_name(f"{output.stem}.{frame_tag(t)}{output.suffix}")


def tile_name(region: Region, t: float | None, ext: str) -> str:
    """The tile's file name in the output folder: frame tag and window, so
    tiles of other grids or frames never collide."""
    tag = "still" if t is None else "t" + frame_tag(t)
    return f"{tag}_x{region.x0}-{region.x1}_y{region.y0}-{region.y1}.{ext}"
