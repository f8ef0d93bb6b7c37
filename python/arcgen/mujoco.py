"""arcgen's robots in MuJoCo, and arcgen's controllers closing the loop on it.

`arcgen simulate` checks the controller against a plant arcgen computes itself (its own
articulated-body algorithm), so a modelling mistake shared by the controller and the plant would
pass unnoticed. This module loads the same robot into MuJoCo, a physics engine written elsewhere,
from the same URDF arcgen reads, and runs arcgen's controllers (the same compiled kernels, through
the Python module) against it.

Loading (:func:`load`), step by step:

- **The URDF.** A URDF robot's own file (``arcgen.robot_files``), or for the DH robots the model
  as ``arcgen export`` writes it (``arcgen.export_urdf``; ``source="export"`` does this for a URDF
  robot too, to test the exporter). Everything but links, joints and inertials is removed:
  visual and collision geometry (MuJoCo would otherwise derive inertia from collision meshes of
  links that have no ``<inertial>``, and would need the mesh files), ``<dynamics>`` (damping and
  friction, which MuJoCo imports), ``<limit>`` (MuJoCo would add joint-limit constraints, whose
  forces ``mj_inverse`` and the plant would include), transmissions and vendor extensions. Every
  moving joint arcgen does not count among the robot's joints (the Panda's locked fingers, or any
  branch off the base-to-tip chain) becomes a fixed joint at its zero position, as arcgen treats
  it.
- **Compiler options.** ``fusestatic`` off (MuJoCo's default for URDF is on): no body is merged
  at all, so every link keeps exactly the inertia its URDF gives it and MuJoCo sums welded bodies
  itself in every evaluation; ``inertiafromgeom`` false (no inertia from geometry; there is none
  left anyway); ``balanceinertia`` off, ``boundmass`` and ``boundinertia`` 0, ``settotalmass``
  unset: MuJoCo alters no mass or inertia.
- **Inertias MuJoCo refuses.** MuJoCo's compiler only accepts physical rigid bodies: positive
  principal moments obeying the triangle inequality, and a moving body must carry mass (itself or
  through a welded child). The PUMA 560's robot file has two links that are not: link 1 is
  massless and carries only the lumped joint-1 inertia (0.35 kg·m² about one axis), and link 3
  has Armstrong's measured moments, which break the triangle inequality (so do the Stanford
  arm's link 5, as published, and its link 4, on the edge after rounding). Their dynamics are
  well defined all the same (``H`` stays positive definite), and arcgen uses them as published. For
  each body the compiler refuses (and only those), :func:`load` compiles it with a placeholder
  of the same centre of mass and principal axes, then writes the exact mass and principal
  moments into the compiled model and recomputes MuJoCo's derived constants (``mj_setConst``).
  :attr:`Arm.inertia_deviation` is the largest difference between any compiled body's inertia
  (mass, centre of mass, tensor) and the URDF's, relative to its size: round-off only (1e-14
  at most for the built-in robots).
- **Joints.** Damping (and its polynomial terms), friction loss, armature, stiffness, spring
  reference, gravity compensation and joint limits are all zeroed in the spec, and checked to be
  zero in the compiled model. Joints are matched to arcgen's by name; every joint is a hinge or
  slide, one ``qpos`` and one ``qvel`` entry each, in arcgen's order (checked).
- **Payload.** A point mass (a joint-less body of that mass, no rotational inertia) rigidly fixed
  to the last link at ``payload_offset`` in arcgen's frame of that link (the DH frame for the DH
  robots, whose URDF link frame may differ from it by the DH ``d, a, α`` of the last link):
  MuJoCo's plant knows it, arcgen's model does not. :attr:`Arm.truth` is the true parameter vector
  in arcgen's convention (the nominal one plus the payload's on the last link).
- **Options.** Gravity from the robot file (``[0, 0, -9.81]`` for all but ``planar2``); the RK4
  integrator; no contacts (there is no geometry), no fluid forces.

The closed loop (:func:`closed_loop`, :func:`run`) is ``arcgen simulate``'s: 1 kHz control ticks, the
torque held (zero-order hold, ``qfrc_applied``) while MuJoCo advances the plant by RK4 in
``substeps`` steps of ``period / substeps`` (2, as ``simulate``); adaptive (``arcgen.Controller``
with its default gains), PD + gravity and computed torque, along ``arcgen.Trajectory`` with
``arcgen.default_gains``. RK4 because the plant's own integration error must stay far below
what is measured: the Lyapunov function's rises between ticks are the sampled loop's, about
1e-7 V(0), and MuJoCo's first-order integrators (semi-implicit Euler, ``implicitfast``) at the
same 0.5 ms step put in their own (for the UR5 with 2 kg, the largest rise goes from 7.2e-8 to
4.9e-6, and the final tracking error changes by 5 %). There is no damping for the implicit
integrators to treat, and nothing stiff.
"""

from __future__ import annotations

import math
import sys
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import numpy as np

try:
    import mujoco
except ImportError as error:  # pragma: no cover - depends on the environment
    raise ImportError(
        "arcgen.mujoco needs the `mujoco` package (pip install mujoco; python/requirements-dev.txt "
        "pins the version it is tested with)"
    ) from error

from . import _native as _arcgen

try:
    import tomllib as _toml
except ImportError:  # Python < 3.11
    try:
        import tomli as _toml  # type: ignore[no-redef]
    except ImportError:
        _toml = None

__all__ = [
    "Arm",
    "CONTROLLERS",
    "Desired",
    "LoopResult",
    "clean_urdf",
    "closed_loop",
    "controller_report",
    "load",
    "lyapunov_report",
    "payload_params",
    "robot_urdf",
    "run",
    "sampling_bound",
    "true_params",
    "windows",
]

#: The three controllers of ``arcgen simulate``, in its report's order and names.
CONTROLLERS = ("adaptive", "pd", "computed_torque")

#: Default payload offset in the last link's frame (m), as ``arcgen simulate``.
DEFAULT_PAYLOAD_OFFSET = (0.0, 0.0, 0.1)

#: What MuJoCo counts as zero mass or inertia (``mjMINVAL``).
_MJ_MINVAL = 1e-15


# --------------------------------------------------------------------------------------------
# The URDF


def robot_urdf(robot: str, source: str = "urdf") -> str:
    """The URDF text of a built-in robot: its own file for URDF robots (``source="urdf"``), or
    the model as ``arcgen export`` writes it (``source="export"``; always for the DH robots)."""
    if source not in ("urdf", "export"):
        raise ValueError(f"`source` must be 'urdf' or 'export', not {source!r}")
    files = _arcgen.robot_files(robot)
    if source == "export" or len(files) < 2:
        return _arcgen.export_urdf(robot)
    return files[1][1]


def _robot_file(robot: str) -> dict:
    if _toml is None:
        raise ImportError("reading robot files needs Python >= 3.11 (tomllib) or the `tomli` package")
    return _toml.loads(_arcgen.robot_files(robot)[0][1])


_JOINT_KEEP = ("origin", "parent", "child", "axis")


def clean_urdf(text: str, joints: Sequence[str]) -> str:
    """``text`` with only what dynamics needs: links with their ``<inertial>``, and joints with
    origin, parent, child and axis. Moving joints not in ``joints`` (locked or branch joints)
    become fixed; every joint loses ``<limit>``, ``<dynamics>``, ``<mimic>`` and the rest."""
    root = ET.fromstring(text)
    if root.tag != "robot":
        raise ValueError(f"not a URDF: the root element is <{root.tag}>, not <robot>")
    for child in list(root):
        if child.tag not in ("link", "joint"):
            root.remove(child)
    for link in root.findall("link"):
        for child in list(link):
            if child.tag != "inertial":
                link.remove(child)
    wanted = set(joints)
    found = set()
    for joint in root.findall("joint"):
        name = joint.get("name")
        moving = joint.get("type") not in ("fixed", "floating", "planar")
        if moving and name in wanted:
            found.add(name)
        elif moving:
            joint.set("type", "fixed")
        for child in list(joint):
            if child.tag not in _JOINT_KEEP or (child.tag == "axis" and joint.get("type") == "fixed"):
                joint.remove(child)
    missing = [j for j in joints if j not in found]
    if missing:
        raise ValueError(f"the URDF has no moving joint named {', '.join(missing)}")
    return ET.tostring(root, encoding="unicode")


# --------------------------------------------------------------------------------------------
# Parameters in arcgen's convention


def payload_params(mass: float, offset: Sequence[float]) -> np.ndarray:
    """The ten parameters of a point mass ``mass`` at ``offset`` in a link's frame, in arcgen's
    convention ``{Jxx, Jyy, Jzz, Jxy, Jxz, Jyz, px, py, pz, m}`` about the frame's origin:
    ``J = m (|c|² 1 − c cᵀ)`` (the tensor's entries, so ``Jxy = −m cx cy``), ``p = m c``."""
    c = np.asarray(offset, dtype=float)
    if c.shape != (3,):
        raise ValueError(f"`payload_offset` must have 3 entries, not {c.size}")
    j = mass * (c @ c * np.eye(3) - np.outer(c, c))
    return np.array([j[0, 0], j[1, 1], j[2, 2], j[0, 1], j[0, 2], j[1, 2], *(mass * c), mass])


def true_params(robot: str, payload_mass: float, payload_offset: Sequence[float] = DEFAULT_PAYLOAD_OFFSET) -> np.ndarray:
    """The true robot's parameters (10·n): the nominal ``arcgen.params(robot)`` with the payload
    added to the last link, as ``arcgen simulate``'s plant has them."""
    a = _arcgen.params(robot)
    a[-10:] += payload_params(payload_mass, payload_offset)
    return a


def _last_link_post(robot: str) -> tuple[np.ndarray, np.ndarray]:
    """``(R, t)`` taking points of arcgen's last link frame into the exported URDF's last link
    frame: for standard DH, the part of ``Rz(θ+q)·Tz(d)·Tx(a)·Rx(α)`` after the joint motion
    (``Tz(d)·Tx(a)·Rx(α)``; ``Tx(a)·Rx(α)`` for a prismatic joint); the identity otherwise
    (modified DH and URDF joints, whose link frame is the joint's child frame)."""
    file = _robot_file(robot)
    if "urdf" in file or file.get("convention", "standard") != "standard":
        return np.eye(3), np.zeros(3)
    link = file["links"][-1]

    def angle(key: str) -> float:
        if key + "_deg" in link:
            return math.radians(link[key + "_deg"])
        return float(link.get(key, 0.0))

    alpha = angle("alpha")
    c, s = math.cos(alpha), math.sin(alpha)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    d = 0.0 if link.get("joint", "revolute") == "prismatic" else float(link.get("d", 0.0))
    return rx, np.array([float(link.get("a", 0.0)), 0.0, d])


# --------------------------------------------------------------------------------------------
# Loading


def _quat_to_mat(quat: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def _mat_to_quat(mat: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(mat, dtype=float).reshape(9))
    return quat


@dataclass
class _Inertial:
    """A body's inertia as the URDF gives it, in the body frame: mass, centre of mass, tensor about
    the centre of mass."""

    mass: float
    com: np.ndarray
    tensor: np.ndarray

    @staticmethod
    def of_spec(body) -> "_Inertial":
        rot = _quat_to_mat(body.iquat / np.linalg.norm(body.iquat))
        full = np.asarray(body.fullinertia, dtype=float)
        if not math.isnan(full[0]):
            ixx, iyy, izz, ixy, ixz, iyz = full
            local = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        else:
            local = np.diag(np.asarray(body.inertia, dtype=float))
        return _Inertial(float(body.mass), np.array(body.ipos, dtype=float), rot @ local @ rot.T)

    @staticmethod
    def of_model(model, body_id: int) -> "_Inertial":
        rot = _quat_to_mat(model.body_iquat[body_id])
        tensor = rot @ np.diag(model.body_inertia[body_id]) @ rot.T
        return _Inertial(float(model.body_mass[body_id]), model.body_ipos[body_id].copy(), tensor)

    def principal(self) -> tuple[np.ndarray, np.ndarray]:
        """Principal moments and the quaternion of the principal axes (a proper rotation)."""
        moments, axes = np.linalg.eigh(0.5 * (self.tensor + self.tensor.T))
        if np.linalg.det(axes) < 0:
            axes[:, 0] = -axes[:, 0]
        return np.maximum(moments, 0.0), _mat_to_quat(axes)

    def deviation(self, other: "_Inertial") -> float:
        """Largest difference from ``other``, relative to the body's size (mass, inertia and
        first moment scales of this body)."""
        mass_scale = max(abs(self.mass), 1e-300)
        inertia_scale = max(np.abs(self.tensor).max(), self.mass * float(self.com @ self.com), 1e-300)
        length = math.sqrt(inertia_scale / mass_scale) if self.mass > 0 else 1.0
        return max(
            abs(self.mass - other.mass) / mass_scale,
            float(np.abs(self.com - other.com).max()) / length if self.mass > 0 else 0.0,
            float(np.abs(self.tensor - other.tensor).max()) / inertia_scale,
        )


@dataclass
class Arm:
    """A robot loaded into MuJoCo (see :func:`load`)."""

    robot: str
    model: "mujoco.MjModel"
    data: "mujoco.MjData"
    #: arcgen's joint names, base outwards.
    joints: list[str]
    #: ``qpos`` and ``qvel`` index of each of arcgen's joints.
    qpos_index: np.ndarray
    dof_index: np.ndarray
    payload_mass: float
    payload_offset: np.ndarray
    #: The true parameters (nominal + payload on the last link), arcgen's convention.
    truth: np.ndarray
    #: The bodies whose inertia MuJoCo's compiler refused, written into the model exactly.
    patched: list[str] = field(default_factory=list)
    #: Largest relative difference between a compiled body's inertia and the URDF's.
    inertia_deviation: float = 0.0
    #: The URDF text MuJoCo loaded (after :func:`clean_urdf`).
    urdf: str = ""
    source: str = "urdf"

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def contiguous(self) -> bool:
        """Whether arcgen's joints are ``qpos[0:n]`` and ``qvel[0:n]`` in order (so views work)."""
        n = self.dof
        return (
            self.model.nq == n
            and self.model.nv == n
            and np.array_equal(self.qpos_index, np.arange(n))
            and np.array_equal(self.dof_index, np.arange(n))
        )

    def set_state(self, q: Sequence[float], qd: Sequence[float]) -> None:
        """Resets the simulation to joint positions ``q`` and velocities ``qd`` (arcgen's order),
        at rest otherwise and with no applied force."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.qpos_index] = q
        self.data.qvel[self.dof_index] = qd

    def inverse(self, q, qd, qdd) -> np.ndarray:
        """MuJoCo's inverse dynamics ``mj_inverse`` at ``(q, q̇, q̈)`` (arcgen's order): the joint
        torques of the true robot (payload included)."""
        self.set_state(q, qd)
        self.data.qacc[self.dof_index] = qdd
        mujoco.mj_inverse(self.model, self.data)
        return self.data.qfrc_inverse[self.dof_index].copy()

    def mass_matrix(self, q) -> np.ndarray:
        """MuJoCo's joint-space inertia matrix ``H(q)`` (``mj_fullM``), arcgen's order."""
        self.set_state(q, np.zeros(self.dof))
        mujoco.mj_forward(self.model, self.data)
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, full)
        return full[np.ix_(self.dof_index, self.dof_index)]


def _configure(spec, gravity: Sequence[float]) -> None:
    c = spec.compiler
    c.fusestatic = False
    c.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    c.balanceinertia = False
    c.boundmass = 0.0
    c.boundinertia = 0.0
    c.settotalmass = -1.0
    c.discardvisual = True
    for joint in spec.joints:
        joint.damping = np.zeros_like(joint.damping)
        joint.stiffness = np.zeros_like(joint.stiffness)
        joint.springdamper = np.zeros_like(joint.springdamper)
        joint.frictionloss = 0.0
        joint.armature = 0.0
        joint.springref = 0.0
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.actgravcomp = False
    for body in spec.bodies:
        body.gravcomp = 0.0
    o = spec.option
    o.gravity = np.asarray(gravity, dtype=float)
    o.integrator = mujoco.mjtIntegrator.mjINT_RK4
    o.density = 0.0
    o.viscosity = 0.0
    o.wind = np.zeros(3)
    o.magnetic = np.zeros(3)


def _refused_body(message: str) -> Optional[str]:
    """The body a compiler error names, if the error is about its mass or inertia."""
    about_inertia = any(
        phrase in message
        for phrase in ("inertia must", "mass and inertia", "eigenvalues", "mass must be positive")
    )
    if not about_inertia or "Element name '" not in message:
        return None
    return message.split("Element name '", 1)[1].split("'", 1)[0]


def load(
    robot: str,
    payload_mass: float = 0.0,
    payload_offset: Sequence[float] = DEFAULT_PAYLOAD_OFFSET,
    source: str = "urdf",
    period: float = 1e-3,
    substeps: int = 2,
) -> Arm:
    """Loads built-in ``robot`` into MuJoCo from its URDF (see the module's documentation), with a
    point-mass payload of ``payload_mass`` kg at ``payload_offset`` (m, arcgen's last link frame),
    MuJoCo's time step ``period / substeps`` and the RK4 integrator."""
    if not (payload_mass >= 0.0 and math.isfinite(payload_mass)):
        raise ValueError(f"`payload_mass` = {payload_mass} must be finite and not negative")
    if not (isinstance(substeps, int) and substeps >= 1):
        raise ValueError(f"`substeps` must be a positive integer, not {substeps!r}")
    joints = _arcgen.joint_names(robot)
    file = _robot_file(robot)
    if source == "urdf" and "urdf" not in file:
        source = "export"
    text = clean_urdf(robot_urdf(robot, source), joints)
    spec = mujoco.MjSpec.from_string(text)
    _configure(spec, file.get("gravity", [0.0, 0.0, -9.81]))
    spec.option.timestep = period / substeps

    exact = {b.name: _Inertial.of_spec(b) for b in spec.bodies if b.explicitinertial}
    offset = np.asarray(payload_offset, dtype=float)
    if payload_mass > 0.0:
        last = spec.joint(joints[-1]).parent
        rot, shift = _last_link_post(robot) if source == "export" else (np.eye(3), np.zeros(3))
        body = last.add_body(name="arcgen_payload", pos=rot @ offset + shift)
        body.explicitinertial = True
        body.mass = payload_mass
        body.ipos = np.zeros(3)
        body.iquat = np.array([1.0, 0.0, 0.0, 0.0])
        body.inertia = np.zeros(3)
        body.fullinertia = np.full(6, np.nan)
        exact[body.name] = _Inertial(payload_mass, np.zeros(3), np.zeros((3, 3)))

    # Compile; a body whose inertia the compiler refuses gets a placeholder with the same centre
    # of mass and principal axes, and its exact values after compilation.
    patched: dict[str, tuple[float, np.ndarray]] = {}
    while True:
        try:
            model = spec.compile()
            break
        except ValueError as error:
            name = _refused_body(str(error))
            if name is None or name in patched or name not in exact:
                raise
            inertial = exact[name]
            moments, quat = inertial.principal()
            body = spec.body(name)
            scale = max(float(moments.max()), 1.0)
            body.iquat = quat
            body.fullinertia = np.full(6, np.nan)
            body.inertia = np.full(3, scale)
            body.mass = max(inertial.mass, 1.0)
            patched[name] = (inertial.mass, moments)
    data = mujoco.MjData(model)
    for name, (mass, moments) in patched.items():
        i = model.body(name).id
        model.body_mass[i] = mass
        model.body_inertia[i] = moments
    if patched:
        mujoco.mj_setConst(model, data)

    # What MuJoCo compiled, against what the URDF says.
    deviation = 0.0
    for name, inertial in exact.items():
        deviation = max(deviation, inertial.deviation(_Inertial.of_model(model, model.body(name).id)))
    for name in ("world",) + tuple(b.name for b in spec.bodies if not b.explicitinertial):
        if name and model.body(name).id > 0 and model.body_mass[model.body(name).id] != 0.0:
            raise RuntimeError(f"MuJoCo gave body {name!r}, which has no <inertial>, a mass")
    passive = {
        "dof_damping": model.dof_damping,
        "dof_dampingpoly": model.dof_dampingpoly,
        "dof_frictionloss": model.dof_frictionloss,
        "dof_armature": model.dof_armature,
        "jnt_stiffness": model.jnt_stiffness,
        "jnt_stiffnesspoly": model.jnt_stiffnesspoly,
        "jnt_limited": model.jnt_limited,
        "body_gravcomp": model.body_gravcomp,
    }
    for what, values in passive.items():
        if np.any(values != 0):
            raise RuntimeError(f"MuJoCo's {what} is not zero after loading: {values}")

    ids = [model.joint(name).id for name in joints]
    if model.njnt != len(joints):
        extra = sorted(set(model.joint(i).name for i in range(model.njnt)) - set(joints))
        raise RuntimeError(f"MuJoCo has joints arcgen does not count: {extra}")
    for i in ids:
        if int(model.jnt_type[i]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise RuntimeError(f"joint {model.joint(i).name!r} is not a hinge or slide")
    return Arm(
        robot=robot,
        model=model,
        data=data,
        joints=list(joints),
        qpos_index=np.array([model.jnt_qposadr[i] for i in ids]),
        dof_index=np.array([model.jnt_dofadr[i] for i in ids]),
        payload_mass=float(payload_mass),
        payload_offset=offset,
        truth=true_params(robot, payload_mass, offset),
        patched=sorted(patched),
        inertia_deviation=deviation,
        urdf=text,
        source=source,
    )


# --------------------------------------------------------------------------------------------
# The closed loop


@dataclass
class LoopResult:
    """One controller's closed loop on the MuJoCo plant, sampled at every control tick."""

    controller: str
    #: ``q − q_d`` of the true (MuJoCo) state at each tick (cycles × n).
    error: np.ndarray
    #: The commanded (and applied) torque of each tick (cycles × n).
    tau: np.ndarray
    #: ``V = ½ sᵀ H s + ½ ãᵀ P⁻¹ ã`` at each tick (adaptive only): ``H`` MuJoCo's ``mj_fullM`` at
    #: the tick's state, ``ã`` the estimates the tick's torque used minus :attr:`Arm.truth`.
    lyapunov: Optional[np.ndarray] = None
    #: ``‖Y (â − a)‖`` at each tick (adaptive only): the law's torque with the estimates minus its
    #: torque with the true parameters, at the same state and reference.
    prediction_error: Optional[np.ndarray] = None
    #: ``‖â‖`` at each tick (adaptive only).
    estimate_norm: Optional[np.ndarray] = None
    #: The sliding variable ``s = q̇ − q̇_r`` of the true state at each tick (adaptive only).
    sliding: Optional[np.ndarray] = None
    #: ``½ (â_k − â_{k−1})ᵀ P⁻¹ (â_k − â_{k−1})`` at each tick ``k`` (0 at the first; adaptive
    #: only): the rise of ``V``'s parameter term an estimate jump brings with it.
    estimate_step: Optional[np.ndarray] = None
    #: The estimates at the start and the end (adaptive only).
    estimates_start: Optional[np.ndarray] = None
    estimates_end: Optional[np.ndarray] = None
    wall_seconds: float = 0.0


@dataclass
class Desired:
    """A desired trajectory sampled at the control ticks (cycles × n each)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    @staticmethod
    def sample(robot: str, cycles: int, period: float, kind: str = "multisine", duration: float = 20.0, seed: int = 1) -> "Desired":
        trajectory = _arcgen.Trajectory(robot, kind=kind, duration=duration, seed=seed)
        n = _arcgen.dof(robot)
        q, qd, qdd = (np.empty((cycles, n)) for _ in range(3))
        for k in range(cycles):
            q[k], qd[k], qdd[k] = trajectory.eval(k * period)
        return Desired(q, qd, qdd)


def _progress_printer(label: str, total: int) -> Optional[Callable[[int], None]]:
    """A progress line on stderr (only when stderr is a terminal)."""
    if not sys.stderr.isatty():
        return None
    start = time.monotonic()

    def report(done: int) -> None:
        elapsed = time.monotonic() - start
        end = "\n" if done >= total else ""
        sys.stderr.write(f"\r{label}: {100 * done // total:3d} % ({elapsed:.1f} s)" + end)
        sys.stderr.flush()

    return report


_PROGRESS_CHUNK = 1000


def closed_loop(
    arm: Arm,
    controller: str,
    desired: Desired,
    gains: dict,
    period: float = 1e-3,
    substeps: int = 2,
    progress: Optional[Callable[[int], None]] = None,
) -> LoopResult:
    """Runs ``controller`` (one of :data:`CONTROLLERS`) on the MuJoCo plant ``arm`` along
    ``desired`` (one row per control tick), from the desired start at rest.

    Each tick ``k``: the controller reads the true state and computes ``τ_k``; MuJoCo's
    ``qfrc_applied`` holds ``τ_k`` while the plant advances by ``period`` in ``substeps`` RK4
    steps (``mj_forward`` then ``mj_RungeKutta(m, d, 4)``, which is what ``mj_step`` does with
    the RK4 integrator, less its divergence resets; the ``mj_forward`` of the first sub-step also
    gives ``H(q_k)`` for ``V``)."""
    if controller not in CONTROLLERS:
        raise ValueError(f"`controller` must be one of {', '.join(CONTROLLERS)}, not {controller!r}")
    robot, m, d = arm.robot, arm.model, arm.data
    n, cycles = arm.dof, desired.q.shape[0]
    lam = np.asarray(gains["lambda_"], dtype=float)
    kd = np.asarray(gains["kd"], dtype=float)
    p = np.asarray(gains["p"], dtype=float)
    adaptive = controller == "adaptive"
    ctl = None
    if controller != "pd":
        ctl = _arcgen.Controller(robot, lambda_=lam, kd=kd, p=p if adaptive else np.zeros_like(p), period=period)

    arm.set_state(desired.q[0], desired.qd[0])
    if arm.contiguous:
        q, qd, force = d.qpos[:n], d.qvel[:n], d.qfrc_applied[:n]  # views: no copies per tick
    else:  # pragma: no cover - every built-in robot is contiguous
        raise NotImplementedError("joints that are not qpos[0:n] in order")
    error = np.empty((cycles, n))
    torque = np.empty((cycles, n))
    s = np.empty(n)
    scratch = np.empty(n)
    result = LoopResult(controller, error, torque)
    if adaptive:
        result.lyapunov = np.empty(cycles)
        result.prediction_error = np.empty(cycles)
        result.estimate_norm = np.empty(cycles)
        result.sliding = np.empty((cycles, n))
        result.estimate_step = np.empty(cycles)
        result.estimates_start = ctl.estimates
        a_prev = result.estimates_start.copy()
        a_buf, a_weighted = np.empty(p.size), np.empty(p.size)
        p_inv = 1.0 / p
        truth = arm.truth
        full = np.zeros((m.nv, m.nv))
        hs = np.empty(n)
        a_block = _arcgen.law_layout(robot)["input"]["a"]
    forward, rk4, full_m, law = mujoco.mj_forward, mujoco.mj_RungeKutta, mujoco.mj_fullM, _arcgen.law
    qs, qds, qdds = desired.q, desired.qd, desired.qdd
    clock = time.perf_counter()
    for k in range(cycles):
        q_d, qd_d = qs[k], qds[k]
        e = error[k]
        np.subtract(q, q_d, out=e)
        if ctl is not None:
            tau = ctl.step(q, qd, q_d, qd_d, qdds[k], period)
        else:
            np.subtract(qd, qd_d, out=s)
            np.multiply(lam, e, out=scratch)
            s += scratch
            tau = _arcgen.gravity(robot, q)
            np.multiply(kd, s, out=scratch)
            tau -= scratch
        torque[k] = tau
        force[:] = tau
        forward(m, d)
        if adaptive:
            s = result.sliding[k]
            np.subtract(qd, qd_d, out=s)
            np.multiply(lam, e, out=scratch)
            s += scratch
            full_m(m, d, full)
            np.dot(full, s, out=hs)
            a_hat = ctl.estimates  # a fresh copy each tick
            np.subtract(a_hat, a_prev, out=a_buf)
            np.multiply(a_buf, p_inv, out=a_weighted)
            result.estimate_step[k] = 0.5 * float(a_buf @ a_weighted)
            a_prev = a_hat
            np.subtract(a_hat, truth, out=a_buf)
            np.multiply(a_buf, p_inv, out=a_weighted)
            result.lyapunov[k] = 0.5 * (float(s @ hs) + float(a_buf @ a_weighted))
            result.estimate_norm[k] = math.sqrt(float(a_hat @ a_hat))
            law_input = ctl.last_input
            law_input[a_block] = truth
            np.subtract(tau, law(robot, law_input)[:n], out=scratch)
            result.prediction_error[k] = math.sqrt(float(scratch @ scratch))
        rk4(m, d, 4)
        for _ in range(substeps - 1):
            forward(m, d)
            rk4(m, d, 4)
        if progress is not None and (k + 1) % _PROGRESS_CHUNK == 0:
            progress(_PROGRESS_CHUNK)
    result.wall_seconds = time.perf_counter() - clock
    if progress is not None and cycles % _PROGRESS_CHUNK:
        progress(cycles % _PROGRESS_CHUNK)
    if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
        raise RuntimeError(f"the {controller} closed loop diverged on MuJoCo (the state is not finite)")
    if adaptive:
        result.estimates_end = ctl.estimates
    return result


# --------------------------------------------------------------------------------------------
# The run and its summary (the shape of `arcgen simulate --json`)

#: Fraction of the run in the "first" and "last" windows, as ``arcgen simulate``.
WINDOW_FRACTION = 0.1


def windows(cycles: int) -> int:
    """Ticks in each of the first and last windows: 10 % of the run rounded (at least one)."""
    return min(max(int(math.floor(WINDOW_FRACTION * cycles + 0.5)), 1), max(cycles, 1))


def _window_stats(values: np.ndarray) -> tuple[float, float]:
    """RMS and max of the Euclidean norm of each row (a 1-D array counts as norms)."""
    sq = values * values if values.ndim == 1 else np.einsum("ij,ij->i", values, values)
    return math.sqrt(float(sq.mean())), math.sqrt(float(sq.max()))


def controller_report(result: LoopResult) -> dict:
    """``arcgen simulate``'s per-controller summary: RMS and max of ``‖q − q_d‖`` over the first
    and last 10 % of the ticks, the last window's RMS per joint, peak torques."""
    width = windows(result.error.shape[0])
    first, last = result.error[:width], result.error[-width:]
    rms_first, max_first = _window_stats(first)
    rms_last, max_last = _window_stats(last)
    peak = np.abs(result.tau).max(axis=0)
    return {
        "rms_first": rms_first,
        "max_first": max_first,
        "rms_last": rms_last,
        "max_last": max_last,
        "rms_last_per_joint": np.sqrt((last * last).mean(axis=0)).tolist(),
        "peak_torque": float(peak.max()),
        "peak_torque_per_joint": peak.tolist(),
        "saturated_cycles": 0,
    }


def sampling_bound(result: LoopResult, period: float) -> np.ndarray:
    """The rise of ``V`` a sampled loop may show from tick ``k`` to ``k + 1`` (one entry per step):

    ``b_k = T (½ |s_kᵀ Δτ_k| + ⅓ |Δs_kᵀ Δτ_k|) + ½ Δâ_kᵀ P⁻¹ Δâ_k``,

    ``Δx_k = x_{k+1} − x_k``, ``T`` the control period. Why: between ticks the plant obeys
    ``H ṡ + C s = τ_k − Y(t) a`` exactly, so with the skew symmetry of ``Ḣ − 2C``,
    ``d/dt ½ sᵀHs = sᵀ(τ_k − Y(t) a)``. Writing the held torque as the continuous law with the
    tick's estimates plus the hold error, ``τ_k = Y(t) â_k − K_d s(t) + δ(t)``,

    ``ΔV_k = −∫ sᵀK_d s dt + [∫ sᵀY ã_k dt + ã_kᵀP⁻¹Δâ_k] + ½ Δâ_kᵀP⁻¹Δâ_k + ∫ sᵀδ dt``.

    The first term is never positive. The bracket vanishes up to ``O(T³)``: the trapezoidal update
    ``Δâ_k = −(T/2) P (Y_kᵀs_k + Y_{k+1}ᵀs_{k+1})`` is the trapezoid rule for ``−∫ P Yᵀ s dt``
    (the projection onto a box that holds the true parameters only moves ``â`` towards them,
    lowering the parameter term). The estimate jump ``½ Δâᵀ P⁻¹ Δâ ≥ 0`` is
    :attr:`LoopResult.estimate_step`, exactly. The hold error grows from 0 at ``t_k`` to about
    ``−Δτ_k`` at ``t_{k+1}`` while ``s`` moves from ``s_k`` to ``s_{k+1}``, so
    ``∫ sᵀδ dt ≈ −T (½ s_kᵀΔτ_k + ⅓ Δs_kᵀΔτ_k)``. Both remaining terms are ``O(T²)`` per tick
    and vanish with ``T``; when ``s`` is small (``‖s‖ ≲ T‖τ̇‖ / K_d``) they exceed the dissipation
    and ``V`` rises a little. A plant that is not the model ``V`` is computed with adds
    ``∫ sᵀ Y (a_plant − a)`` instead, first order in ``T``, which this bound does not cover."""
    s, tau = result.sliding, result.tau
    d_tau, d_s = np.diff(tau, axis=0), np.diff(s, axis=0)
    hold = period * (
        0.5 * np.abs(np.einsum("ij,ij->i", s[:-1], d_tau)) + np.abs(np.einsum("ij,ij->i", d_s, d_tau)) / 3.0
    )
    return hold + result.estimate_step[1:]


def lyapunov_report(result: LoopResult, period: float) -> dict:
    """``V`` along the adaptive run: start, end, the largest rise above its running minimum (as
    ``arcgen simulate``), the largest rise from one tick to the next, how many ticks it rose, and
    the largest ratio of a rise to :func:`sampling_bound`'s ``b_k``."""
    v = result.lyapunov
    running_min = np.minimum.accumulate(v)
    steps = np.diff(v)
    bound = sampling_bound(result, period)
    rising = steps > 0
    return {
        "start": float(v[0]),
        "end": float(v[-1]),
        "max_increase": float((v - running_min).max()),
        "applies": True,
        "max_step_increase": float(max(steps.max(), 0.0)) if steps.size else 0.0,
        "rising_steps": int(rising.sum()),
        "max_increase_over_bound": float((steps[rising] / bound[rising]).max()) if rising.any() else 0.0,
    }


def run(
    robot: str,
    payload_mass: float = 2.5,
    payload_offset: Sequence[float] = DEFAULT_PAYLOAD_OFFSET,
    duration: float = 20.0,
    rate: float = 1000.0,
    substeps: int = 2,
    source: str = "urdf",
    trajectory: str = "multisine",
    seed: int = 1,
    controllers: Sequence[str] = CONTROLLERS,
    progress: bool = True,
) -> tuple[dict, dict[str, LoopResult], Arm]:
    """``arcgen simulate`` on MuJoCo: the three controllers, each on its own fresh MuJoCo plant
    of ``robot`` with the payload, ``duration`` seconds at ``rate`` Hz. Returns the summary (the
    fields of ``arcgen simulate --json``, plus ``plant``), the per-controller results and the
    arm (whose state is the last run's end)."""
    if not (rate > 0 and math.isfinite(rate) and duration > 0 and math.isfinite(duration)):
        raise ValueError("`rate` and `duration` must be positive and finite")
    period = 1.0 / rate
    cycles = int(round(duration * rate))
    arm = load(robot, payload_mass, payload_offset, source=source, period=period, substeps=substeps)
    desired = Desired.sample(robot, cycles, period, kind=trajectory, duration=duration, seed=seed)
    gains = _arcgen.default_gains(robot, period=period, duration=duration)
    results: dict[str, LoopResult] = {}
    clock = time.perf_counter()
    for name in controllers:
        tick = _progress_printer(f"mujoco {robot} {name}", cycles) if progress else None
        done = [0]

        def advance(chunk: int, tick=tick, done=done) -> None:
            done[0] += chunk
            tick(done[0])

        results[name] = closed_loop(arm, name, desired, gains, period, substeps, advance if tick else None)
    wall = time.perf_counter() - clock
    summary: dict = {"robot": robot}
    for name in CONTROLLERS:
        if name in results:
            summary[name] = controller_report(results[name])
    if "adaptive" in results:
        a = results["adaptive"]
        width = windows(cycles)
        distance = lambda x: float(np.linalg.norm(x - arm.truth))  # noqa: E731
        summary["adaptation"] = {
            "prediction_error_first": _window_stats(a.prediction_error[:width])[0],
            "prediction_error_last": _window_stats(a.prediction_error[-width:])[0],
            "estimate_norm_start": float(np.linalg.norm(a.estimates_start)),
            "estimate_norm_end": float(np.linalg.norm(a.estimates_end)),
            "estimate_norm_max": float(max(a.estimate_norm.max(), np.linalg.norm(a.estimates_end))),
            "estimate_error_start": distance(a.estimates_start),
            "estimate_error_end": distance(a.estimates_end),
        }
        summary["lyapunov"] = lyapunov_report(a, period)
    summary.update(
        {
            "cycles": cycles,
            "sim_seconds": cycles * period,
            "wall_seconds": wall,
            "settings": {
                "duration": duration,
                "rate": rate,
                "substeps": substeps,
                "payload": {"mass": payload_mass, "offset": [float(x) for x in payload_offset]},
                "estimate_scale": 1.0,
                "initial_estimates_given": False,
                "trajectory": trajectory,
                "noise_q": 0.0,
                "noise_qd": 0.0,
                "torque_limits": False,
            },
            "plant": {
                "engine": "mujoco",
                "version": mujoco.__version__,
                "integrator": "RK4",
                "timestep": arm.model.opt.timestep,
                "source": arm.source,
                "patched_bodies": arm.patched,
                "inertia_deviation": arm.inertia_deviation,
            },
        }
    )
    return summary, results, arm
