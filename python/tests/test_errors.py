"""Bad input raises Python exceptions with the messages of the command line, naming the key,
item or index."""

import numpy as np
import pytest

import rigidity


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: rigidity.framework([[0, 0], [1, 0]], [[0, 5]]), "key `edges[0][1]`: position index 5 is out of range"),
        (lambda: rigidity.framework([[0, 0], [1, 0]], [[0, -1]]), "edges[0]: a point index, got -1"),
        (lambda: rigidity.framework([[0, 0, 0, 0]], []), "points have 2 or 3 coordinates"),
        (lambda: rigidity.framework([[0, 0], [np.nan, 0]], [[0, 1]]), "positions"),
        (lambda: rigidity.framework([[0, 0], [1, 0]], [[0, 1]], lengths=[1, 2]), "lengths"),
        (lambda: rigidity.framework([[0, 0], [1, 0]], [[0, 1]], pinned=[3]), "pinned"),
        (lambda: rigidity.spring_network(cells=20, seed=1, l0=-1), "l0 must be a finite number, not negative"),
        (lambda: rigidity.spring_network(cells=20, seed=1, l0=float("nan")), "l0 must be a finite number"),
        (lambda: rigidity.vertex_model(cells=20, seed=1, p0=float("inf")), "p0 must be a finite number"),
        (lambda: rigidity.from_json("{"), "malformed JSON at line 1"),
        (lambda: rigidity.from_json('{"format": "rigidity/1", "kind": "bogus"}'), "key `kind`"),
        (lambda: rigidity.custom("fn f(a: Point) -> f64 { foo(a) }", [[0, 0]], [{"function": "f", "stencils": [[0]]}]), "line 1, column"),
        (lambda: rigidity.custom("fn f(a: Point, b: Point) -> f64 { norm(b - a) }", [[0, 0], [1, 0]], [{"function": "f", "stencils": [[0]]}]), "key `constraints[0].stencils[0]`"),
    ],
)
def test_bad_input_is_a_value_error_naming_the_item(call, message):
    with pytest.raises(ValueError) as e:
        call()
    assert isinstance(e.value, rigidity.RigidityError)
    assert message in str(e.value)


def test_bad_options():
    m = rigidity.framework([[0, 0], [1, 0], [0, 1]], [[0, 1], [1, 2], [2, 0]])
    with pytest.raises(rigidity.RigidityError, match="method"):
        m.analyze(method="fast")
    for z in [float("nan"), -1.0, 0.0]:
        with pytest.raises(rigidity.RigidityError, match="zero_tol must be a finite positive number"):
            m.analyze(zero_tol=z)
        with pytest.raises(rigidity.RigidityError, match="zero_tol_relative must be a finite"):
            m.analyze(zero_tol_relative=z)
    with pytest.raises(rigidity.RigidityError, match="handover must be positive"):
        m.minimize(handover=-1.0)
    with pytest.raises(rigidity.RigidityError, match="stride"):
        m.check_derivatives(stride=0)
    with pytest.raises(rigidity.RigidityError, match=r"expected an array of shape \(3, 2\)"):
        m.positions = np.zeros((2, 2))
    with pytest.raises(rigidity.RigidityError, match="one per dof"):
        m.per_point(np.zeros(2))


def test_files():
    with pytest.raises(OSError, match="no-such-file.json"):
        rigidity.load("no-such-file.json")
    m = rigidity.framework([[0, 0], [1, 0]], [[0, 1]])
    with pytest.raises(OSError):
        m.save("/no-such-directory/m.json")


def test_a_model_with_a_bad_state_is_refused_where_it_is_used():
    # Two points at one place: the bar between them has no derivative.
    m = rigidity.framework([[0, 0], [0, 0]], [[0, 1]], lengths=[1.0])
    with pytest.raises(rigidity.RigidityError, match="bar"):
        m.analyze(progress=False)
