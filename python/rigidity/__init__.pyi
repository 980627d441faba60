"""Type stubs of the `rigidity` package: its public surface, with the type of every argument,
field and result, for type checkers and editors (PEP 561, with ``py.typed``). What each one means
is in the docstrings of ``rigidity/__init__.py``; ``tests/test_python_conventions.py`` checks that
this file and the package agree name for name and default for default."""

from dataclasses import dataclass
from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from ._native import RigidityError as RigidityError

__all__: List[str]
ArrayLike = Union[np.ndarray, Sequence[Sequence[float]]]



@dataclass(frozen=True)
class ZeroModes:
    rigidity: int
    self_stresses: int
    trivial: int
    nontrivial: int
    hessian: Optional[int]
    gram: Optional[int]
    prestress: Optional[int]
    prestress_relative: Optional[int]


@dataclass(frozen=True)
class MaxwellCalladine:
    holds: bool
    n_dof_minus_m: int
    n0_minus_ns: int


@dataclass(frozen=True)
class Gap:
    count: int
    largest_zero: Optional[float]
    smallest_nonzero: Optional[float]
    gap: Optional[float]
    gap_infinite: bool
    clear: bool
    bracketed: bool


@dataclass(frozen=True)
class Tolerances:
    zero: float
    zero_relative: Optional[float]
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
    affine: Optional[float]
    relaxation: Optional[float]
    modes: Optional[int]
    regularised: bool


@dataclass(frozen=True)
class BelowShift:
    shift: float
    count: int


@dataclass(frozen=True)
class LowestEigenvalues:
    hessian: List[float]
    hessian_all: Optional[List[float]]
    hessian_residuals: Optional[List[float]]
    prestress: Optional[List[float]]
    prestress_min: Optional[float]
    prestress_negative: Optional[int]
    prestress_below_shift: Optional[BelowShift]


@dataclass(frozen=True)
class Certificate:
    stress: List[float]
    min_eigenvalue: float


@dataclass(frozen=True)
class Witness:
    mode: List[float]
    relative_residual: float
    participation_ratio: Optional[float] = None
    points_holding_half: Optional[int] = None


@dataclass(frozen=True)
class Homotopy:
    paths: int
    certified: int
    real: int
    runs: int
    max_alpha: float


@dataclass(frozen=True)
class SecondOrder:
    verdict: str
    exact: bool
    zero_modes: int
    self_stresses: int
    independent_forms: Optional[int]
    best_min_eigenvalue: Optional[float]
    certificate: Optional[Certificate]
    dual_bound: Optional[float]
    dual_rank: Optional[int]
    homotopy: Optional[Homotopy]
    witness: Optional[Witness]
    improper_rows: Optional[List[int]]
    proper_bound: Optional[float]
    method: str
    note: str


@dataclass(frozen=True)
class CaseInputs:
    max_residual: Optional[float]
    prestress_ratio: Optional[float]
    prestress_min: Optional[float]


@dataclass(frozen=True)
class Inertia:
    positive: int
    zero: int
    negative: int


@dataclass(frozen=True)
class EnergeticRigidity:
    order: str
    exponent: Optional[float] = None
    modes_probed: Optional[int] = None
    reason: Optional[str] = None


@dataclass(frozen=True)
class Report:
    format: str
    method: str
    kind: str
    n_dof: int
    n_constraints: int
    rattlers: List[int]
    inactive_constraints: List[int]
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
    summary: str = ''
    residuals: Optional[np.ndarray] = None
    hessian_spectrum: Optional[np.ndarray] = None
    prestress_spectrum: Optional[np.ndarray] = None
    gram_spectrum: Optional[np.ndarray] = None
    zero_modes_basis: Optional[np.ndarray] = None
    self_stress_basis: Optional[np.ndarray] = None
    trivial_basis: Optional[np.ndarray] = None
    _json: str = ''
    def to_json(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def __str__(self) -> str: ...


@dataclass(frozen=True)
class Assembly:
    energy: float
    residuals: np.ndarray
    gradient: np.ndarray
    # scipy.sparse.csr_array each
    rigidity: Any
    gram: Any
    prestress: Any
    hessian: Any


@dataclass(frozen=True)
class Minimization:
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
    rows: List[Dict[str, Any]]
    tol: float
    @property
    def worst(self) -> float: ...
    @property
    def ok(self) -> bool: ...
    def __str__(self) -> str: ...


@dataclass(frozen=True)
class View:
    html: str
    def save(self, path: Union[str, PathLike]) -> None: ...


class Model:
    def __init__(self, native: '_native.Model') -> None: ...
    @property
    def kind(self) -> str: ...
    @property
    def dim(self) -> int: ...
    @property
    def n_points(self) -> int: ...
    @property
    def positions(self) -> np.ndarray: ...
    @positions.setter
    def positions(self, x: ArrayLike) -> None: ...
    @property
    def params(self) -> Dict[str, Any]: ...
    @property
    def metadata(self) -> Dict[str, Any]: ...
    @property
    def n_dof(self) -> int: ...
    @property
    def n_constraints(self) -> int: ...
    def __repr__(self) -> str: ...
    def save(self, path: Union[str, PathLike]) -> None: ...
    def to_json(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def minimize(self, fire_only: bool = False, handover: Optional[float] = None, fire_steps: Optional[int] = None, progress: bool = True) -> Minimization: ...
    def assemble(self) -> Assembly: ...
    def analyze(self, method: str = 'auto', zero_tol: float = 1e-10, lowest: Optional[int] = None, lowest_prestress: Optional[int] = None, progress: bool = True, zero_tol_relative: Optional[float] = None) -> Report: ...
    def view(self, method: str = 'auto', report: Optional[Union['Report', str]] = None, modes: int = 8, stresses: int = 4, title: str = 'rigidity', progress: bool = True) -> View: ...
    def check_derivatives(self, stride: int = 1, tol: float = 1e-06) -> DerivativeCheck: ...
    def dof_coordinates(self) -> np.ndarray: ...
    def per_point(self, vector: ArrayLike) -> np.ndarray: ...

def framework(positions: ArrayLike, edges: ArrayLike, pinned: Optional[Sequence[int]] = None, lengths: Optional[Sequence[float]] = None) -> Model: ...
def spring_network(cells: int, seed: int, l0: float = 0.61, k_l: float = 2.0, relax: int = 5) -> Model: ...
def vertex_model(cells: int, seed: int, p0: float, k_a: float = 1.0, k_p: float = 1.0, a0: float = 1.0, relax: int = 5) -> Model: ...
def voronoi_model(cells: int, seed: int, p0: float, k_a: float = 1.0, k_p: float = 1.0, a0: float = 1.0, relax: int = 5, spv_steps: int = 0) -> Model: ...
def jammed_disks(n: int, seed: int, polydispersity: float = 0.2) -> Model: ...
def custom(source: Union[str, Sequence[str]], positions: ArrayLike, constraints: Sequence[Dict[str, Any]], parameters: Optional[Dict[str, float]] = None, pinned: Optional[Sequence[int]] = None, box: Optional[Dict[str, float]] = None, trivial: Optional[str] = None) -> Model: ...
def load(path: Union[str, PathLike]) -> Model: ...
def from_json(text: str) -> Model: ...
def from_dict(doc: Dict[str, Any]) -> Model: ...
