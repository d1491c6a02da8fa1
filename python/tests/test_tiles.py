"""The tile grid, frame ranges and names: pure functions."""

from pathlib import Path

import numpy as np
import pytest

from fragtex_farm.tiles import (
    FarmError,
    Region,
    frame_output,
    frame_tag,
    grid,
    parse_frames,
    parse_tile_size,
    parse_tiles,
    tile_name,
)


def coverage(w, h, regions):
    c = np.zeros((h, w), dtype=int)
    for r in regions:
        assert r.width >= 1 and r.height >= 1, r
        c[r.y0 : r.y1, r.x0 : r.x1] += 1
    return c


@pytest.mark.parametrize(
    "w,h,kw",
    [
        (512, 384, {"tiles": (4, 4)}),
        (128, 96, {"tiles": (3, 5)}),
        (7, 5, {"tiles": (10, 10)}),  # more tiles than pixels: clamped
        (512, 384, {"tile_size": (128, 128)}),
        (130, 97, {"tile_size": (64, 32)}),
        (1, 1, {}),
    ],
)
def test_grid_covers_every_pixel_once(w, h, kw):
    regions = grid(w, h, **kw)
    assert (coverage(w, h, regions) == 1).all()


def test_grid_shapes():
    g = grid(512, 384, tiles=(4, 4))
    assert len(g) == 16 and g[0] == Region(0, 0, 128, 96) and g[-1] == Region(384, 288, 512, 384)
    g = grid(130, 97, tile_size=(64, 32))
    assert len(g) == 3 * 4 and g[2] == Region(128, 0, 130, 32) and g[-1] == Region(128, 96, 130, 97)
    assert len(grid(7, 5, tiles=(10, 10))) == 35
    # near-equal parts, the larger last
    assert [r.width for r in grid(10, 1, tiles=(3, 1))] == [3, 3, 4]


def test_grid_refuses_bad_input():
    with pytest.raises(FarmError):
        grid(0, 10)
    with pytest.raises(FarmError):
        grid(10, 10, tiles=(2, 2), tile_size=(4, 4))


def test_parse_tiles_and_sizes():
    assert parse_tiles("4x4") == (4, 4) and parse_tiles("8X2") == (8, 2)
    assert parse_tile_size("128") == (128, 128) and parse_tile_size("64x32") == (64, 32)
    for bad in ("4", "0x4", "4x", "ax4", "-1x2"):
        with pytest.raises(FarmError):
            parse_tiles(bad)
    for bad in ("0", "x", "12x0", "1.5"):
        with pytest.raises(FarmError):
            parse_tile_size(bad)


def test_frames_are_inclusive_and_computed_from_the_index():
    assert parse_frames("1:3") == [1.0, 2.0, 3.0]
    assert parse_frames("5") == [5.0]
    assert parse_frames("0:10:5") == [0.0, 5.0, 10.0]
    assert parse_frames("0:9:5") == [0.0, 5.0]
    f = parse_frames("0:1:0.1")
    assert len(f) == 11 and f[-1] == pytest.approx(1.0) and f[3] == 0.30000000000000004
    assert parse_frames("-2:-1:0.5") == [-2.0, -1.5, -1.0]
    for bad in ("3:1", "1:3:0", "1:3:-1", "a:3", "1:2:3:4", "nan", "1:inf"):
        with pytest.raises(FarmError):
            parse_frames(bad)


def test_frame_names():
    assert frame_tag(12) == "0012" and frame_tag(12.5) == "0012.5" and frame_tag(-3) == "-003"
    assert frame_tag(0.25) == "0000.25" and frame_tag(-0.5) == "-000.5"
    assert frame_output(Path("/o/shot.exr"), 7) == Path("/o/shot.0007.exr")
    assert frame_output(Path("/o/shot_##.png"), 7) == Path("/o/shot_07.png")
    assert frame_output(Path("/o/s.######.exr"), 101) == Path("/o/s.000101.exr")
    assert tile_name(Region(0, 96, 128, 192), None, "exr") == "still_x0-128_y96-192.exr"
    assert tile_name(Region(0, 0, 1, 1), 2.0, "png") == "t0002_x0-1_y0-1.png"
    # distinct frames, distinct tiles
    names = {tile_name(Region(0, 0, 1, 1), t, "exr") for t in parse_frames("0:2:0.5")}
    assert len(names) == 5
