"""Reading tiles and writing the assembled frame, through OpenImageIO.

Pixels are kept in the tiles' own type: 8- or 16-bit integers for PNG
(fragtex already quantised them, per pixel, so the tiles' codes are the full
render's codes), 32-bit floats for EXR. Nothing is converted, so the decoded
pixels of the assembled file equal those of a single ``fragtex render`` of
the whole frame bit for bit.
"""

from __future__ import annotations

import os
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from .tiles import FarmError, Region


@dataclass
class Tile:
    """A decoded tile: pixels ``(height, width, channels)`` in the file's
    type, channel names, and the attributes worth carrying to the frame."""

    pixels: np.ndarray
    channels: tuple[str, ...]
    attributes: dict


def read_tile(path: Path, region: Region | None = None) -> Tile:
    """Decode a tile; if ``region`` is given, its size must match. Raises
    ``FarmError`` naming the file if it cannot be read."""
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise FarmError(f"{path}: cannot open: {oiio.geterror()}")
    try:
        spec = inp.spec()
        if region is not None and (spec.width, spec.height) != (region.width, region.height):
            raise FarmError(
                f"{path}: {spec.width}x{spec.height} pixels, the tile is "
                f"{region.width}x{region.height}"
            )
        px = inp.read_image(spec.format)
        if px is None:
            raise FarmError(f"{path}: cannot read pixels: {inp.geterror()}")
        attrs = {}
        compression = spec.getattribute("compression")
        if compression:
            attrs["compression"] = compression
        return Tile(
            np.asarray(px).reshape(spec.height, spec.width, spec.nchannels),
            tuple(spec.channelnames),
            attrs,
        )
    finally:
        inp.close()


_TYPES = {
    np.dtype(np.uint8): oiio.UINT8,
    np.dtype(np.uint16): oiio.UINT16,
    np.dtype(np.float32): oiio.FLOAT,
    np.dtype(np.float16): oiio.HALF,
}


def write_image(path: Path, pixels: np.ndarray, channels: tuple[str, ...], attributes: dict) -> None:
    """Write ``pixels`` ``(height, width, channels)`` to ``path`` (format by
    extension) in their own type, atomically (a temporary file in the same
    folder renamed into place)."""
    h, w, c = pixels.shape
    kind = _TYPES.get(pixels.dtype)
    if kind is None:
        raise FarmError(f"{path}: cannot write pixels of type {pixels.dtype}")
    spec = oiio.ImageSpec(w, h, c, kind)
    spec.channelnames = channels
    for k, v in attributes.items():
        spec.attribute(k, v)
    tmp = path.with_name(f".{path.stem}.{uuid.uuid4().hex[:12]}{path.suffix}")
    out = oiio.ImageOutput.create(str(tmp))
    if out is None:
        raise FarmError(f"{path}: no writer: {oiio.geterror()}")
    try:
        if not out.open(str(tmp), spec):
            raise FarmError(f"{path}: cannot write: {out.geterror()}")
        if not out.write_image(np.ascontiguousarray(pixels)):
            raise FarmError(f"{path}: cannot write: {out.geterror()}")
        if not out.close():
            raise FarmError(f"{path}: cannot write: {out.geterror()}")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def assemble(width: int, height: int, tiles: list[tuple[Region, Path]], output: Path) -> None:
    """Paste the tiles (which must cover the ``width x height`` frame, all of
    one pixel type and channel layout) into one image and write it."""
    frame = None
    layout = None
    covered = np.zeros((height, width), dtype=bool)
    for region, path in tiles:
        t = read_tile(path, region)
        if frame is None:
            frame = np.zeros((height, width, t.pixels.shape[2]), dtype=t.pixels.dtype)
            layout = (t.pixels.dtype, t.channels, t.attributes)
        elif (t.pixels.dtype, t.channels) != layout[:2]:
            raise FarmError(
                f"{path}: {t.pixels.dtype} {t.channels}, other tiles are {layout[0]} {layout[1]}"
            )
        frame[region.y0 : region.y1, region.x0 : region.x1] = t.pixels
        covered[region.y0 : region.y1, region.x0 : region.x1] = True
    if frame is None or not covered.all():
        raise FarmError(f"{output}: the tiles do not cover the {width}x{height} frame")
    write_image(output, frame, layout[1], layout[2])
