"""Merging the per-tile ``fragtex render --stats`` JSON of a frame into one
record shaped like a single render's, plus the tiles themselves.

Counts (rays, lookups, fragments, pixels) are summed over tiles, so
``pixels`` is the frame's pixel count; corner rays on tile borders are traced
by each tile that shares them, so ``rays.corner`` exceeds a single render's
``(W+1)(H+1)`` by the border rows and columns. Phase times are summed too:
they are seconds of work across all tasks, not the wall time of the run
(``farm.wall_s`` in the run's JSON is that).
"""

from __future__ import annotations

from typing import Any

_SUMMED = (
    "lookups",
    "fragments",
    "pixels",
    "pixels_subdivided",
    "pixels_curved",
    "lookup_fallbacks",
)


def merge_frame(tiles: list[dict[str, Any]], width: int, height: int) -> dict[str, Any]:
    """One frame's merged stats from its tiles' stats (in any order)."""
    if not tiles:
        raise ValueError("no tile stats to merge")
    first = tiles[0]
    out: dict[str, Any] = {
        "filter": first.get("filter"),
        "width": width,
        "height": height,
        "region": [0, 0, width, height],
        "delta": first.get("delta"),
        "time_code": first.get("time_code"),
        "scene": first.get("scene"),
    }
    phases: dict[str, float] = {}
    rays: dict[str, int] = {}
    for t in tiles:
        for k, v in (t.get("time_s") or {}).items():
            phases[k] = phases.get(k, 0.0) + float(v)
        for k, v in (t.get("rays") or {}).items():
            rays[k] = rays.get(k, 0) + int(v)
    out["time_s"] = phases
    out["rays"] = rays
    for k in _SUMMED:
        out[k] = sum(int(t.get(k) or 0) for t in tiles)
    out["mean_fragments"] = out["fragments"] / out["lookups"] if out["lookups"] else 0.0
    out["triangles"] = max(int(t.get("triangles") or 0) for t in tiles)
    out["threads_per_tile"] = sorted({t.get("threads") for t in tiles if t.get("threads")})
    # the effects are the scene's: the same in every tile
    effects = [t.get("effects") for t in tiles]
    out["effects"] = effects[0]
    if any(e != effects[0] for e in effects):
        out["effects_differ_between_tiles"] = True
    warnings: list[str] = []
    for t in tiles:
        for w in t.get("warnings") or []:
            if w not in warnings:
                warnings.append(w)
    out["warnings"] = warnings
    rss = [t["peak_rss_bytes"] for t in tiles if t.get("peak_rss_bytes") is not None]
    out["peak_rss_bytes_max_tile"] = max(rss) if rss else None
    out["tiles"] = [
        {
            "region": t.get("region"),
            "file": (t.get("farm") or {}).get("name"),
            "host": (t.get("farm") or {}).get("host"),
            "wall_s": (t.get("farm") or {}).get("wall_s"),
            "time_s": (t.get("time_s") or {}).get("total"),
            "pixels": t.get("pixels"),
            "lookups": t.get("lookups"),
            "peak_rss_bytes": t.get("peak_rss_bytes"),
        }
        for t in sorted(tiles, key=lambda t: (t.get("region") or [0, 0])[1::-1])
    ]
    return out
