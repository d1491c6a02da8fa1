"""Writes the binary seeds of the `usd` fuzz target (fuzz/corpus/usd/) with
Pixar's usd-core, so the fuzzer starts from real crate files and packages:

    target/usd-venv/bin/python fuzz/seeds/make_usd_seeds.py

- <scene>.usdc for objects, lit, horizon (examples/scenes) and arcs.usda;
- objects.usdz, arcs.usdz: one stored crate layer (no textures, so the
  seeds stay small; the loader falls back to the texture's fallback colour);
- arcs.usda itself is hand-written (references, inherits, variants,
  payloads inside one layer) and lives beside this script.
The .usda seeds are copied as they are.
"""
import os
import shutil
import sys
import tempfile

from pxr import Sdf

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))
scenes = os.path.join(root, "examples", "scenes")
out = os.path.join(root, "fuzz", "corpus", "usd")


def crate(src, dst):
    layer = Sdf.Layer.FindOrOpen(src)
    if not layer.Export(dst, args={"format": "usdc"}):
        sys.exit(f"cannot write {dst}")


def package(src, dst):
    with tempfile.TemporaryDirectory() as tmp:
        inner = os.path.join(tmp, "layer.usdc")
        crate(src, inner)
        with Sdf.ZipFileWriter.CreateNew(dst) as z:
            z.AddFile(inner, "layer.usdc")


for name in ["objects", "lit", "horizon"]:
    crate(os.path.join(scenes, name + ".usda"), os.path.join(out, name + ".usdc"))
arcs = os.path.join(here, "arcs.usda")
shutil.copy(arcs, os.path.join(out, "arcs.usda"))
crate(arcs, os.path.join(out, "arcs.usdc"))
package(os.path.join(scenes, "objects.usda"), os.path.join(out, "objects.usdz"))
package(arcs, os.path.join(out, "arcs.usdz"))
for f in sorted(os.listdir(out)):
    print(f"{f}: {os.path.getsize(os.path.join(out, f))} bytes")
