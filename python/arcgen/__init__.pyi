"""Type stubs of arcgen (the native module ``arcgen._native``, re-exported by ``arcgen``)."""

from typing import Optional, Tuple, TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray

_Vector = NDArray[np.float64]

__version__: str
__all__: list[str]

class _JointLimits(TypedDict):
    joint: str
    q: Optional[Tuple[float, float]]
    qd: Optional[float]
    tau: Optional[float]

class _Gains(TypedDict):
    lambda_: _Vector
    kd: _Vector
    p: _Vector

class _LawLayout(TypedDict):
    input: dict[str, slice]
    output: dict[str, slice]

def robots() -> list[str]:
    """The names of the built-in robots."""

def dof(robot: str) -> int:
    """Degrees of freedom (joints) of a built-in robot."""

def joint_names(robot: str) -> list[str]:
    """The joints' names, base outwards."""

def params(robot: str) -> _Vector:
    """Nominal inertial parameters (10·n): per link {Jxx, Jyy, Jzz, Jxy, Jxz, Jyz, px, py, pz, m}."""

def limits(robot: str) -> list[_JointLimits]:
    """Joint limits per joint: q (lower, upper), qd, tau; None where the robot file gives none."""

def robot_files(robot: str) -> list[Tuple[str, str]]:
    """(path, text) of the robot file, then of the URDF it names, if any."""

def export_urdf(robot: str) -> str:
    """The model as URDF, as `arcgen export --robot ROBOT` writes it."""

def inverse_dynamics(robot: str, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> _Vector:
    """τ(q, q̇, q̈) through the generated kernel, bit-identical to `arcgen dynamics --engine generated`."""

def rnea(robot: str, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> _Vector:
    """τ(q, q̇, q̈) by the reference recursive Newton–Euler algorithm."""

def gravity(robot: str, q: ArrayLike) -> _Vector:
    """Gravity torque g(q) with the nominal parameters."""

def mass_matrix(robot: str, q: ArrayLike) -> NDArray[np.float64]:
    """Joint-space mass matrix H(q), n × n (composite rigid-body algorithm)."""

def forward_dynamics(robot: str, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> _Vector:
    """q̈(q, q̇, τ) by the articulated-body algorithm with the nominal parameters."""

def law(robot: str, input: ArrayLike) -> _Vector:
    """One raw run of the generated law: flat input (27·n) to flat output (11·n: τ, then ȧ)."""

def law_layout(robot: str) -> _LawLayout:
    """Slices of each block in `law`'s flat input and output."""

def default_gains(robot: str, period: float = 0.001, duration: float = 20.0) -> _Gains:
    """The gains `arcgen simulate` derives: lambda_ (n), kd (n), p (10·n)."""

class Controller:
    """The Slotine–Li adaptive controller of a built-in robot (its generated kernel)."""

    def __init__(
        self,
        robot: str,
        lambda_: Optional[ArrayLike] = None,
        kd: Optional[ArrayLike] = None,
        p: Optional[ArrayLike] = None,
        period: float = 0.001,
    ) -> None: ...
    def step(
        self, q: ArrayLike, qd: ArrayLike, q_d: ArrayLike, qd_d: ArrayLike, qdd_d: ArrayLike, dt: float
    ) -> _Vector:
        """One control cycle; returns τ (n). Raises ValueError/TypeError on bad input (safe torque)."""
    def set_gains(self, lambda_: ArrayLike, kd: ArrayLike, p: ArrayLike) -> None:
        """Replaces Λ, K_d (n each) and P (10·n)."""
    @property
    def estimates(self) -> _Vector:
        """The parameter estimates â (10·n), a copy."""
    @estimates.setter
    def estimates(self, estimates: ArrayLike) -> None: ...
    @property
    def tau(self) -> _Vector:
        """The torque of the last step (the safe torque after a rejected one)."""
    @property
    def last_input(self) -> _Vector:
        """The flat law input (27·n) of the last kernel run."""
    @property
    def dof(self) -> int:
        """Degrees of freedom."""
    @property
    def robot(self) -> str:
        """The robot's name."""
    @property
    def period(self) -> float:
        """The control period (s) the default gains were tuned for."""
    @property
    def lambda_(self) -> _Vector:
        """Λ (n), a copy."""
    @property
    def kd(self) -> _Vector:
        """K_d (n), a copy."""
    @property
    def p(self) -> _Vector:
        """The adaptation gains P (10·n), a copy."""

class Trajectory:
    """A desired joint trajectory of `arcgen simulate` (multi-sine or quintic), exact derivatives."""

    def __init__(self, robot: str, kind: str = "multisine", duration: float = 20.0, seed: int = 1) -> None: ...
    def eval(self, t: float) -> Tuple[_Vector, _Vector, _Vector]:
        """(q_d, qd_d, qdd_d) at time t (s)."""
    def centre(self) -> _Vector:
        """The centre of the motion (n)."""
    @property
    def robot(self) -> str:
        """The robot's name."""
    @property
    def dof(self) -> int:
        """Degrees of freedom."""
    @property
    def kind(self) -> str:
        """Either "multisine" or "quintic"."""
    @property
    def duration(self) -> float:
        """The duration (s) the waypoints span."""
    @property
    def seed(self) -> int:
        """The seed of the quintic waypoints."""
