"""Frameworks with known verdicts, numpy and scipy.sparse round trips, and the exact identities
between the assembled matrices."""

import numpy as np
import pytest

import rigidity

SQUARE = [[0, 0], [1, 0], [1, 1], [0, 1]]
RING = [[0, 1], [1, 2], [2, 3], [3, 0]]


def _octahedron():
    x = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    edges = [(i, j) for i in range(6) for j in range(i + 1, 6) if np.linalg.norm(x[i] + x[j]) > 1e-9]
    return x, edges


# (name, positions, edges, pinned, N0, N_s, nontrivial m, verdict)
TABLE = [
    ("triangle", [[0, 0], [1, 0], [0.3, 0.8]], [[0, 1], [1, 2], [2, 0]], None, 3, 0, 0, "first-order-rigid"),
    ("square", SQUARE, RING, None, 4, 0, 1, "not-second-order-rigid"),
    ("braced square", SQUARE, RING + [[0, 2]], None, 3, 0, 0, "first-order-rigid"),
    ("doubly braced square", SQUARE, RING + [[0, 2], [1, 3]], None, 3, 1, 0, "first-order-rigid"),
    # Two collinear bars between pinned ends: the middle point's transverse flex is blocked at
    # second order by the self stress along the line (prestress stability, Connelly).
    ("collinear bars", [[0, 0], [1, 0], [2, 0]], [[0, 1], [1, 2]], [0, 2], 1, 1, 1, "prestress-stable"),
]


@pytest.mark.parametrize("row", TABLE, ids=[r[0] for r in TABLE])
def test_framework_verdicts(row):
    _, x, e, pinned, n0, ns, m, verdict = row
    r = rigidity.framework(x, e, pinned=pinned).analyze(progress=False)
    assert (r.zero_modes.rigidity, r.zero_modes.self_stresses, r.zero_modes.nontrivial) == (n0, ns, m)
    assert r.maxwell_calladine.holds
    assert r.second_order.verdict == verdict


def test_octahedron_in_3d_is_first_order_rigid():
    x, e = _octahedron()
    m = rigidity.framework(x, e)
    assert m.dim == 3 and m.n_dof == 18 and m.n_constraints == 12
    r = m.analyze(progress=False)
    assert r.zero_modes.trivial == 6
    assert (r.zero_modes.rigidity, r.zero_modes.nontrivial) == (6, 0)
    assert r.second_order.verdict == "first-order-rigid"


def test_zero_modes_and_self_stresses_are_null_spaces_of_r():
    m = rigidity.framework(SQUARE, RING + [[0, 2], [1, 3]], lengths=[1, 1, 1, 1, 1.4, 1.4])
    a = m.assemble()
    r = m.analyze(method="dense", progress=False)
    R = a.rigidity.toarray()
    assert r.self_stress_basis.shape == (6, 1)
    assert np.abs(R.T @ r.self_stress_basis).max() < 1e-12
    assert np.abs(R @ r.trivial_basis).max() < 1e-12
    # The square pulled in along both diagonals: every bar carries the one self stress.
    s = r.self_stress_basis[:, 0]
    assert np.all(np.abs(s) > 0.1)


def test_assembled_matrices_obey_their_identities():
    m = rigidity.spring_network(cells=20, seed=5, l0=0.5)
    a = m.assemble()
    R, G, P, H = a.rigidity, a.gram, a.prestress, a.hessian
    n = m.n_dof
    assert R.shape == (m.n_constraints, n) and H.shape == (n, n)
    scale = abs(H).max()
    assert abs(G - R.T @ R).max() <= 1e-14 * scale
    assert abs(H - G - P).max() <= 1e-14 * scale
    assert abs(H - H.T).max() <= 1e-14 * scale
    assert np.allclose(a.gradient, R.T @ a.residuals, rtol=0, atol=1e-14 * np.abs(a.gradient).max())
    assert a.energy == pytest.approx(0.5 * a.residuals @ a.residuals, rel=1e-14)


def test_hessian_against_finite_differences_of_the_gradient():
    m = rigidity.spring_network(cells=10, seed=2, l0=0.5)
    x0 = m.positions.copy()
    h = 1e-6
    H = m.assemble().hessian.toarray()
    for d in [0, 7, 19]:
        xp, xm = x0.copy().ravel(), x0.copy().ravel()
        xp[d] += h
        xm[d] -= h
        m.positions = xp.reshape(x0.shape)
        gp = m.assemble().gradient
        m.positions = xm.reshape(x0.shape)
        gm = m.assemble().gradient
        col = (gp - gm) / (2 * h)
        assert np.abs(col - H[:, d]).max() <= 1e-7 * np.abs(H).max()
    m.positions = x0
    assert m.check_derivatives().ok


def test_positions_round_trip_and_per_point():
    x = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    m = rigidity.framework(x, RING, pinned=[0])
    assert np.array_equal(m.positions, x)
    m.positions = x + 0.25
    assert np.array_equal(m.positions, x + 0.25)
    r = m.analyze(progress=False)
    assert m.n_dof == 6
    assert list(m.dof_coordinates()) == [2, 3, 4, 5, 6, 7]
    u = m.per_point(r.zero_modes_basis[:, 0])
    assert u.shape == (4, 2) and np.all(u[0] == 0)


def test_save_and_load(tmp_path):
    m = rigidity.framework(SQUARE, RING + [[0, 2]])
    m.save(tmp_path / "f.json")
    back = rigidity.load(tmp_path / "f.json")
    assert back.to_dict() == m.to_dict()
    assert back.kind == "framework" and back.n_points == 4


def test_custom_constraints_agree_with_the_built_in_framework():
    src = "fn bar(a: Point, b: Point, #[param] l0: f64) -> f64 { norm(b - a) - l0 }"
    x = np.array([[0, 0], [1, 0], [1.1, 0.9], [-0.1, 1.0]])
    edges = RING + [[0, 2]]
    lengths = [1.0, 0.95, 1.2, 1.05, 1.3]
    mine = rigidity.custom(src, x, [{"function": "bar", "stencils": edges, "params": {"l0": lengths}}])
    built = rigidity.framework(x, edges, lengths=lengths)
    a, b = mine.assemble(), built.assemble()
    assert a.energy == pytest.approx(b.energy, rel=1e-14)
    assert abs(a.hessian - b.hessian).max() <= 1e-14 * abs(b.hessian).max()
    ra, rb = mine.analyze(progress=False), built.analyze(progress=False)
    assert ra.second_order.verdict == rb.second_order.verdict
    assert ra.zero_modes == rb.zero_modes
    assert mine.check_derivatives().ok


def test_a_relative_zero_tolerance_counts_heavily_duplicated_bars_right():
    # K4 with every bar 3000 times: R^T R's scale is ~3000, its rounding above the absolute 1e-10
    # of tiny frameworks only when far heavier; the relative tolerance follows the scale and
    # gives the exact counts N0 = 3, N_s = 6 * 3000 - 5.
    x = np.array([[0.0, 0.0], [1.0, 0.1], [0.9, 1.2], [-0.1, 0.8]])
    edges = [(i, j) for _ in range(3000) for i in range(4) for j in range(i + 1, 4)]
    report = rigidity.framework(x, edges).analyze(method="dense", zero_tol_relative=1e-12)
    assert (report.zero_modes.rigidity, report.zero_modes.self_stresses) == (3, 6 * 3000 - 5)
    tol = report.tolerances
    assert tol.zero_relative == 1e-12
    # 1e-12 of the largest eigenvalue, which lies between the stiffness of one copy and of all.
    assert 1e-12 * 3000 <= tol.zero <= 1e-12 * 4 * 6 * 3000
    assert report.second_order.verdict == "first-order-rigid"


def test_a_3d_box_of_springs_has_the_shear_modulus_of_its_face_diagonals():
    # A simple cubic lattice (2 x 2 x 2, spacing 1) with face diagonals of stiffness k2 = 0.5:
    # shear x += gamma y is affine on a Bravais lattice, G = C44 = k2 / a.
    n = 2
    idx = lambda x, y, z: (x % n) + n * ((y % n) + n * (z % n))
    sites = [(x, y, z) for z in range(n) for y in range(n) for x in range(n)]

    def bonds(dirs):
        out = []
        for (x, y, z) in sites:
            for d in dirs:
                X, Y, Z = x + d[0], y + d[1], z + d[2]
                out.append([[idx(x, y, z), 0, 0, 0], [idx(X, Y, Z), X // n, Y // n, Z // n]])
        return out

    src = "fn spring(a: Point3, b: Point3, #[param] l0: f64, #[param] k: f64) -> f64 { sqrt(k) * (norm(b - a) - l0) }"
    nn = [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    diag = [(1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1)]
    m = rigidity.custom(
        src,
        np.array(sites, float),
        [
            {"function": "spring", "stencils": bonds(nn), "params": {"l0": 1.0, "k": 1.0}},
            {"function": "spring", "stencils": bonds(diag), "params": {"l0": 2**0.5, "k": 0.5}},
        ],
        box={"lx": 2.0, "ly": 2.0, "lz": 2.0, "gamma": 0.0},
    )
    r = m.analyze(progress=False)
    assert r.shear_modulus == pytest.approx(0.5, abs=1e-12)
    assert (r.zero_modes.rigidity, r.zero_modes.trivial) == (3, 3)
    assert r.second_order.verdict == "first-order-rigid"
    assert m.to_dict()["box"]["lz"] == 2.0


def test_faces_in_space_as_polygon3_constraints():
    # A unit cube's six faces as Polygon3 areas (half the norm of the vector area) and its
    # twelve edges as bars: at rest every residual is 0, and every derivative checks out.
    x = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], float)
    faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    edges = [[i, j] for i in range(8) for j in range(i + 1, 8) if np.sum(np.abs(x[i] - x[j])) == 1]
    src = [
        "fn bar(a: Point3, b: Point3, #[param] l0: f64) -> f64 { norm(b - a) - l0 }",
        "fn face(p: Polygon3, #[param] a0: f64) -> f64 { norm(sum(k, cross(p[k], p[k + 1]))) / 2.0 - a0 }",
    ]
    m = rigidity.custom(
        "\n".join(src),
        x,
        [
            {"function": "bar", "stencils": edges, "params": {"l0": 1.0}},
            {"function": "face", "stencils": [[f] for f in faces], "params": {"a0": 1.0}},
        ],
    )
    a = m.assemble()
    assert len(edges) == 12 and a.residuals.shape == (18,)
    assert np.abs(a.residuals).max() < 1e-15
    assert m.check_derivatives().ok
    m.positions = x + 0.05 * np.sin(np.arange(24.0)).reshape(8, 3)
    assert m.check_derivatives().ok
