"""docs/python.md shows the example scripts as they are (CI runs the scripts themselves)."""

from __future__ import annotations

import pytest

from conftest import REPO

EXAMPLES = sorted((REPO / "examples" / "python").glob("*.py"))


def test_there_are_examples():
    assert {p.name for p in EXAMPLES} >= {"quickstart.py", "salib_sobol.py", "polars_runs.py", "simulate_ride.py"}


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_docs_show_the_example_as_it_is(script):
    doc = (REPO / "docs" / "python.md").read_text()
    assert f"`examples/python/{script.name}`:\n\n```python\n{script.read_text()}```" in doc
