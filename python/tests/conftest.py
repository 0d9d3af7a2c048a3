"""Shared helpers of the package's tests."""

import csv
import math
import os
import pathlib
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def cell(text):
    """A CSV cell as Python reads it independently of the package: int, float (empty =
    NaN), bool or text."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    if text == "":
        return math.nan
    return {"true": True, "false": False}.get(text, text)


def read_csv(path):
    """`{column: [values]}` of a CSV file, read with the standard library."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {name: [cell(r[name]) for r in rows] for name in rows[0]}


def same(a, b):
    """Equal, NaN equal to NaN (bit-for-bit comparison of floats otherwise)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.fixture(scope="session")
def braking_example(tmp_path_factory):
    """The `braking_4cars` example's output folder, written by the Rust example itself
    (`cargo run --example braking_4cars -- --out DIR`), independently of the package."""
    cargo = os.environ.get("CARGO") or shutil.which("cargo")
    assert cargo, "cargo is needed to run the Rust example the tests compare with"
    out = tmp_path_factory.mktemp("braking_4cars")
    subprocess.run(
        [cargo, "run", "--quiet", "--example", "braking_4cars", "--", "--out", str(out)],
        cwd=REPO,
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return out
