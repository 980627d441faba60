"""The worked examples under python/examples run as written (their own asserts check the
physics: G > 0 below the transition, G = 0 above, agreement with PyRigi where it answers)."""

import pathlib
import subprocess
import sys

import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("script", sorted(EXAMPLES.glob("*.py")), ids=lambda p: p.name)
def test_example_runs(tmp_path, script):
    figure = tmp_path / "figure.png"
    out = subprocess.run([sys.executable, str(script), str(figure)], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert figure.stat().st_size > 10_000
