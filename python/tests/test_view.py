"""`rigidity view` and `Model.view()`: the pages open in headless Chromium without an error, the
chosen mode moves the picture, hovering reports an element's values, and the page of the CLI
and of Python are the same document.

python/test.sh installs Debian's chromium where it is missing and it can; where it cannot, it
says why in RIGIDITY_NO_CHROMIUM and these tests are skipped with that message."""

from __future__ import annotations

import io
import json
import math
import os
import pathlib
import shutil

import pytest

import rigidity

from conftest import ROOT, run

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@pytest.fixture(scope="module")
def browser():
    reason = os.environ.get("RIGIDITY_NO_CHROMIUM")
    if reason:
        pytest.skip(f"headless Chromium is not available: {reason}")
    exe = os.environ.get("RIGIDITY_CHROMIUM") or shutil.which("chromium")
    if not exe:
        pytest.fail("chromium is not installed and python/test.sh gave no reason (RIGIDITY_NO_CHROMIUM)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=CHROMIUM_FLAGS)
        yield b
        b.close()


class Page:
    """One page opened in the browser, with its console errors collected."""

    def __init__(self, browser, path: pathlib.Path):
        self.page = browser.new_page(viewport={"width": 1000, "height": 640})
        self.errors: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(path.as_uri() + "#pause=1")
        self.page.wait_for_function("window.rigidityView && window.rigidityView.ready", timeout=30000)

    def js(self, expr: str):
        return self.page.evaluate(expr)

    def shot(self) -> bytes:
        return self.page.screenshot()

    def close(self):
        self.page.close()


def changed_pixels(a: bytes, b: bytes) -> int:
    """Pixels whose colour differs by more than 24 of 255 in some channel."""
    import numpy as np
    from PIL import Image

    ia = np.asarray(Image.open(io.BytesIO(a)).convert("RGB"), dtype=np.int16)
    ib = np.asarray(Image.open(io.BytesIO(b)).convert("RGB"), dtype=np.int16)
    assert ia.shape == ib.shape
    return int((np.abs(ia - ib).max(axis=2) > 24).sum())


def write(tmp: pathlib.Path, name: str, text: str) -> pathlib.Path:
    p = tmp / name
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def configs(cli, tmp_path_factory) -> dict[str, pathlib.Path]:
    """A braced square, a floppy spring network, a rigid vertex model, a disk packing, a 3D
    icosahedron, each minimised where it has an energy to minimise."""
    tmp = tmp_path_factory.mktemp("view")
    out = {
        "square": write(
            tmp,
            "square.json",
            json.dumps(
                {
                    "format": "rigidity/1",
                    "kind": "framework",
                    "positions": [[0, 0], [1, 0], [1, 1], [0, 1]],
                    "edges": [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]],
                }
            ),
        ),
        "icosahedron": ROOT / "examples" / "models" / "icosahedron.json",
    }
    made = {
        "spring": ["spring", "--cells", "64", "--seed", "1", "--l0", "0.7"],
        "vertex": ["vertex", "--cells", "36", "--seed", "1", "--p0", "3.7"],
        "disks": ["disks", "--n", "64", "--seed", "1"],
    }
    for name, args in made.items():
        path = tmp / f"{name}.json"
        r = run(cli, "generate", *args, "-o", str(path))
        assert r.returncode == 0, r.stderr
        if name != "disks":
            r = run(cli, "minimize", str(path), "-o", str(path))
            assert r.returncode == 0, r.stderr
        out[name] = path
    return out


@pytest.fixture(scope="module")
def pages(cli, configs) -> dict[str, pathlib.Path]:
    out = {}
    folder = configs["square"].parent
    for name, cfg in configs.items():
        page = folder / f"{name}.html"
        r = run(cli, "view", str(cfg), "-o", str(page))
        assert r.returncode == 0, r.stderr
        out[name] = page
    return out


@pytest.mark.parametrize("name", ["square", "spring", "vertex", "disks", "icosahedron"])
def test_page_opens_and_its_mode_moves(browser, pages, name):
    p = Page(browser, pages[name])
    try:
        modes = p.js("window.rigidityView.modes")
        assert modes, f"{name}: the page has no mode to animate"
        p.js("window.rigidityView.setPhase(0)")
        rest = p.shot()
        p.js("window.rigidityView.setPhase(0.25)")
        moved = p.shot()
        # At phase 0 the picture is the configuration; a quarter period later the mode has moved it.
        assert changed_pixels(rest, moved) > 200, f"{name}: the mode {modes[0]} does not move the picture"
        p.js("window.rigidityView.setPhase(1)")
        assert changed_pixels(rest, p.shot()) < changed_pixels(rest, moved) / 10, "a whole period returns"
        assert p.errors == [] and p.js("window.rigidityView.errors") == []
    finally:
        p.close()


def test_the_modes_and_fields_are_the_analysis(browser, pages):
    p = Page(browser, pages["spring"])
    try:
        modes = p.js("window.rigidityView.modes")
        # Floppy: the nontrivial zero modes come first, and N_s = 0 makes any of them a witness.
        assert modes[0].startswith("zero mode 1") and "second-order witness" in modes
        assert p.js("window.rigidityView.fields") == ["residual f"]
    finally:
        p.close()
    p = Page(browser, pages["vertex"])
    try:
        fields = p.js("window.rigidityView.fields")
        # Prestress stable with N_s = 2: both self stresses, and the certificate's stress.
        assert fields[:3] == ["residual f", "self stress 1", "self stress 2"]
        assert "certificate stress" in fields
    finally:
        p.close()


def bar_length(cfg: dict, e: list) -> float:
    x = cfg["positions"]
    i, j, sx, sy = e
    lx, ly = cfg["box"]["lx"], cfg["box"]["ly"]
    gamma = cfg["box"].get("gamma", 0.0)
    dx = x[j][0] + sx * lx + sy * gamma * ly - x[i][0]
    dy = x[j][1] + sy * ly - x[i][1]
    return math.hypot(dx, dy)


def _tip_at(browser, page, point_js):
    """The hover text with the pointer at the page point `point_js` returns, at phase 0."""
    p = Page(browser, page)
    try:
        p.js("window.rigidityView.setPhase(0)")
        x, y = p.js(point_js)
        p.page.mouse.move(x, y)
        return p.page.inner_text("#tip")
    finally:
        p.close()


def test_hover_reports_the_element(browser, configs, pages):
    cfg = json.loads(configs["spring"].read_text())
    inside = [k for k, e in enumerate(cfg["edges"]) if e[2] == 0 and e[3] == 0]
    k = inside[len(inside) // 2]
    text = _tip_at(browser, pages["spring"], f"window.rigidityView.barMidpoint({k})")
    assert f"bar {k} " in text, text
    shown = float(text.strip().splitlines()[-1].split("length ")[1])
    assert shown == pytest.approx(bar_length(cfg, cfg["edges"][k]), rel=1e-4)
    cfg = json.loads(configs["vertex"].read_text())
    c = next(k for k, cell in enumerate(cfg["cells"]) if all(v[1] == 0 and v[2] == 0 for v in cell))
    text = _tip_at(browser, pages["vertex"], f"window.rigidityView.polygonCentroid({c})")
    assert f"cell {c} " in text, text
    corners = [cfg["positions"][v[0]] for v in cfg["cells"][c]]
    area = 0.5 * sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(corners, corners[1:] + corners[:1]))
    measures = text.strip().splitlines()[-1]  # "area A, perimeter P"
    shown = float(measures.split("area ")[1].split(",")[0])
    assert shown == pytest.approx(area, rel=1e-4)


def test_3d_turns_with_the_mouse(browser, pages):
    p = Page(browser, pages["icosahedron"])
    try:
        before = p.shot()
        p.page.mouse.move(300, 300)
        p.page.mouse.down()
        p.page.mouse.move(380, 330, steps=5)
        p.page.mouse.up()
        assert changed_pixels(before, p.shot()) > 200
        assert p.errors == []
    finally:
        p.close()


def test_python_page_is_the_cli_page(cli, configs, pages):
    cfg = configs["vertex"]
    html = rigidity.load(cfg).view(title=cfg.name).html
    assert html == pages["vertex"].read_text()
    assert "<iframe" in rigidity.load(cfg).view()._repr_html_()


def test_report_page(browser, cli, configs, tmp_path):
    cfg = configs["spring"]
    r = run(cli, "analyze", "--json", str(cfg))
    assert r.returncode == 0, r.stderr
    report = write(tmp_path, "report.json", r.stdout)
    page = tmp_path / "from_report.html"
    r = run(cli, "view", str(cfg), "--report", str(report), "-o", str(page))
    assert r.returncode == 0, r.stderr
    p = Page(browser, page)
    try:
        assert p.js("window.rigidityView.modes") == ["second-order witness"]
        assert p.errors == []
    finally:
        p.close()
    # The same page from Python, given the Report.
    model = rigidity.load(cfg)
    assert model.view(report=model.analyze(progress=False), title=cfg.name).html == page.read_text()


def test_report_of_another_configuration_is_refused(cli, configs, tmp_path):
    r = run(cli, "analyze", "--json", str(configs["vertex"]))
    report = write(tmp_path, "vertex_report.json", r.stdout)
    page = tmp_path / "p.html"
    r = run(cli, "view", str(configs["spring"]), "--report", str(report), "-o", str(page))
    assert r.returncode == 1
    assert "the report is not of this configuration" in r.stderr
    assert not page.exists()
    bad = write(tmp_path, "bad.json", '{"format": "rigidity-report/1"}')
    r = run(cli, "view", str(configs["spring"]), "--report", str(bad), "-o", str(page))
    assert r.returncode == 1 and "bad.json" in r.stderr and "missing field" in r.stderr
    with pytest.raises(rigidity.RigidityError, match="not of this configuration"):
        rigidity.load(configs["spring"]).view(report=report.read_text())


@pytest.mark.parametrize("name", ["vertex", "disks", "icosahedron"])
def test_the_picture_saves_as_svg(browser, pages, tmp_path, name):
    import xml.etree.ElementTree as ET

    p = Page(browser, pages[name])
    try:
        with p.page.expect_download() as d:
            p.page.click("#svg")
        saved = tmp_path / "picture.svg"
        d.value.save_as(saved)
        root = ET.fromstring(saved.read_text())
        paths = root.findall(".//{http://www.w3.org/2000/svg}path")
        assert root.tag == "{http://www.w3.org/2000/svg}svg" and len(paths) >= 2
        colours = {q.get("stroke") for q in paths} | {q.get("fill") for q in paths}
        # The elements in the scale's colours, and the points or disks beside them.
        assert len(colours - {"none", None}) >= 2, colours
        assert saved.read_text() == p.js("window.rigidityView.svg()")
        assert p.errors == []
    finally:
        p.close()
