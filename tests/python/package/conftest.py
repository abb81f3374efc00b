"""Shared fixtures of the `dhis` Python package tests.

The tests compare the package with the `dhis` binary built from the same workspace:
`$DHIS_BIN` if set, else `$CARGO_TARGET_DIR/release/dhis`, else `target/release/dhis` (what
`cargo test --release` and `cargo run --release` build; the numbers do not depend on the
profile).
"""

from __future__ import annotations

import csv
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]


def _binary() -> Path:
    if "DHIS_BIN" in os.environ:
        return Path(os.environ["DHIS_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "release" / "dhis"


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def dhis_bin() -> Path:
    import dhis

    path = _binary()
    if not path.is_file():
        pytest.fail(f"{path}: no dhis binary; build it with `cargo build --release -p dhis-cli` (or set DHIS_BIN)")
    # The files record the version and commit they were built from: a binary and a package of
    # different builds write different metadata, so the comparisons would fail for that alone.
    version = subprocess.run([str(path), "--version"], capture_output=True, text=True, check=True).stdout.strip()
    mine = f"dhis {dhis.__version__} (commit {dhis.__commit__})" if dhis.__commit__ else None
    if mine is not None and version != mine:
        pytest.fail(f"{path} is `{version}` but the package is `{mine}`: rebuild the older one")
    return path


@pytest.fixture(scope="session")
def cli(dhis_bin):
    """Runs the dhis binary; returns the CompletedProcess (text)."""

    def run(*args: str, check: bool = True, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
        p = subprocess.run([str(dhis_bin), *map(str, args)], capture_output=True, text=True, cwd=cwd)
        if check and p.returncode not in (0, 3):
            raise AssertionError(f"dhis {' '.join(map(str, args))} exited {p.returncode}: {p.stderr}")
        return p

    return run


def write_points_csv(path: Path, names: list[str], X) -> None:
    """A points-design CSV; floats written with repr, which round-trips every bit."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in X:
            w.writerow([repr(float(v)) for v in row])
