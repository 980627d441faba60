"""The GIL is released during long work, Ctrl-C stops a minimisation with its state kept, the
report's typed attributes are exactly its keys, and the module documents itself."""

import _thread
import dataclasses
import threading
import time

import numpy as np
import pytest

import rigidity


def test_the_gil_is_released_while_the_engine_works():
    m = rigidity.spring_network(cells=300, seed=1, l0=0.55)
    done = {}

    def work():
        m.minimize(progress=False)
        done["report"] = m.analyze(method="dense", progress=False)

    t = threading.Thread(target=work)
    ticks = 0
    start = time.perf_counter()
    t.start()
    while t.is_alive():
        ticks += 1
        time.sleep(0.001)
    elapsed = time.perf_counter() - start
    assert "report" in done
    # With the GIL held the main thread would run only at the switches between engine calls.
    assert elapsed > 0.2 and ticks > 50, (elapsed, ticks)


def _interrupted_minimisation_keeps_its_state(m):
    """Ctrl-C half a second into a long minimisation of `m`: KeyboardInterrupt, and the positions
    left at a finite state of lower energy than the start."""
    x0 = m.positions
    e0 = m.assemble().energy
    timer = threading.Timer(0.5, _thread.interrupt_main)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        m.minimize(progress=False, fire_steps=10**7)
    timer.cancel()
    x = m.positions
    assert np.isfinite(x).all() and not np.array_equal(x, x0)
    assert m.assemble().energy < e0


def test_ctrl_c_stops_a_minimisation_and_keeps_the_state_reached():
    m = rigidity.spring_network(cells=20000, seed=2, l0=0.55, relax=0)
    _interrupted_minimisation_keeps_its_state(m)


def _fields(cls):
    return {f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING or f.name in ("exponent", "modes_probed", "reason")}


@pytest.mark.parametrize("method", ["dense", "sparse"])
def test_every_report_key_is_a_typed_attribute(method):
    m = rigidity.spring_network(cells=30, seed=1, l0=0.5)
    m.minimize(progress=False)
    r = m.analyze(method=method, progress=False)
    doc = r.to_dict()
    assert set(doc) == _fields(rigidity.Report)
    for key, value in doc.items():
        attr = getattr(r, key)
        if isinstance(value, dict):
            assert dataclasses.is_dataclass(attr), key
            assert set(value) <= {f.name for f in dataclasses.fields(attr)}, key
    assert r.method == method
    assert isinstance(r.second_order, rigidity.SecondOrder if hasattr(rigidity, "SecondOrder") else object)
    assert "second order" in str(r)
    if method == "dense":
        assert r.zero_modes_basis.shape == (m.n_dof, r.zero_modes.nontrivial)
        assert r.hessian_spectrum.shape == (m.n_dof,)
    else:
        assert r.zero_modes_basis is None


def test_help_is_useful():
    assert "Maxwell-Calladine" in rigidity.__doc__
    for f in [rigidity.framework, rigidity.custom, rigidity.Model.analyze, rigidity.Model.minimize, rigidity.Model.assemble]:
        assert f.__doc__ and len(f.__doc__) > 80, f


def test_ctrl_c_stops_a_disk_minimisation_and_keeps_the_state_reached():
    # 20000 disks of radius 0.5 at random in a box at packing fraction 1.1: far from a minimum.
    n = 20000
    side = float(np.sqrt(n * np.pi * 0.25 / 1.1))
    rng = np.random.default_rng(3)
    m = rigidity.from_dict(
        {
            "format": "rigidity/1",
            "kind": "disks",
            "box": {"lx": side, "ly": side, "gamma": 0.0},
            "params": {"k": 1.0},
            "positions": (rng.random((n, 2)) * side).tolist(),
            "radii": [0.5] * n,
        }
    )
    _interrupted_minimisation_keeps_its_state(m)


def _stub():
    import ast
    import pathlib

    path = pathlib.Path(rigidity.__file__).with_name("__init__.pyi")
    return ast.parse(path.read_text())


def _stub_signature(fn):
    """(name, has default) of every parameter of a stub's `def`, and the defaults' source."""
    import ast

    a = fn.args
    params = a.posonlyargs + a.args
    first_default = len(params) - len(a.defaults)
    names = [(p.arg, i >= first_default) for i, p in enumerate(params)]
    names += [(p.arg, d is not None) for p, d in zip(a.kwonlyargs, a.kw_defaults)]
    defaults = [ast.literal_eval(d) for d in a.defaults] + [
        ast.literal_eval(d) for d in a.kw_defaults if d is not None
    ]
    return names, defaults


def _runtime_signature(f):
    import inspect

    ps = list(inspect.signature(f).parameters.values())
    names = [(p.name, p.default is not inspect.Parameter.empty) for p in ps]
    defaults = [p.default for p in ps if p.default is not inspect.Parameter.empty]
    return names, defaults


def test_the_type_stub_matches_the_package():
    """rigidity/__init__.pyi declares every public name, every dataclass field and every
    function and method with the package's own parameters and defaults."""
    import ast

    tree = _stub()
    top = {n.name: n for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    imported = {a.asname or a.name for n in tree.body if isinstance(n, ast.ImportFrom) for a in n.names}
    for name in rigidity.__all__:
        assert name in top or name in imported, f"{name} is not in the stub"
    for name, node in top.items():
        obj = getattr(rigidity, name)
        if isinstance(node, ast.FunctionDef):
            assert _stub_signature(node) == _runtime_signature(obj), name
            continue
        fields = [s.target.id for s in node.body if isinstance(s, ast.AnnAssign)]
        if dataclasses.is_dataclass(obj):
            assert fields == [f.name for f in dataclasses.fields(obj)], name
        for fn in (s for s in node.body if isinstance(s, ast.FunctionDef)):
            member = obj.__dict__[fn.name]
            if isinstance(member, property):
                if any(isinstance(d, ast.Attribute) for d in fn.decorator_list):
                    continue  # the setter of a property already compared
                member = member.fget
            assert _stub_signature(fn) == _runtime_signature(member), f"{name}.{fn.name}"
    # Every public dataclass and function of the package is in the stub.
    public = [n for n in dir(rigidity) if not n.startswith("_")]
    for n in public:
        obj = getattr(rigidity, n)
        if getattr(obj, "__module__", None) == "rigidity" and callable(obj):
            assert n in top or n in imported, f"{n} is public and not in the stub"


def test_the_built_system_follows_the_positions():
    """The system a model keeps between calls is rebuilt when the positions change (set or
    minimised): every assembly sees the current positions."""
    m = rigidity.framework(
        np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
        np.array([[0, 1], [1, 2], [0, 2]]),
        lengths=[1.0, np.sqrt(2.0), 1.0],
    )
    assert m.assemble().energy == 0.0
    assert m.n_dof == 6 and m.n_constraints == 3
    x = m.positions
    x[1, 0] = 1.5
    m.positions = x
    a = m.assemble()
    # Bar 0-1 is 0.5 longer than its rest length 1: f = 0.5, E = f^2 / 2.
    assert a.residuals[0] == pytest.approx(0.5, abs=1e-15)
    assert a.energy == pytest.approx(0.125 + 0.5 * (np.hypot(1.5, 1.0) - np.sqrt(2.0)) ** 2, rel=1e-14)
    report = m.analyze(progress=False)
    assert report.energy == pytest.approx(a.energy, rel=1e-14)
    m.minimize(progress=False)
    assert m.assemble().energy < 1e-20
    assert m.analyze(progress=False).energy < 1e-20
