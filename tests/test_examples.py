"""Examples run in seconds and double as smoke tests of the onboard (simulator-free) API.

Each example ends by printing ``final <what> <number>``; the test checks the number.
"""

import runpy
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.py"))
#: example file -> (the final line's label, the largest acceptable value)
EXPECTED = {
    "onboard_asv_law.py": ("final path-following error", 0.1),
    "onboard_planner.py": ("final worst distance to the true boundary", 1.0),
}


def test_every_example_has_an_expectation():
    assert {p.name for p in EXAMPLES} == set(EXPECTED)


@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_and_meets_its_figure(example, capsys):
    runpy.run_path(str(example), run_name="__main__")
    out = capsys.readouterr().out
    label, bound = EXPECTED[example.name]
    assert label in out
    value = float(out.rsplit(label, 1)[1].split()[0])
    assert value < bound
