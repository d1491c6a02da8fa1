#!/usr/bin/env bash
# The curved objects scene's frame time side by side: the projective
# weighting with the curvature split (the renderer's default), the same with
# one quad a pixel (--no-curvature-split), and the uniform weighting; the
# three interleaved, REPS rounds (default 9), one thread, 480 x 320 as in the
# study. Frame = corner rays + pixels (the study's measure), best of the
# rounds. Usage: scripts/bench_objects.sh [REPS]
set -euo pipefail
cd "$(dirname "$0")/.."
reps=${1:-9}
target="${CARGO_TARGET_DIR:-target}"
cargo build --release --bin fragtex -q
bin="$target/release/fragtex"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
names=(projective one-quad uniform)
args=("" "--no-curvature-split" "--weighting uniform")
for r in $(seq "$reps"); do
  for k in 0 1 2; do
    # shellcheck disable=SC2086
    "$bin" render examples/scenes/objects.usda -o "$tmp/${names[$k]}.png" --width 480 --height 320 \
      --threads 1 -q --stats "$tmp/${names[$k]}-$r.json" ${args[$k]}
  done
done
python3 - "$tmp" "$reps" <<'PY'
import json, sys
d, reps = sys.argv[1], int(sys.argv[2])
best = {}
for name in ("projective", "one-quad", "uniform"):
    ts = []
    for r in range(1, reps + 1):
        s = json.load(open(f"{d}/{name}-{r}.json"))
        ts.append(s["time_s"]["corner_rays"] + s["time_s"]["pixels"])
    best[name] = min(ts)
    print(f"{name:10s} best {best[name]:.4f} s of {reps}; rays {s['rays']}, "
          f"lookups {s['lookups']}, pixels split for curvature {s.get('pixels_curved', 0)}")
u = best["uniform"]
print(f"projective / uniform {best['projective'] / u:.2f}x, one-quad / uniform {best['one-quad'] / u:.2f}x")
PY
