"""Shared fixtures: the `rigidity` command built beside the package, and small models."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli() -> pathlib.Path:
    """The `rigidity` binary (python/test.sh builds it and names it in RIGIDITY_BIN)."""
    path = os.environ.get("RIGIDITY_BIN", str(ROOT / "target" / "release" / "rigidity"))
    if not pathlib.Path(path).is_file():
        pytest.fail(f"the rigidity binary is not at {path}: run python/test.sh, which builds it")
    return pathlib.Path(path)


def run(cli: pathlib.Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(cli), *args], capture_output=True, text=True, check=False)


@pytest.fixture(scope="session")
def examples() -> pathlib.Path:
    return ROOT / "examples" / "models"
