"""Type stubs of handopt (the extension module handopt._handopt)."""

import os
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, "os.PathLike[str]"]
DesignLike = Union[None, Mapping[str, float], PathLike]
Array = npt.NDArray[np.float64]

class HandoptError(ValueError):
    """Bad input or a failed call: the command line's message."""

class Hand:
    """A hand file (TOML, URDF, MJCF), a linearised grasp or a contact set."""

    @staticmethod
    def load(path: PathLike) -> "Hand": ...
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> str: ...
    @property
    def grasps(self) -> list[str]: ...
    @property
    def joints(self) -> list[str]: ...
    @property
    def parameters(self) -> dict[str, float]: ...
    def validate(self) -> list[str]: ...
    def grasp(self, name: str, design: DesignLike = None) -> "Grasp": ...
    def export_mjcf(self, design: DesignLike = None, grasp: Optional[str] = None) -> str: ...

class Grasp:
    """One linearised grasp; its matrices as float64 numpy arrays (copies)."""

    @staticmethod
    def from_arrays(**fields: Any) -> "Grasp": ...
    @property
    def name(self) -> str: ...
    @property
    def G(self) -> Array: ...
    @property
    def J(self) -> Array: ...
    @property
    def Kc(self) -> Array: ...
    @property
    def Cq(self) -> Array: ...
    @property
    def K(self) -> Array: ...
    @property
    def GKR(self) -> Array: ...
    @property
    def E(self) -> Array: ...
    @property
    def actuation(self) -> dict[str, Any]: ...
    @property
    def contact_points(self) -> Array: ...
    @property
    def normals(self) -> Array: ...
    @property
    def contact_frames(self) -> Array: ...
    @property
    def object_center(self) -> Array: ...
    @property
    def joints(self) -> list[str]: ...

class MetricResult:
    """One metric's answer, as a row of ``handopt eval --json``."""

    grasp: str
    metric: str
    value: float
    status: str
    details: dict[str, Any]

def evaluate(
    hand_or_grasp: Union[Hand, Grasp],
    metric: str,
    grasp: Optional[str] = None,
    design: DesignLike = None,
    **params: Union[float, int, str, bool],
) -> MetricResult: ...
def metrics() -> list[str]: ...
def load_plugin(path: PathLike) -> list[str]: ...
def preload(hand: Hand, design: DesignLike = None, **options: Any) -> dict[str, Any]: ...
def simulate(
    hand: Hand,
    grasps: Optional[Sequence[str]] = None,
    design: DesignLike = None,
    **options: Any,
) -> list[dict[str, Any]]: ...
def run(
    script: PathLike,
    seed: int = 1,
    budget: Optional[int] = None,
    out: Optional[PathLike] = None,
) -> dict[str, Any]: ...
