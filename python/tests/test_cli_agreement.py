"""Python and the `rigidity` command on the same files give the same bytes: the report of
`analyze --json`, the minimised configuration, the generated one."""

import dataclasses
import json

import numpy as np
import pytest

import rigidity
from conftest import run


def _cli_report(cli, path, *extra):
    out = run(cli, "analyze", str(path), "--json", *extra)
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.mark.parametrize(
    "make",
    [
        lambda: rigidity.spring_network(cells=40, seed=3, l0=0.55),
        lambda: rigidity.spring_network(cells=40, seed=4, l0=0.70),
        lambda: rigidity.vertex_model(cells=30, seed=2, p0=3.7),
        lambda: rigidity.voronoi_model(cells=30, seed=2, p0=3.7, spv_steps=20),
    ],
    ids=["spring-rigid", "spring-floppy", "vertex", "voronoi"],
)
@pytest.mark.parametrize("method", ["dense", "sparse"])
def test_report_equals_the_cli_report_byte_for_byte(tmp_path, cli, make, method):
    m = make()
    m.minimize(progress=False)
    path = tmp_path / "m.json"
    m.save(path)
    report = rigidity.load(path).analyze(method=method, progress=False)
    text = _cli_report(cli, path, "--method", method)
    assert report.to_json() == text
    # Key for key, through the typed attributes.
    doc = json.loads(text)
    for key, value in doc.items():
        assert _plain(getattr(report, key)) == value, key


def _plain(v):
    """A typed attribute back in its JSON form (a record's absent optional keys dropped)."""
    if dataclasses.is_dataclass(v):
        d = {f.name: _plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        return {k: x for k, x in d.items() if x is not None or k not in ("exponent", "modes_probed", "reason")}
    return v


def test_minimize_and_generate_equal_the_cli(tmp_path, cli):
    out = run(cli, "generate", "spring", "--cells", "30", "--seed", "7", "--l0", "0.6", "-o", str(tmp_path / "g.json"))
    assert out.returncode == 0, out.stderr
    py = rigidity.spring_network(cells=30, seed=7, l0=0.6)
    cli_cfg = json.loads((tmp_path / "g.json").read_text())
    assert py.to_dict() == cli_cfg
    out = run(cli, "minimize", str(tmp_path / "g.json"), "-o", str(tmp_path / "cli-min.json"))
    assert out.returncode == 0, out.stderr
    py.minimize(progress=False)
    cli_min = rigidity.load(tmp_path / "cli-min.json")
    assert np.array_equal(py.positions, cli_min.positions)
    assert py.metadata["minimization"] == cli_min.metadata["minimization"]


def test_disks_agree_with_the_cli(tmp_path, cli):
    out = run(cli, "generate", "disks", "--n", "32", "--seed", "1", "-o", str(tmp_path / "d.json"))
    assert out.returncode == 0, out.stderr
    py = rigidity.jammed_disks(32, seed=1)
    assert py.to_dict() == json.loads((tmp_path / "d.json").read_text())
    assert py.analyze(progress=False).to_json() == _cli_report(cli, tmp_path / "d.json")


def test_a_user_model_file_agrees_with_the_cli(cli, examples):
    path = examples / "tensegrity_prism.json"
    report = rigidity.load(path).analyze(progress=False)
    assert report.to_json() == _cli_report(cli, path)
    assert report.second_order.verdict == "prestress-stable"
