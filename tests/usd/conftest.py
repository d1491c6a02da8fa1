"""pytest fixtures for the USD conformance harness: the fragtex binary."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def fragtex_bin():
    """Path of the fragtex binary: $FRAGTEX_BIN, else built with cargo."""
    b = os.environ.get("FRAGTEX_BIN")
    if b:
        return pathlib.Path(b)
    subprocess.run(
        ["cargo", "build", "--release", "--bin", "fragtex"], cwd=ROOT, check=True
    )
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "fragtex"
