# The compiled module (python/src/lib.rs). The public API is rigidity/__init__.py, which wraps it.
from os import PathLike
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

class RigidityError(ValueError): ...

class Model:
    @staticmethod
    def load(path: Union[str, PathLike]) -> Model: ...
    @staticmethod
    def from_json(text: str) -> Model: ...
    @staticmethod
    def framework(
        positions: npt.NDArray[np.float64],
        edges: npt.NDArray[np.int64],
        pinned: Optional[List[int]] = None,
        lengths: Optional[npt.NDArray[np.float64]] = None,
    ) -> Model: ...
    @staticmethod
    def spring_network(cells: int, seed: int, l0: float = 0.61, k_l: float = 2.0, relax: int = 5) -> Model: ...
    @staticmethod
    def vertex_model(
        cells: int, seed: int, p0: float, k_a: float = 1.0, k_p: float = 1.0, a0: float = 1.0, relax: int = 5
    ) -> Model: ...
    @staticmethod
    def voronoi_model(
        cells: int,
        seed: int,
        p0: float,
        k_a: float = 1.0,
        k_p: float = 1.0,
        a0: float = 1.0,
        relax: int = 5,
        spv_steps: int = 0,
    ) -> Model: ...
    @staticmethod
    def jammed_disks(n: int, seed: int, polydispersity: float = 0.2) -> Model: ...
    def save(self, path: Union[str, PathLike]) -> None: ...
    def to_json(self) -> str: ...
    @property
    def kind(self) -> str: ...
    @property
    def dim(self) -> int: ...
    @property
    def n_points(self) -> int: ...
    @property
    def positions(self) -> npt.NDArray[np.float64]: ...
    @positions.setter
    def positions(self, x: npt.NDArray[np.float64]) -> None: ...
    def params_json(self) -> str: ...
    def metadata_json(self) -> str: ...
    def size(self) -> Tuple[int, int]: ...
    def minimize(
        self,
        fire_only: bool = False,
        handover: Optional[float] = None,
        fire_steps: Optional[int] = None,
        progress: bool = True,
    ) -> Dict[str, Any]: ...
    def assemble(self) -> Dict[str, Any]: ...
    def dof_coordinates(self) -> npt.NDArray[np.int64]: ...
    def analyze(
        self,
        method: str = "auto",
        zero_tol: float = 1e-10,
        lowest: Optional[int] = None,
        lowest_prestress: Optional[int] = None,
        progress: bool = True,
        zero_tol_relative: Optional[float] = None,
    ) -> Dict[str, Any]: ...
    def view(
        self,
        method: str = "auto",
        report_json: Optional[str] = None,
        modes: int = 8,
        stresses: int = 4,
        title: str = "rigidity",
        progress: bool = True,
    ) -> str: ...
    def check_derivatives(self, stride: int = 1) -> List[Dict[str, Any]]: ...
