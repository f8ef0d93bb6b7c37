"""Shared by the peer benchmarks: arcgen's robot geometry read in Python, random law inputs, and
arcgen's C library through ctypes.

The geometry is read the way arcgen reads it, so that a peer's symbolic graph folds the same
constants arcgen folds:

- DH robots (`robots/<name>.toml` with d, a, alpha/alpha_deg, theta/theta_deg): read with tomllib;
  constant angles (the twist alpha, a prismatic joint's theta) go through `exact_sin_cos`
  (controller/src/spatial.rs): exact 0 and +-1 at multiples of pi/2, libm sin/cos otherwise.
- URDF robots: the chain arcgen cut out of the URDF, as `arcgen export --robot <name>` writes
  it: one joint per moving link, its `<origin>` being arcgen's `X_origin` (fixed joints already
  folded in, xyz written with round-trip precision), its `<axis>` arcgen's unit axis. The origin's
  roll, pitch and yaw are folded as model/urdf.rs folds them (within 1e-9 rad of a multiple of
  pi/2: exact 0 and +-1), and the rotation is rebuilt in the same order, `Rz(yaw) Ry(pitch) Rx(roll)`.
  The exported angles of a folded rotation are exact multiples of pi/2 (atan2 of 0 and +-1), so
  UR5's and Panda's rotations come back bit for bit; the 1e-12 check against arcgen's kernel
  would catch anything else.

The parameters (the law's â) are inputs, so the geometry is all a peer's graph needs of the model.
"""

import ctypes
import math
import os
import subprocess
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

HALF_PI = math.pi / 2
URDF_SNAP = 1e-9  # model/urdf.rs DEFAULT_SNAP
QUARTER_TURNS = [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)]  # (sin, cos) of k pi/2


def exact_sin_cos(x):
    """(sin x, cos x) of a constant angle, as controller/src/spatial.rs `exact_sin_cos`."""
    quarter = x / HALF_PI
    k = round(quarter)
    if abs(quarter - k) < 1e-13:
        return QUARTER_TURNS[k % 4]
    return math.sin(x), math.cos(x)


def snapped_sin_cos(angle, snap=URDF_SNAP):
    """(sin, cos) of a URDF origin angle, folded as model/urdf.rs `placement` folds it."""
    quarters = round(angle / HALF_PI)
    if abs(angle - quarters * HALF_PI) <= snap:
        return QUARTER_TURNS[quarters % 4]
    return math.sin(angle), math.cos(angle)


def rpy_rotation(sc):
    """Rz(yaw) Ry(pitch) Rx(roll) from [(sin, cos)] of roll, pitch, yaw (model/urdf.rs)."""
    (sr, cr), (sp, cp), (sy, cy) = sc
    rx = [[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]]
    ry = [[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]]
    rz = [[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]]
    return matmul3(matmul3(rz, ry), rx)


def matmul3(a, b):
    """3x3 product, each entry a sum in index order (as nalgebra's small products)."""
    return [[a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c] for c in range(3)] for r in range(3)]


@dataclass
class Link:
    geometry: str  # "standard", "modified" (DH) or "joint" (URDF)
    joint: str  # "revolute" or "prismatic"
    # DH constants
    d: float = 0.0
    a: float = 0.0
    alpha: float = 0.0
    theta: float = 0.0
    # URDF joint: origin rotation (3x3, rows) and translation, unit axis in the child frame
    rotation: list = field(default_factory=list)
    xyz: list = field(default_factory=list)
    axis: list = field(default_factory=list)

    def axis_in_parent(self):
        """Standard DH keeps the axis in frame k-1 (DEVELOPERS.md); modified DH and URDF in frame k."""
        return self.geometry == "standard"


@dataclass
class Robot:
    name: str
    gravity: list
    links: list
    source: str  # where the geometry was read from

    @property
    def dof(self):
        return len(self.links)


def _angle(entry, key):
    rad, deg = entry.get(key), entry.get(key + "_deg")
    if rad is not None and deg is not None:
        raise ValueError(f"both {key} and {key}_deg given")
    if deg is not None:
        return deg * (math.pi / 180.0)  # f64::to_radians
    return float(rad or 0.0)


def load_robot(repo, name, arcgen_bin):
    """The geometry of built-in robot `name`: from its TOML (DH) or from `arcgen export` (URDF)."""
    path = os.path.join(repo, "robots", f"{name}.toml")
    with open(path, "rb") as f:
        spec = tomllib.load(f)
    gravity = [float(g) for g in spec.get("gravity", [0.0, 0.0, -9.81])]
    if "urdf" not in spec:
        convention = spec.get("convention", "standard")
        links = [
            Link(
                geometry=convention,
                joint=entry.get("joint", "revolute"),
                d=float(entry.get("d", 0.0)),
                a=float(entry.get("a", 0.0)),
                alpha=_angle(entry, "alpha"),
                theta=_angle(entry, "theta"),
            )
            for entry in spec["links"]
        ]
        return Robot(name, gravity, links, f"robots/{name}.toml")
    text = subprocess.run([arcgen_bin, "export", "--robot", name], check=True, capture_output=True, text=True).stdout
    return Robot(name, gravity, exported_links(text), f"`arcgen export --robot {name}`")


def exported_links(urdf_text):
    """Moving links from the URDF `arcgen export` writes: one joint per link, in chain order."""
    root = ET.fromstring(urdf_text)
    links = []
    for joint in root.findall("joint"):
        kind = joint.get("type")
        if kind == "fixed":
            raise ValueError("arcgen export writes no fixed joints")
        origin = joint.find("origin")
        xyz = [float(x) for x in origin.get("xyz", "0 0 0").split()]
        rpy = [float(x) for x in origin.get("rpy", "0 0 0").split()]
        axis = [float(x) for x in joint.find("axis").get("xyz").split()]
        links.append(
            Link(
                geometry="joint",
                joint="prismatic" if kind == "prismatic" else "revolute",
                rotation=rpy_rotation([snapped_sin_cos(a) for a in rpy]),
                xyz=xyz,
                axis=axis,
            )
        )
    return links


class Arcgen:
    """arcgen's C library (libarcgen_c.so) through ctypes: the law, inverse dynamics, parameters."""

    def __init__(self, so_path):
        lib = ctypes.CDLL(so_path)
        dp = ctypes.POINTER(ctypes.c_double)
        lib.arcgen_robot_dof.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_size_t)]
        lib.arcgen_robot_params.argtypes = [ctypes.c_char_p, dp]
        lib.arcgen_law.argtypes = [ctypes.c_char_p, dp, dp]
        lib.arcgen_inverse_dynamics.argtypes = [ctypes.c_char_p, dp, dp, dp, dp]
        lib.arcgen_last_error.restype = ctypes.c_char_p
        lib.arcgen_version.restype = ctypes.c_char_p
        self.lib = lib
        self.version = lib.arcgen_version().decode()

    def _ok(self, rc, what):
        if rc != 0:
            raise RuntimeError(f"{what}: {self.lib.arcgen_last_error().decode()}")

    @staticmethod
    def _buf(values):
        return (ctypes.c_double * len(values))(*values)

    def dof(self, robot):
        n = ctypes.c_size_t()
        self._ok(self.lib.arcgen_robot_dof(robot.encode(), ctypes.byref(n)), "arcgen_robot_dof")
        return n.value

    def params(self, robot):
        n = self.dof(robot)
        a = (ctypes.c_double * (10 * n))()
        self._ok(self.lib.arcgen_robot_params(robot.encode(), a), "arcgen_robot_params")
        return list(a)

    def law(self, robot, x):
        n = self.dof(robot)
        assert len(x) == 27 * n
        out = (ctypes.c_double * (11 * n))()
        self._ok(self.lib.arcgen_law(robot.encode(), self._buf(x), out), "arcgen_law")
        return list(out)

    def inverse_dynamics(self, robot, q, qd, qdd):
        n = len(q)
        tau = (ctypes.c_double * n)()
        rc = self.lib.arcgen_inverse_dynamics(robot.encode(), self._buf(q), self._buf(qd), self._buf(qdd), tau)
        self._ok(rc, "arcgen_inverse_dynamics")
        return list(tau)


def random_inputs(rng, n, a_nominal, count):
    """`count` flat law inputs (27n each, the layout of arcgen_law), drawn from numpy Generator
    `rng`: q, q_d uniform in [-pi, pi]; qd, qd_d in [-2, 2] rad/s; qdd_d in [-4, 4] rad/s^2;
    lambda in [1, 10] 1/s; kd in [1, 100]; P in [0.01, 1]; â the nominal parameters scaled by
    [0.5, 1.5] each, plus [-0.01, 0.01]."""
    a_nominal = list(a_nominal)
    rows = []
    for _ in range(count):
        u = lambda lo, hi, k=n: list(rng.uniform(lo, hi, k))  # noqa: E731
        q, qd, q_d, qd_d, qdd_d = u(-math.pi, math.pi), u(-2, 2), u(-math.pi, math.pi), u(-2, 2), u(-4, 4)
        lam, kd, p = u(1, 10), u(1, 100), u(0.01, 1, 10 * n)
        scale, offset = u(0.5, 1.5, 10 * n), u(-0.01, 0.01, 10 * n)
        a = [x * s + o for x, s, o in zip(a_nominal, scale, offset)]
        rows.append([float(v) for v in q + qd + q_d + qd_d + qdd_d + lam + kd + p + a])
    return rows


def rel_err(got, want):
    """Norm-wise relative error max|got - want| / max|want| (0 when both are 0)."""
    scale = max(abs(w) for w in want)
    diff = max(abs(g - w) for g, w in zip(got, want))
    return diff / scale if scale > 0 else diff


def write_rows(path, rows):
    """Rows of doubles as text, one row a line, round-trip precision (`repr`)."""
    with open(path, "w") as f:
        for row in rows:
            f.write(" ".join(repr(float(v)) for v in row) + "\n")
