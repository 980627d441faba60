"""Energetic rigidity from Python: exact first and second derivatives of constraints f_a(x), and
from them everything needed to decide whether a material is rigid.

For constraints f_a(x) (a = 1..M) over N_dof degrees of freedom with energy E = sum_a f_a^2 / 2:

- the rigidity matrix R_ai = df_a/dx_i, whose null space holds the linear zero modes (N0 of them,
  the trivial motions among them) and whose left null space the states of self stress (N_s);
  N_dof - M = N0 - N_s (Maxwell-Calladine);
- the Hessian H = R^T R + P with the prestress matrix P = sum_a f_a d2f_a/dx dx;
- the second-order test (Eq. 5 of "Energetic rigidity II", Damavandi, Hagh, Santangelo,
  Manning): a flex u is blocked at second order when sum_a S_a u^T d2f_a u != 0 for some self
  stress S; prestress stable when some combination of the forms is positive definite on the
  flexes, with a certificate, or not second-order rigid, with a witness;
- the energetic case (1, 2A, 2B, 2C), the shear modulus G = (1/V)(d2E/dgamma2 - b^T H^+ b) and
  the pressure p in a periodic box, the spectra of H, R^T R and P.

Build a model, then work on it::

    import rigidity
    m = rigidity.spring_network(cells=100, seed=1, l0=0.55)
    m.minimize()
    report = m.analyze()
    print(report.second_order.verdict, report.shear_modulus)
    m.view().save("spring.html")   # the modes on the network, in a browser

Models: :func:`framework` (bars in 2D or 3D), :func:`spring_network`, :func:`vertex_model`,
:func:`voronoi_model`, :func:`jammed_disks`, :func:`custom` (constraints in the constraint language, compiled at run
time), :func:`load` / :meth:`Model.save` (the ``rigidity/1`` files of the ``rigidity`` command).
Errors are :class:`RigidityError` (a ``ValueError``) with the message the command line gives,
naming the key, item or index at fault; a file that cannot be read or written is an ``OSError``.
"""

from __future__ import annotations

import dataclasses
import json
import typing
from dataclasses import dataclass, field
from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _native
from ._native import RigidityError

__all__ = [
    "Model",
    "Report",
    "Assembly",
    "Minimization",
    "DerivativeCheck",
    "View",
    "RigidityError",
    "framework",
    "spring_network",
    "vertex_model",
    "voronoi_model",
    "jammed_disks",
    "custom",
    "load",
    "from_json",
    "from_dict",
]

ArrayLike = Union[np.ndarray, Sequence[Sequence[float]]]


# --- the report, rigidity-report/1 (docs/FORMAT.md), key for key ---------------------------------


@dataclass(frozen=True)
class ZeroModes:
    """``zero_modes``: the zero counts."""

    rigidity: int
    """N0, zero modes of R (the linear flexes, trivial motions included)."""
    self_stresses: int
    """N_s, states of self stress (the left null space of R)."""
    trivial: int
    """The model's trivial motions (rigid translations and rotations)."""
    nontrivial: int
    """m = N0 less the trivial motions."""
    hessian: Optional[int]
    """Zero eigenvalues of H, where every one was computed."""
    gram: Optional[int]
    """Zero eigenvalues of R^T R."""
    prestress: Optional[int]
    """Zero eigenvalues of P, where every one was computed."""
    prestress_relative: Optional[int]
    """Zero eigenvalues of P against its own scale."""


@dataclass(frozen=True)
class MaxwellCalladine:
    """``maxwell_calladine``: N_dof - M = N0 - N_s."""

    holds: bool
    n_dof_minus_m: int
    n0_minus_ns: int


@dataclass(frozen=True)
class Gap:
    """A zero count and the gap that separates its zeros from the rest of the spectrum."""

    count: int
    largest_zero: Optional[float]
    smallest_nonzero: Optional[float]
    gap: Optional[float]
    """smallest_nonzero / largest_zero."""
    gap_infinite: bool
    """The zeros are exact."""
    clear: bool
    """The gap is at least the clear ratio."""
    bracketed: bool
    """Counted by inertia (LDL^T pivot signs): largest_zero and smallest_nonzero are bounds."""


@dataclass(frozen=True)
class Tolerances:
    """``tolerances``: the thresholds, and each count's gap."""

    zero: float
    zero_relative: Optional[float]
    """The relative threshold `zero` came from (times R^T R's largest eigenvalue), if given."""
    clear_gap_ratio: float
    unstressed: float
    vanishing_prestress: float
    second_order_form: float
    eigensolver: Optional[str]
    eigensolver_residual: Optional[float]
    rigidity: Gap
    self_stresses: Gap
    hessian: Optional[Gap]
    gram: Optional[Gap]
    prestress: Optional[Gap]


@dataclass(frozen=True)
class ShearParts:
    """``shear_modulus_parts``: G = affine - relaxation."""

    affine: Optional[float]
    """(1/V) d2E/dgamma2 at fixed positions: the shear enters through the periodic images only
    (not the affine modulus, in which every point moves with the shear)."""
    relaxation: Optional[float]
    """(1/V) b^T H^+ b, b = d2E/dgamma dx."""
    modes: Optional[int]
    regularised: bool


@dataclass(frozen=True)
class BelowShift:
    """An exact count of eigenvalues below a shift (an LDL^T inertia)."""

    shift: float
    count: int


@dataclass(frozen=True)
class LowestEigenvalues:
    """``lowest_eigenvalues``: the lowest eigenvalues of H and P."""

    hessian: List[float]
    hessian_all: Optional[List[float]]
    hessian_residuals: Optional[List[float]]
    prestress: Optional[List[float]]
    prestress_min: Optional[float]
    prestress_negative: Optional[int]
    prestress_below_shift: Optional[BelowShift]


@dataclass(frozen=True)
class Certificate:
    """Prestress stability proved: sum_I c_I Q_I is positive definite on the flexes."""

    stress: List[float]
    """The stress sum_I c_I S_I over the constraints."""
    min_eigenvalue: float


@dataclass(frozen=True)
class Witness:
    """A nontrivial flex u with u^T Q_I u = 0 for every self stress I."""

    mode: List[float]
    """u over the dofs."""
    relative_residual: float
    participation_ratio: Optional[float] = None
    """(sum_p |u_p|^2)^2 / (n sum_p |u_p|^4) over the n points: 1 spread evenly, 1/n on one."""
    points_holding_half: Optional[int] = None
    """The fewest points holding half of sum_p |u_p|^2."""


@dataclass(frozen=True)
class Homotopy:
    """All zeros of m - 1 combinations of the forms, each certified by Smale's alpha test."""

    paths: int
    """2^(m-1), the combinations' Bezout number."""
    certified: int
    """Distinct certified zeros found (all of them when equal to ``paths``)."""
    real: int
    runs: int
    max_alpha: float
    """The largest alpha among the certified zeros (the test needs < 0.1577)."""


@dataclass(frozen=True)
class SecondOrder:
    """``second_order``: the test of Eq. 5."""

    verdict: str
    """first-order-rigid, prestress-stable, second-order-rigid, not-second-order-rigid, ..."""
    exact: bool
    zero_modes: int
    self_stresses: int
    independent_forms: Optional[int]
    best_min_eigenvalue: Optional[float]
    certificate: Optional[Certificate]
    dual_bound: Optional[float]
    """No positive definite combination: no unit combination has lambda_min above this
    (relative), by a density matrix X on the zero modes with |(tr Q_I X)_I| equal to it."""
    dual_rank: Optional[int]
    """The rank of that X (1: X = u u^T, u a common zero)."""
    homotopy: Optional[Homotopy]
    """Three or more forms: the certified homotopy's counts."""
    witness: Optional[Witness]
    improper_rows: Optional[List[int]]
    """One-sided rows on which the certificate's stress is negative (empty: proper)."""
    proper_bound: Optional[float]
    """Two or more stresses, the best combination improper: no proper combination has lambda_min
    above this (relative); a proper positive definite one, where found, is the certificate."""
    method: str
    """How the verdict was reached: no-zero-modes, no-forms, definite-combination, finsler,
    one-form, two-zero-modes, calabi, dual-certificate, homotopy, common-zero-search,
    hessian-zero-mode, not-attempted."""
    note: str


@dataclass(frozen=True)
class CaseInputs:
    """``energetic_case_inputs``: what the energetic case was decided from."""

    max_residual: Optional[float]
    prestress_ratio: Optional[float]
    prestress_min: Optional[float]


@dataclass(frozen=True)
class Inertia:
    """P's inertia on the nontrivial flexes."""

    positive: int
    zero: int
    negative: int


@dataclass(frozen=True)
class EnergeticRigidity:
    """``energetic_rigidity``: the order at which the energy rises."""

    order: str
    exponent: Optional[float] = None
    modes_probed: Optional[int] = None
    reason: Optional[str] = None


def _hints(cls: type) -> Dict[str, Any]:
    return typing.get_type_hints(cls, globalns=globals())


def _build(tp: Any, value: Any) -> Any:
    """A value of type `tp` from its JSON form (records become their dataclass)."""
    if value is None:
        return None
    origin = typing.get_origin(tp)
    if origin is Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return _build(args[0], value)
    if dataclasses.is_dataclass(tp):
        hints = _hints(tp)
        known = {f.name for f in dataclasses.fields(tp)}
        unknown = set(value) - known
        if unknown:
            raise RigidityError(f"report: keys {sorted(unknown)} are not in {tp.__name__}")
        return tp(**{k: _build(hints[k], v) for k, v in value.items()})
    if tp is float:
        return float(value)
    return value


@dataclass(frozen=True)
class Report:
    """The analysis report, ``rigidity-report/1``: every key of ``rigidity analyze --json`` as a
    typed attribute (``None`` where the method does not compute it), and the arrays behind it.

    ``zero_modes_basis`` (N_dof x m, the nontrivial linear zero modes), ``self_stress_basis``
    (M x N_s) and ``trivial_basis`` come from the dense method (``None`` from the sparse one);
    :meth:`Model.per_point` turns a dof vector into one row per point.
    """

    format: str
    method: str
    kind: str
    n_dof: int
    n_constraints: int
    rattlers: List[int]
    inactive_constraints: List[int]
    """Constraints set apart (every point pinned, or one-sided and slack): not in M or N_s."""
    energy: Optional[float]
    max_force: Optional[float]
    max_residual: Optional[float]
    zero_modes: ZeroModes
    maxwell_calladine: MaxwellCalladine
    tolerances: Tolerances
    shear_modulus: Optional[float]
    shear_modulus_parts: Optional[ShearParts]
    pressure: Optional[float]
    lowest_eigenvalues: LowestEigenvalues
    self_stress_positive: Optional[bool]
    second_order: SecondOrder
    energetic_case: str
    energetic_case_inputs: CaseInputs
    prestress_inertia_on_zero_modes: Optional[Inertia]
    energetic_rigidity: Optional[EnergeticRigidity]
    stressed_floppy_constraints: Optional[List[int]]
    flags: List[str]
    # The arrays and text beside the report's keys.
    summary: str = field(default="", repr=False, compare=False)
    """The summary ``rigidity analyze`` prints."""
    residuals: Optional[np.ndarray] = field(default=None, repr=False, compare=False)
    """f_a at the analysed state."""
    hessian_spectrum: Optional[np.ndarray] = field(default=None, repr=False, compare=False)
    """H's eigenvalues (all of them dense, the lowest computed sparse)."""
    prestress_spectrum: Optional[np.ndarray] = field(default=None, repr=False, compare=False)
    gram_spectrum: Optional[np.ndarray] = field(default=None, repr=False, compare=False)
    zero_modes_basis: Optional[np.ndarray] = field(default=None, repr=False, compare=False)
    self_stress_basis: Optional[np.ndarray] = field(default=None, repr=False, compare=False)
    trivial_basis: Optional[np.ndarray] = field(default=None, repr=False, compare=False)
    _json: str = field(default="", repr=False, compare=False)

    @classmethod
    def _from_native(cls, out: Dict[str, Any]) -> "Report":
        text = out["report_json"]
        doc = json.loads(text)
        hints = _hints(cls)
        keys = [f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING]
        if set(doc) != set(keys):
            raise RigidityError(f"report: keys {sorted(set(doc) ^ set(keys))} differ from rigidity-report/1's")
        return cls(
            **{k: _build(hints[k], doc[k]) for k in keys},
            summary=out["summary"],
            residuals=out["residuals"],
            hessian_spectrum=out["hessian_spectrum"],
            prestress_spectrum=out["prestress_spectrum"],
            gram_spectrum=out.get("gram_spectrum"),
            zero_modes_basis=out.get("zero_modes"),
            self_stress_basis=out.get("self_stresses"),
            trivial_basis=out.get("trivial_motions"),
            _json=text,
        )

    def to_json(self) -> str:
        """The report as JSON text, byte for byte what ``rigidity analyze --json`` prints."""
        return self._json

    def to_dict(self) -> Dict[str, Any]:
        """The report as a dict of its JSON keys."""
        return json.loads(self._json)

    def __str__(self) -> str:
        return self.summary


# --- the other results -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Assembly:
    """E, f, dE/dx and the global matrices at the current positions, as scipy.sparse arrays:
    R (M x N_dof), R^T R, P = sum_a f_a d2f_a and H = R^T R + P (N_dof x N_dof)."""

    energy: float
    residuals: np.ndarray
    gradient: np.ndarray
    rigidity: Any
    gram: Any
    prestress: Any
    hessian: Any


@dataclass(frozen=True)
class Minimization:
    """What :meth:`Model.minimize` did."""

    energy: float
    max_force: float
    fire_steps: int
    newton_steps: int
    converged: bool
    precision_limited: bool
    seconds: float
    t1_transitions: Optional[int] = None


@dataclass(frozen=True)
class DerivativeCheck:
    """Finite differences against the exact derivatives: one row per constraint family (and the
    assembled energy), each the worst normwise relative error of the gradient and the Hessian."""

    rows: List[Dict[str, Any]]
    tol: float

    @property
    def worst(self) -> float:
        return max((r["worst"] for r in self.rows), default=0.0)

    @property
    def ok(self) -> bool:
        """Every derivative agrees with finite differences to `tol`."""
        return self.worst <= self.tol

    def __str__(self) -> str:
        lines = [f"{'family':24} {'checked':>7} {'gradient':>10} {'Hessian':>10}"]
        fmt = lambda e: "-" if e is None else f"{e:.1e}"  # noqa: E731
        for r in self.rows:
            lines.append(f"{r['family']:24} {r['checked']:>7} {fmt(r['gradient']):>10} {fmt(r['hessian']):>10}")
        return "\n".join(lines)


@dataclass(frozen=True)
class View:
    """The page of ``rigidity view``: one self-contained HTML document that draws the model,
    colours its constraints by the residuals and self stresses, and animates its modes. Shown
    inline by Jupyter (in an isolated frame); `save` writes it."""

    html: str

    def save(self, path: Union[str, PathLike]) -> None:
        """Write the page to `path`."""
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.html)

    def _repr_html_(self) -> str:
        import html as _html

        return (
            '<iframe style="width:100%;height:560px;border:1px solid #ddd" '
            f'srcdoc="{_html.escape(self.html, quote=True)}"></iframe>'
        )


def _sparse(parts: Dict[str, Any]) -> Any:
    from scipy import sparse

    m = sparse.csc_array((parts["data"], parts["indices"], parts["indptr"]), shape=parts["shape"])
    return m.tocsr()


# --- the model -------------------------------------------------------------------------------------


class Model:
    """A configuration (``rigidity/1``: positions, constraints, parameters, box) and the work done on
    it. Built by :func:`framework`, :func:`spring_network`, :func:`vertex_model`,
    :func:`jammed_disks`, :func:`custom` or :func:`load`."""

    def __init__(self, native: "_native.Model") -> None:
        self._m = native

    # Properties.
    @property
    def kind(self) -> str:
        """"framework", "spring", "vertex", "disks" or "model"."""
        return self._m.kind

    @property
    def dim(self) -> int:
        """Coordinates per point (2 or 3)."""
        return self._m.dim

    @property
    def n_points(self) -> int:
        return self._m.n_points

    @property
    def positions(self) -> np.ndarray:
        """The points, an (n_points, dim) array (a copy; assign a new array to move them)."""
        return self._m.positions

    @positions.setter
    def positions(self, x: ArrayLike) -> None:
        self._m.positions = np.ascontiguousarray(x, dtype=np.float64)

    @property
    def params(self) -> Dict[str, Any]:
        """The model's parameters."""
        return json.loads(self._m.params_json())

    @property
    def metadata(self) -> Dict[str, Any]:
        """The file's extra keys (preparation, minimization, ...)."""
        return json.loads(self._m.metadata_json())

    @property
    def n_dof(self) -> int:
        """Degrees of freedom (free coordinates)."""
        return self._m.size()[0]

    @property
    def n_constraints(self) -> int:
        """M, the constraints."""
        return self._m.size()[1]

    def __repr__(self) -> str:
        return f"<rigidity.Model {self.kind}: {self.n_points} points in {self.dim}D>"

    # Files.
    def save(self, path: Union[str, PathLike]) -> None:
        """Write the configuration (``rigidity/1``) to `path`, as the command line's ``-o``."""
        self._m.save(str(path))

    def to_json(self) -> str:
        return self._m.to_json()

    def to_dict(self) -> Dict[str, Any]:
        return json.loads(self._m.to_json())

    # Work.
    def minimize(
        self,
        fire_only: bool = False,
        handover: Optional[float] = None,
        fire_steps: Optional[int] = None,
        progress: bool = True,
    ) -> Minimization:
        """Minimise E in place: FIRE (the paper's, force cutoff 1e-12), then damped Newton steps
        with the exact Hessian to the limit of double precision (a vertex model with T1
        transitions, disks with a neighbour list). Progress goes to ``sys.stderr``; Ctrl-C stops
        it with the positions reached kept (``KeyboardInterrupt`` is raised)."""
        d = self._m.minimize(fire_only, handover, fire_steps, progress)
        return Minimization(**d)

    def assemble(self) -> Assembly:
        """E, the residuals f, dE/dx = R^T f, and R, R^T R, P, H as ``scipy.sparse.csr_array``."""
        d = self._m.assemble()
        return Assembly(
            energy=d["energy"],
            residuals=d["residuals"],
            gradient=d["gradient"],
            rigidity=_sparse(d["rigidity"]),
            gram=_sparse(d["gram"]),
            prestress=_sparse(d["prestress"]),
            hessian=_sparse(d["hessian"]),
        )

    def analyze(
        self,
        method: str = "auto",
        zero_tol: float = 1e-10,
        lowest: Optional[int] = None,
        lowest_prestress: Optional[int] = None,
        progress: bool = True,
        zero_tol_relative: Optional[float] = None,
    ) -> Report:
        """The analysis of ``rigidity analyze``: zero modes, self stresses, the second-order test,
        the energetic case, G and p, the spectra. `method` is "dense", "sparse" (partial spectra,
        for large systems) or "auto" (by size and memory). |lambda| < `zero_tol` is a zero
        eigenvalue; `zero_tol_relative`, if given, replaces it by that fraction of the largest
        eigenvalue of R^T R (for stiff or heavily duplicated constraints)."""
        out = self._m.analyze(
            method, zero_tol, lowest, lowest_prestress, progress, zero_tol_relative
        )
        return Report._from_native(out)

    def view(
        self,
        method: str = "auto",
        report: Optional[Union["Report", str]] = None,
        modes: int = 8,
        stresses: int = 4,
        title: str = "rigidity",
        progress: bool = True,
    ) -> View:
        """The page of ``rigidity view``: the analysis run with `method` (its zero modes, lowest
        Hessian modes, second-order witness and self stresses), or a `report` shown instead (a
        Report, or ``rigidity analyze --json``'s text). At most `modes` zero modes and `modes`
        Hessian modes, and `stresses` self stresses, are stored (as float32); the analysis's slow
        stages are shown on ``sys.stderr`` unless `progress` is False."""
        text = report.to_json() if isinstance(report, Report) else report
        return View(self._m.view(method, text, modes, stresses, title, progress))

    def check_derivatives(self, stride: int = 1, tol: float = 1e-6) -> DerivativeCheck:
        """Compare every constraint family's exact gradient and Hessian (and the assembled
        energy's, up to 600 dofs) with central finite differences (``rigidity check``)."""
        return DerivativeCheck(rows=list(self._m.check_derivatives(stride)), tol=tol)

    def dof_coordinates(self) -> np.ndarray:
        """Entry d: the index into the flattened positions of degree of freedom d."""
        return self._m.dof_coordinates()

    def per_point(self, vector: ArrayLike) -> np.ndarray:
        """A vector over the dofs (a zero mode, a witness) as an (n_points, dim) array, zero at
        pinned coordinates."""
        v = np.asarray(vector, dtype=np.float64)
        idx = self.dof_coordinates()
        if v.shape != idx.shape:
            raise RigidityError(f"vector: {idx.size} entries (one per dof), got shape {v.shape}")
        out = np.zeros(self.n_points * self.dim)
        out[idx] = v
        return out.reshape(self.n_points, self.dim)


# --- constructors ----------------------------------------------------------------------------------


def framework(
    positions: ArrayLike,
    edges: ArrayLike,
    pinned: Optional[Sequence[int]] = None,
    lengths: Optional[Sequence[float]] = None,
) -> Model:
    """A bar framework, f_a = |x_j - x_i| - L_a, in 2D or 3D with a free boundary.

    `positions` is an (n, 2) or (n, 3) array, `edges` an (m, 2) array of point indices,
    `lengths` the rest lengths (default: the lengths at `positions`, an unstressed framework),
    `pinned` the points held fixed. The trivial motions are the rigid motions that move no
    pinned point."""
    x = np.ascontiguousarray(positions, dtype=np.float64)
    if x.ndim != 2:
        raise RigidityError(f"positions: an (n, 2) or (n, 3) array, got {x.ndim} dimensions")
    e = np.ascontiguousarray(edges, dtype=np.int64).reshape(-1, 2) if len(edges) else np.zeros((0, 2), np.int64)
    pins = None if pinned is None else [int(p) for p in pinned]
    ls = None if lengths is None else np.ascontiguousarray(lengths, dtype=np.float64)
    return Model(_native.Model.framework(x, e, pins, ls))


def spring_network(cells: int, seed: int, l0: float = 0.61, k_l: float = 2.0, relax: int = 5) -> Model:
    """A spring network on the edges of a periodic Voronoi tessellation of `cells` random points
    relaxed by `relax` Lloyd steps: 2 cells vertices, 3 cells springs, E = k_l sum (L - l0)^2,
    unminimised (``rigidity generate spring``)."""
    return Model(_native.Model.spring_network(cells, seed, l0, k_l, relax))


def vertex_model(
    cells: int, seed: int, p0: float, k_a: float = 1.0, k_p: float = 1.0, a0: float = 1.0, relax: int = 5
) -> Model:
    """A vertex model on the cells of a periodic Voronoi tessellation,
    E = sum_i [k_a (A_i - a0)^2 + k_p (P_i - p0)^2], unminimised (``rigidity generate vertex``)."""
    return Model(_native.Model.vertex_model(cells, seed, p0, k_a, k_p, a0, relax))


def voronoi_model(
    cells: int,
    seed: int,
    p0: float,
    k_a: float = 1.0,
    k_p: float = 1.0,
    a0: float = 1.0,
    relax: int = 5,
    spv_steps: int = 0,
) -> Model:
    """A Voronoi (SPV) model: the degrees of freedom are `cells` random cell centres (relaxed by
    `relax` Lloyd steps, then `spv_steps` steps of self-propelled Voronoi dynamics), each cell the
    Voronoi cell of its centre, E = sum_i [k_a (A_i - a0)^2 + k_p (P_i - p0)^2], unminimised
    (``rigidity generate voronoi``). ``minimize`` follows the Delaunay flips."""
    return Model(_native.Model.voronoi_model(cells, seed, p0, k_a, k_p, a0, relax, spv_steps))


def jammed_disks(n: int, seed: int, polydispersity: float = 0.2) -> Model:
    """`n` soft disks jammed by the paper's protocol (``rigidity generate disks``)."""
    return Model(_native.Model.jammed_disks(n, seed, polydispersity))


def custom(
    source: Union[str, Sequence[str]],
    positions: ArrayLike,
    constraints: Sequence[Dict[str, Any]],
    parameters: Optional[Dict[str, float]] = None,
    pinned: Optional[Sequence[int]] = None,
    box: Optional[Dict[str, float]] = None,
    trivial: Optional[str] = None,
) -> Model:
    """Constraints of your own, in the constraint language, compiled at run time with exact first
    and second derivatives (kind ``model`` of docs/FORMAT.md).

    `source` holds functions such as ``fn bar(a: Point, b: Point, #[param] l0: f64) -> f64
    { norm(b - a) - l0 }``; each entry of `constraints` is ``{"function": name, "stencils":
    [...], "params": {...}}`` with one stencil per constraint (point indices, in a box ``[i, sx,
    sy]`` or in a 3D box ``[i, sx, sy, sz]``, polygons as lists of them). `box` is ``{"lx": ..,
    "ly": .., "gamma": 0}`` for a periodic box, with ``"lz"`` for a 3D one (3D positions);
    `trivial` is "euclidean", "translations" or "none" (default by the boundary).
    """

    def plain(v: Any) -> Any:
        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, (np.integer,)):
            return int(v)
        if isinstance(v, (np.floating,)):
            return float(v)
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v

    doc: Dict[str, Any] = {
        "format": "rigidity/1",
        "kind": "model",
        "source": source if isinstance(source, str) else list(source),
        "positions": plain(np.asarray(positions, dtype=np.float64)),
        "constraints": plain(list(constraints)),
    }
    if parameters is not None:
        doc["parameters"] = plain(parameters)
    if pinned is not None:
        doc["pinned"] = plain(list(pinned))
    if box is not None:
        doc["box"] = plain(box)
    if trivial is not None:
        doc["trivial"] = trivial
    return from_dict(doc)


def load(path: Union[str, PathLike]) -> Model:
    """Read a ``rigidity/1`` configuration file (as written by the ``rigidity`` command)."""
    return Model(_native.Model.load(str(path)))


def from_json(text: str) -> Model:
    """A model from ``rigidity/1`` JSON text."""
    return Model(_native.Model.from_json(text))


def from_dict(doc: Dict[str, Any]) -> Model:
    """A model from a ``rigidity/1`` document as a dict."""
    return from_json(json.dumps(doc, allow_nan=True))
