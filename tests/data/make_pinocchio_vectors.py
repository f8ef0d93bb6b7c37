#!/usr/bin/env python3
"""Write Pinocchio reference vectors for the URDF robots in robots/urdf/.

Output: tests/data/pinocchio/{ur5,panda,xarm7}.json, read by the Rust tests so
that they can check arcgen's URDF importer and dynamics without Python.

How to run (from the repository root; nothing here is needed by cargo):

    python3 -m venv /work/venv-dev
    /work/venv-dev/bin/pip install pin==4.1.0 example-robot-data==6.0.0 numpy==2.4.6
    /work/venv-dev/bin/python tests/data/make_pinocchio_vectors.py

Pinned versions (the ones the committed JSON was made with; the script stops
if others are installed, unless given --allow-other-versions):

    pin 4.1.0 (Pinocchio; pulls libpinocchio 4.1.0, eigenpy 3.13.0, coal 3.0.3,
               cmeel-urdfdom 6.0.0), example-robot-data 6.0.0, numpy 2.4.6,
               CPython 3.11.

The URDFs are read from robots/urdf/ in this repository, never from the
package, so the vectors pin exactly the committed files (their sha256 goes into
each JSON; if example-robot-data is installed the script also checks that the
committed files are still byte-identical to the package's).

Model conventions (the ones arcgen uses):
  * The arm is the chain of movable joints from the URDF root to the tip.
    Everything rigidly attached (fixed joints, and branches locked at q = 0 such
    as Panda's two finger joints) is merged into the moving link it hangs from,
    as pin.buildModelFromUrdf + pin.buildReducedModel do.
  * Link frame k = child link frame of movable joint k = Pinocchio joint frame k.
  * Gravity [0, 0, -9.81].
  * Ten inertial parameters per link, in arcgen's order
        [Jxx, Jyy, Jzz, Jxy, Jxz, Jyz, px, py, pz, m]
    with J the rotational inertia about the link frame's origin, p = m*c.
    Pinocchio's Inertia.toDynamicParameters() is
        [m, px, py, pz, Jxx, Jxy, Jyy, Jxz, Jyz, Jzz]  (also about the origin);
    the script checks this on a known inertia before using it.
  * q has one angle per joint. A continuous joint (nq = 2 in Pinocchio: cos, sin)
    is fed to Pinocchio as (cos q, sin q); none of the three robots has one.

States: numpy.random.default_rng(2026), a fresh generator per robot, drawn in
this order: 60 RNEA states, 12 CRBA states, 12 regressor states; each state
draws q (uniform within the URDF limits where finite, else [-pi, pi]), then qd
(uniform in [-2, 2]), then qdd (uniform in [-4, 4]); CRBA states draw q, then
a vector in [-1, 1]^n that is used only for the M check and not written.

Keys of each JSON: generator, versions, urdf (repo path), urdf_sha256, seed,
locked (joints locked at 0), joints (movable joints in chain order), links (child
link of each, = link frame k), merged (per link: the URDF links merged into it,
itself first), limits (per joint: URDF <limit> lower, upper, effort, velocity;
null where absent), gravity, params (per link, arcgen order), rnea [{q, qd, qdd,
tau}] x 60, crba [{q, M}] x 12 (M full, symmetric), regressor [{q, qd, qdd, Y}]
x 12 (Y is n x 10n, columns per link in arcgen order: Y @ concat(params) = tau).

Checks (the script fails loudly if any does not hold):
  * Y @ params reproduces rnea's tau to 1e-10 (|Y a - tau| <= 1e-10 max(1, |tau|));
  * the permuted params give back the model's inertias;
  * M (symmetrised) @ x = rnea(q, 0, x) - rnea(q, 0, 0), and M is positive definite;
  * an independent merge of the URDF's rigid subtrees (numpy, from the XML)
    gives the same params and the same joint placements and axes as Pinocchio.
"""

import argparse
import hashlib
import importlib.metadata
import json
import math
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

PINNED = {"pin": "4.1.0", "example-robot-data": "6.0.0", "numpy": "2.4.6"}

ROBOTS = {
    # name: (URDF path in the repo, path inside example-robot-data, joints locked at 0)
    "ur5": ("robots/urdf/ur5_robot.urdf", "ur_description/urdf/ur5_robot.urdf", []),
    "panda": (
        "robots/urdf/panda.urdf",
        "panda_description/urdf/panda.urdf",
        ["panda_finger_joint1", "panda_finger_joint2"],
    ),
    "xarm7": ("robots/urdf/xarm7.urdf", "xarm_description/urdf/xarm7.urdf", []),
}

SEED = 2026
N_RNEA, N_CRBA, N_REGRESSOR = 60, 12, 12
GRAVITY = np.array([0.0, 0.0, -9.81])
MOVABLE = ("revolute", "continuous", "prismatic")

# arcgen[k] = pinocchio[PERM[k]]: [Jxx,Jyy,Jzz,Jxy,Jxz,Jyz,px,py,pz,m] from
# [m,px,py,pz,Jxx,Jxy,Jyy,Jxz,Jyz,Jzz].
PERM = [4, 6, 9, 5, 7, 8, 1, 2, 3, 0]

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def fail(msg):
    sys.exit(f"make_pinocchio_vectors: FAILED: {msg}")


def check(cond, msg):
    if not cond:
        fail(msg)


def versions(allow_other):
    v = {name: importlib.metadata.version(name) for name in PINNED}
    check(v["pin"] == pin.__version__, f"pin metadata {v['pin']} != pinocchio {pin.__version__}")
    if v != PINNED and not allow_other:
        fail(f"installed versions {v} differ from the pinned {PINNED} (use --allow-other-versions)")
    return v


# ---------------------------------------------------------------- conventions


def check_dynamic_parameter_order():
    """Pinocchio's toDynamicParameters: [m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] about the origin."""
    m = 2.0
    c = np.array([0.1, -0.2, 0.3])
    ic = np.array([[1.0, 0.1, 0.2], [0.1, 2.0, 0.3], [0.2, 0.3, 3.0]])
    j = ic + m * (c @ c * np.eye(3) - np.outer(c, c))
    want = [m, *(m * c), j[0, 0], j[0, 1], j[1, 1], j[0, 2], j[1, 2], j[2, 2]]
    got = pin.Inertia(m, c, ic).toDynamicParameters()
    check(np.allclose(got, want, rtol=0, atol=1e-14), f"toDynamicParameters order changed: {got}")
    arcgen = [j[0, 0], j[1, 1], j[2, 2], j[0, 1], j[0, 2], j[1, 2], *(m * c), m]
    check(np.allclose(got[PERM], arcgen, rtol=0, atol=1e-14), "PERM does not give arcgen's order")


def to_arcgen(inertia):
    return np.asarray(inertia.toDynamicParameters())[PERM]


def from_arcgen(a):
    back = np.empty(10)
    back[PERM] = a
    return pin.Inertia.FromDynamicParameters(back)


# ---------------------------------------------------------------- URDF (independent of Pinocchio)


def floats(s, n=3, default=0.0):
    if s is None:
        return np.full(n, default)
    v = np.array([float(x) for x in s.split()])
    check(v.shape == (n,), f"expected {n} numbers, got {s!r}")
    return v


def rpy_matrix(rpy):
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def origin(elem):
    o = elem.find("origin") if elem is not None else None
    if o is None:
        return np.eye(3), np.zeros(3)
    return rpy_matrix(floats(o.get("rpy"))), floats(o.get("xyz"))


class Urdf:
    def __init__(self, path):
        root = ET.parse(path).getroot()
        self.links = {l.get("name"): l for l in root.findall("link")}
        self.joints = {}
        for j in root.findall("joint"):
            self.joints[j.get("name")] = {
                "name": j.get("name"),
                "type": j.get("type"),
                "parent": j.find("parent").get("link"),
                "child": j.find("child").get("link"),
                "origin": origin(j),
                # URDF's default axis is x.
                "axis": floats(j.find("axis").get("xyz")) if j.find("axis") is not None else np.array([1.0, 0.0, 0.0]),
                "limit": j.find("limit"),
                "mimic": j.find("mimic"),
            }
        children = {j["child"] for j in self.joints.values()}
        roots = [l for l in self.links if l not in children]
        check(len(roots) == 1, f"{path}: expected one root link, got {roots}")
        self.root = roots[0]

    def child_joints(self, link):
        return [j for j in self.joints.values() if j["parent"] == link]

    def link_inertia(self, link):
        """(m, c, I about c) in the link frame; a link without <inertial> is massless."""
        e = self.links[link].find("inertial")
        if e is None:
            return 0.0, np.zeros(3), np.zeros((3, 3))
        rot, c = origin(e)
        m = float(e.find("mass").get("value"))
        a = e.find("inertia").attrib
        ic = np.array(
            [
                [float(a["ixx"]), float(a["ixy"]), float(a["ixz"])],
                [float(a["ixy"]), float(a["iyy"]), float(a["iyz"])],
                [float(a["ixz"]), float(a["iyz"]), float(a["izz"])],
            ]
        )
        return m, c, rot @ ic @ rot.T

    def chain(self, locked):
        """Movable joints in chain order, and for each the links merged into its child."""
        chain, merged = [], []
        link = self.root
        while True:
            # A movable joint may hang below fixed/locked joints of the current body.
            body = self.rigid_body(link, locked)
            movable = [
                j
                for (l, _, _) in body
                for j in self.child_joints(l)
                if j["type"] in MOVABLE and j["name"] not in locked
            ]
            if chain:
                merged.append([l for (l, _, _) in body])
            if not movable:
                return chain, merged
            check(len(movable) == 1, f"tree branches into movable joints {[j['name'] for j in movable]}")
            chain.append(movable[0])
            link = movable[0]["child"]

    def rigid_body(self, link, locked):
        """Links rigidly attached to `link` (fixed joints, locked joints at q = 0), with their placements."""
        out, todo = [], [(link, np.eye(3), np.zeros(3))]
        while todo:
            l, rot, pos = todo.pop(0)
            out.append((l, rot, pos))
            for j in self.child_joints(l):
                if j["type"] == "fixed" or j["name"] in locked:
                    r, p = j["origin"]  # a locked joint at q = 0 is its origin
                    todo.append((j["child"], rot @ r, rot @ p + pos))
        return out

    def merged_params(self, link, locked):
        """arcgen parameters of the rigid body rooted at `link`, in `link`'s frame."""
        j = np.zeros((3, 3))
        first = np.zeros(3)
        mass = 0.0
        for l, rot, pos in self.rigid_body(link, locked):
            m, c, ic = self.link_inertia(l)
            c = rot @ c + pos
            j += rot @ ic @ rot.T + m * (c @ c * np.eye(3) - np.outer(c, c))
            first += m * c
            mass += m
        return np.array([j[0, 0], j[1, 1], j[2, 2], j[0, 1], j[0, 2], j[1, 2], *first, mass])

    def placement_to_joint(self, joint, locked):
        """Placement of `joint`'s frame in its parent moving link's frame (through fixed joints)."""
        rot, pos = joint["origin"]
        link = joint["parent"]
        while True:
            into = [j for j in self.joints.values() if j["child"] == link]
            if not into or (into[0]["type"] in MOVABLE and into[0]["name"] not in locked):
                return rot, pos
            r, p = into[0]["origin"]
            rot, pos = r @ rot, r @ pos + p
            link = into[0]["parent"]


def limits(joint):
    lim = joint["limit"]
    get = lambda k: float(lim.get(k)) if lim is not None and lim.get(k) is not None else None
    out = {"lower": get("lower"), "upper": get("upper"), "effort": get("effort"), "velocity": get("velocity")}
    if joint["type"] == "continuous":
        out["lower"] = out["upper"] = None
    return out


# ---------------------------------------------------------------- Pinocchio


def build(urdf_path, locked):
    full = pin.buildModelFromUrdf(urdf_path)
    ids = []
    for name in locked:
        check(full.existJointName(name), f"no joint {name} to lock")
        ids.append(full.getJointId(name))
    if not ids:
        model = full
    else:
        q0 = pin.neutral(full)
        for i in ids:
            check(full.nqs[i] == 1, f"locked joint {full.names[i]} is not 1-dof")
            q0[full.idx_qs[i]] = 0.0
        model = pin.buildReducedModel(full, ids, q0)
    model.gravity = pin.Motion(GRAVITY.copy(), np.zeros(3))  # Motion(linear, angular)
    check(np.array_equal(model.gravity.linear, GRAVITY) and not np.any(model.gravity.angular),
          "gravity not set")
    check(not np.any(model.armature), "armature would enter rnea/crba")
    return model


def pin_q(model, angles):
    """Pinocchio's q from one angle (or displacement) per joint."""
    q = np.zeros(model.nq)
    for i in range(1, model.njoints):
        k, iq = model.idx_vs[i], model.idx_qs[i]
        if model.nqs[i] == 1:
            q[iq] = angles[k]
        elif model.nqs[i] == 2 and model.nvs[i] == 1:  # continuous: (cos, sin)
            q[iq], q[iq + 1] = math.cos(angles[k]), math.sin(angles[k])
        else:
            fail(f"joint {model.names[i]}: nq {model.nqs[i]}, nv {model.nvs[i]}")
    return q


def rel_err(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(1.0, np.linalg.norm(b))


def make(name, allow_versions):
    rel_urdf, pkg_urdf, locked = ROBOTS[name]
    path = os.path.join(REPO, rel_urdf)
    with open(path, "rb") as f:
        data = f.read()
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        pkg = dist.locate_file(f"cmeel.prefix/share/example-robot-data/robots/{pkg_urdf}")
        if os.path.exists(pkg):
            with open(pkg, "rb") as f:
                check(f.read() == data, f"{rel_urdf} differs from example-robot-data's {pkg_urdf}")
    except importlib.metadata.PackageNotFoundError:
        pass

    urdf = Urdf(path)
    chain, merged = urdf.chain(locked)
    model = build(path, locked)
    n = model.nv
    check(model.njoints == n + 1, "reduced model has joints of more than one dof")
    check([model.names[i] for i in range(1, model.njoints)] == [j["name"] for j in chain],
          f"Pinocchio joints {list(model.names)[1:]} != URDF chain {[j['name'] for j in chain]}")
    for i in range(1, model.njoints):
        check(model.parents[i] == i - 1, f"{model.names[i]}: model is not a serial chain")

    # Joint placements and axes agree with the URDF read independently.
    for i, j in enumerate(chain, start=1):
        rot, pos = urdf.placement_to_joint(j, locked)
        pl = model.jointPlacements[i]
        check(np.allclose(pl.rotation, rot, atol=1e-15) and np.allclose(pl.translation, pos, atol=1e-15),
              f"{j['name']}: placement differs from the URDF")
        ax = j["axis"] / np.linalg.norm(j["axis"])
        s = motion_subspace(model, i)
        lin, ang = (ax, np.zeros(3)) if j["type"] == "prismatic" else (np.zeros(3), ax)
        check(np.allclose(s, np.concatenate([lin, ang]), rtol=0, atol=1e-12),
              f"{j['name']}: motion subspace {s} != URDF axis {ax} ({model.joints[i].shortname()})")

    # Parameters: Pinocchio's merged inertias, permuted; checked against the URDF merge.
    params = []
    for i, j in enumerate(chain, start=1):
        a = to_arcgen(model.inertias[i])
        check(np.all(np.isfinite(a)), f"{j['name']}: non-finite inertia")
        check(np.allclose(from_arcgen(a).matrix(), model.inertias[i].matrix(), rtol=0, atol=1e-14),
              f"{j['name']}: permuted params do not give back the model's inertia")
        mine = urdf.merged_params(j["child"], locked)
        check(np.allclose(a, mine, rtol=1e-12, atol=1e-14),
              f"{j['name']}: Pinocchio params {a} != URDF merge {mine}")
        params.append(a)
    flat = np.concatenate(params)

    lims = [limits(j) for j in chain]
    lo = np.array([l["lower"] if l["lower"] is not None else -math.pi for l in lims])
    hi = np.array([l["upper"] if l["upper"] is not None else math.pi for l in lims])
    check(np.all(lo < hi), "empty joint range")

    rng = np.random.default_rng(SEED)
    dat = model.createData()

    def draw(with_rates=True):
        q = rng.uniform(lo, hi)
        if not with_rates:
            return q, None, None
        return q, rng.uniform(-2.0, 2.0, n), rng.uniform(-4.0, 4.0, n)

    rnea = []
    for _ in range(N_RNEA):
        q, qd, qdd = draw()
        tau = pin.rnea(model, dat, pin_q(model, q), qd, qdd).copy()
        check(np.all(np.isfinite(tau)), "non-finite tau")
        rnea.append({"q": q.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist(), "tau": tau.tolist()})

    crba = []
    for _ in range(N_CRBA):
        q, _, _ = draw(False)
        m_up = pin.crba(model, dat, pin_q(model, q)).copy()
        m = np.triu(m_up) + np.triu(m_up, 1).T
        x = rng.uniform(-1.0, 1.0, n)  # drawn after q; used only for the check below
        pq = pin_q(model, q)
        lhs = pin.rnea(model, dat, pq, np.zeros(n), x) - pin.rnea(model, dat, pq, np.zeros(n), np.zeros(n))
        check(rel_err(m @ x, lhs) < 1e-10, "M qdd != rnea difference")
        check(np.all(np.linalg.eigvalsh(m) > 0), "M not positive definite")
        crba.append({"q": q.tolist(), "M": m.tolist()})

    regressor = []
    for _ in range(N_REGRESSOR):
        q, qd, qdd = draw()
        pq = pin_q(model, q)
        y_pin = pin.computeJointTorqueRegressor(model, dat, pq, qd, qdd).copy()
        check(y_pin.shape == (n, 10 * n), f"regressor shape {y_pin.shape}")
        cols = np.concatenate([10 * k + np.array(PERM) for k in range(n)])
        y = y_pin[:, cols]
        tau = pin.rnea(model, dat, pq, qd, qdd)
        check(rel_err(y @ flat, tau) < 1e-10, f"Y a != rnea (rel {rel_err(y @ flat, tau)})")
        regressor.append({"q": q.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist(), "Y": y.tolist()})

    return {
        "generator": "tests/data/make_pinocchio_vectors.py",
        "versions": versions(allow_versions),
        "urdf": rel_urdf,
        "urdf_sha256": hashlib.sha256(data).hexdigest(),
        "seed": SEED,
        "locked": locked,
        "joints": [j["name"] for j in chain],
        "links": [j["child"] for j in chain],
        "merged": merged,
        "limits": lims,
        "gravity": GRAVITY.tolist(),
        "params": [p.tolist() for p in params],
        "rnea": rnea,
        "crba": crba,
        "regressor": regressor,
    }


def motion_subspace(model, i):
    """Joint i's motion subspace [v; w] in its own frame (its local Jacobian column)."""
    d = model.createData()
    pin.computeJointJacobians(model, d, pin.neutral(model))
    return pin.getJointJacobian(model, d, i, pin.LOCAL)[:, model.idx_vs[i]].copy()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--allow-other-versions", action="store_true")
    ap.add_argument("robots", nargs="*", default=list(ROBOTS))
    args = ap.parse_args()
    check_dynamic_parameter_order()
    out_dir = os.path.join(REPO, "tests", "data", "pinocchio")
    os.makedirs(out_dir, exist_ok=True)
    for name in args.robots:
        doc = make(name, args.allow_other_versions)
        text = json.dumps(doc, allow_nan=False, indent=1)
        with open(os.path.join(out_dir, f"{name}.json"), "w") as f:
            f.write(text + "\n")
        n = len(doc["joints"])
        print(f"{name}: dof {n}, {len(text)} bytes, tau[0] = {doc['rnea'][0]['tau']}")


if __name__ == "__main__":
    main()
