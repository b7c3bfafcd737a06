"""Type stubs of the compiled module ``tiptoe._tiptoe`` (see ``tiptoe`` for the documented API)."""

from os import PathLike
from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

class TiptoeError(ValueError):
    """Bad input or a state where the balance model does not exist; the message names the cause."""

class Model:
    """A validated robot model, immutable."""

    @staticmethod
    def from_file(path: Union[str, PathLike[str]]) -> Model: ...
    @staticmethod
    def from_toml(text: str, source: str = "<string>") -> Model: ...
    @staticmethod
    def from_json(text: str, source: str = "<dict>") -> Model: ...
    @property
    def name(self) -> str: ...
    @property
    def dof(self) -> int:
        """Number n of joints q1..qn (joint 1 passive)."""
    @property
    def gravity(self) -> float:
        """m/s², along -y."""
    @property
    def bodies(self) -> list[str]: ...
    @property
    def joints(self) -> list[str]:
        """``revolute`` | ``prismatic-x`` | ``prismatic-y`` for joints 1..n."""
    def to_toml(self) -> str: ...
    def forward_dynamics(
        self,
        q: npt.NDArray[np.float64],
        qd: npt.NDArray[np.float64],
        tau: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.float64]:
        """q̈1..q̈n from H q̈ + C = τ, τ = τ1..τn (τ1 = 0: the passive joint)."""
    def inspect(
        self,
        q: Optional[Sequence[float]] = None,
        qd: Optional[Sequence[float]] = None,
        y2: Optional[Sequence[float]] = None,
        balanced: bool = False,
    ) -> dict[str, Any]:
        """H (n+1 × n+1), C (n+1), mass, com, L, Ld, Ldd, D, Y1, Y2, Y3, Tc (s), Gv, units, ..."""

class LoopModel:
    """A mechanism with kinematic loops (a model file with ``[[loop]]`` joints), immutable."""

    @staticmethod
    def from_file(path: Union[str, PathLike[str]]) -> LoopModel: ...
    @staticmethod
    def from_toml(text: str, source: str = "<string>") -> LoopModel: ...
    @property
    def name(self) -> str: ...
    @property
    def dof(self) -> int:
        """Number m of independent coordinates y1..ym (joint 1, passive, and the motors)."""
    @property
    def independent(self) -> list[int]:
        """Tree joint numbers of y1..ym."""
    @property
    def dependent(self) -> list[int]:
        """Tree joint numbers of the joints the loops move."""
    @property
    def loops(self) -> list[str]: ...
    def to_toml(self) -> str: ...
    def forward_dynamics(
        self,
        y: npt.NDArray[np.float64],
        yd: npt.NDArray[np.float64],
        tau: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.float64]:
        """ÿ1..ÿm from H_y ÿ + C_y = τ_y, τ = the motors' torques on y2..ym."""
    def eq49(
        self,
        y: Sequence[float],
        yd: Sequence[float],
        Lddd: float,
        y3dd: Optional[Sequence[float]] = None,
        y2: Optional[Sequence[float]] = None,
    ) -> dict[str, Any]:
        """Eq 49 on the loop-closed dynamics: ``tau`` (motors, y2..ym) and ``ydd`` for L⃛ and ÿ3."""
    def inspect(
        self,
        y: Optional[Sequence[float]] = None,
        yd: Optional[Sequence[float]] = None,
        y2: Optional[Sequence[float]] = None,
        balanced: bool = False,
    ) -> dict[str, Any]:
        """y, yd, q, qd, H = Gᵀ H G, C, G, g, mass, com, L, Ld, Ldd, D, Y1, Y2, Y3, Tc (s), Gv, units, ..."""

class Controller:
    """The paper's balance controller (Eqs 27, 39, 48, 49) for a robot loop written in Python."""

    def __init__(
        self,
        model: Model,
        poles: str,
        zeros: str = "",
        motion_poles: str = "-20,-20",
        y2: Optional[Sequence[float]] = None,
        fixed_q: Optional[Sequence[float]] = None,
    ) -> None: ...
    def tick(
        self,
        q: npt.NDArray[np.float64],
        qd: npt.NDArray[np.float64],
        y2f: Tuple[float, float, float],
        y3c: Optional[Sequence[Tuple[float, float, float]]] = None,
        y3d_f: Optional[Sequence[float]] = None,
    ) -> npt.NDArray[np.float64]:
        """Sensed q, q̇ (q1..qn) and the filtered command (y2f, ẏ2f, ÿ2f) in; τ2..τn out."""
    @property
    def signals(self) -> dict[str, float]:
        """L, Ld, Ldd, Lddd, qf, u, y2, Y1, Y2, Tc, Gv, kdd, kd, kL, kq, q1dd, y2dd, q1_bias."""
    @property
    def feedforward(self) -> Tuple[float, float]:
        """(alpha1 in s, alpha2 in s²) of Eq 39."""

def design(
    model: Model,
    poles: str,
    zeros: str = "",
    q: Optional[Sequence[float]] = None,
    qd: Optional[Sequence[float]] = None,
    y2: Optional[Sequence[float]] = None,
    balanced: bool = False,
    filtered: bool = True,
    motion_poles: str = "-20,-20",
) -> dict[str, Any]: ...
def design_loops(
    model: LoopModel,
    poles: str,
    zeros: str = "",
    y: Optional[Sequence[float]] = None,
    yd: Optional[Sequence[float]] = None,
    y2: Optional[Sequence[float]] = None,
    balanced: bool = False,
    filtered: bool = True,
    motion_poles: str = "-20,-20",
) -> dict[str, Any]: ...
def simulate(
    path: Union[str, PathLike[str]], text: Optional[str] = None, variant: Optional[str] = None
) -> dict[str, Any]: ...
def sweep(
    file: Optional[Union[str, PathLike[str]]] = None,
    table: Optional[str] = None,
    vary: Sequence[str] = (),
    set: Sequence[str] = (),
    variant: Optional[str] = None,
    samples: Optional[int] = None,
    seeds: Optional[int] = None,
    seed: Optional[int] = None,
    threads: int = 0,
    out: Optional[Union[str, PathLike[str]]] = None,
) -> dict[str, Any]:
    """A sweep from a sweep or scenario file, or a ``[sweep]`` table as JSON: ``names`` and
    ``columns`` (the table; numbers as numpy arrays, text as lists), ``summary``, ``metrics``,
    ``definition``, ``hash``, ``runs``, ``scenario``."""
