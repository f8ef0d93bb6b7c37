#!/usr/bin/env python3
"""Pinocchio's model of one robot, for benches/peers/harness.cpp.

Usage (run.sh calls it after casadi_law.py, which writes OUT/R/inputs.txt):

    python benches/peers/pin_model.py --robot panda --out target/peers \
        --lib target/release/libarcgen_c.so --arcgen target/release/arcgen

Pinocchio (the `pin` wheel) loads the URDF with pin.buildModelFromUrdf:

- a DH robot (puma560): the URDF arcgen writes for it (`arcgen export --robot R`, saved as
  OUT/R/R.urdf), whose joint origins are the DH frames split around each joint's motion;
- a URDF robot: the committed file its TOML names (robots/urdf/*.urdf), with the joints the TOML
  locks removed by pin.buildReducedModel at q = 0 (Panda's two fingers); fixed joints are merged
  by the parser. That is the reduction arcgen's importer does (README, "URDF robots").

Gravity is set from the robot file (a URDF carries none).

The model is written to OUT/R/pin_model.txt as plain numbers (joint type, parent, placement,
inertia per joint; gravity), which the harness rebuilds with Model::addJoint and
appendBodyToJoint. The harness compiles Pinocchio's headers itself with the benchmark's flags
(-O3 -march=native), rather than calling the wheel's precompiled libraries: it needs no model
object to cross a library boundary built with other flags (Eigen's alignment differs under AVX).

Checked here (exit status 1 otherwise): the model's RNEA on the harness inputs (q, qd, qdd_d of
each) against arcgen_inverse_dynamics (the robot file's parameters) to 1e-9 relative; Y a = RNEA
for Pinocchio's joint torque regressor and the model's own parameters; for a URDF robot, that
Pinocchio's parameters are arcgen's (same link frames; Pinocchio's order
[m, mc, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] permuted) to 1e-12. The wheel's RNEA torques are written to
OUT/R/pin_rnea.txt: the harness's rebuilt model must reproduce them to 1e-12.
"""

import argparse
import json
import os
import sys
import tomllib

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model as M  # noqa: E402

# Pinocchio's dynamic parameter i is arcgen's parameter PIN_FROM_ARCGEN[i].
PIN_FROM_ARCGEN = [9, 6, 7, 8, 0, 3, 1, 4, 5, 2]
JOINT_TYPES = {
    "JointModelRX": "RX",
    "JointModelRY": "RY",
    "JointModelRZ": "RZ",
    "JointModelPX": "PX",
    "JointModelPY": "PY",
    "JointModelPZ": "PZ",
    "JointModelRevoluteUnaligned": "RU",
    "JointModelPrismaticUnaligned": "PU",
}


def load(repo, name, arcgen_bin, out_dir):
    """Pinocchio's model of robot `name`, where it came from, and whether its joint frames are
    arcgen's link frames. Gravity is the robot file's (a URDF has none; Pinocchio's default is
    (0, 0, -9.81), which is not every robot's)."""
    with open(os.path.join(repo, "robots", f"{name}.toml"), "rb") as f:
        spec = tomllib.load(f)
    model, source, same_frames = load_urdf(repo, name, arcgen_bin, out_dir, spec)
    model.gravity.linear = np.array([float(g) for g in spec.get("gravity", [0.0, 0.0, -9.81])])
    return model, source, same_frames


def load_urdf(repo, name, arcgen_bin, out_dir, spec):
    if "urdf" in spec:
        path = os.path.normpath(os.path.join(repo, "robots", spec["urdf"]))
        full = pin.buildModelFromUrdf(path)
        lock = spec.get("lock", [])
        if lock:
            ids = [full.getJointId(j) for j in lock]
            if any(i >= full.njoints for i in ids):
                sys.exit(f"{name}: a joint of lock = {lock} is not in {path}")
            full = pin.buildReducedModel(full, ids, pin.neutral(full))
        source = os.path.relpath(path, repo) + (f", reduced with {lock} locked at 0" if lock else "")
        return full, source, True
    import subprocess

    text = subprocess.run([arcgen_bin, "export", "--robot", name], check=True, capture_output=True, text=True).stdout
    path = os.path.join(out_dir, f"{name}.urdf")
    with open(path, "w") as f:
        f.write(text)
    return pin.buildModelFromUrdf(path), f"`arcgen export --robot {name}` ({path})", False


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", required=True)
    ap.add_argument("--out", default="target/peers")
    ap.add_argument("--lib", default="target/release/libarcgen_c.so")
    ap.add_argument("--arcgen", default="target/release/arcgen")
    ap.add_argument("--repo", default=".")
    args = ap.parse_args()
    name = args.robot
    out_dir = os.path.join(args.out, name)
    if not os.path.exists(os.path.join(out_dir, "inputs.txt")):
        sys.exit(f"{name}: no {out_dir}/inputs.txt; run casadi_law.py for this robot first")
    arcgen = M.Arcgen(args.lib)
    n = arcgen.dof(name)

    model, source, same_frames = load(args.repo, name, args.arcgen, out_dir)
    if model.nq != n or model.nv != n or model.njoints != n + 1:
        sys.exit(f"{name}: Pinocchio's model has nq {model.nq}, nv {model.nv}, {model.njoints - 1} joints; arcgen has {n}")
    data = model.createData()

    lines = [f"pinocchio-model {n}", "gravity " + " ".join(repr(float(g)) for g in model.gravity.linear)]
    for i in range(1, model.njoints):
        joint = model.joints[i]
        kind = JOINT_TYPES.get(joint.shortname())
        if kind is None:
            sys.exit(f"{name}: joint {model.names[i]} is a {joint.shortname()}, which the harness does not rebuild")
        axis = [0.0, 0.0, 0.0]
        if kind in ("RU", "PU"):
            axis = list(joint.extract().axis)
        placement, inertia = model.jointPlacements[i], model.inertias[i]
        numbers = (
            [model.parents[i]]
            + axis
            + list(placement.rotation.ravel())  # row-major
            + list(placement.translation)
            + [inertia.mass]
            + list(inertia.lever)
            + [inertia.inertia[a, b] for a, b in ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))]
        )
        lines.append(f"joint {kind} {model.names[i]} " + " ".join(repr(float(x)) for x in numbers))
    with open(os.path.join(out_dir, "pin_model.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")

    params_pin = np.concatenate([model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)])
    a_nominal = np.array(arcgen.params(name))
    params_err = None
    if same_frames:
        converted = np.concatenate([a_nominal[10 * k : 10 * k + 10][PIN_FROM_ARCGEN] for k in range(n)])
        params_err = float(np.max(np.abs(converted - params_pin)) / np.max(np.abs(params_pin)))
        if params_err > 1e-12:
            sys.exit(f"{name}: Pinocchio's parameters differ from arcgen's by {params_err:.2e} (relative)")

    inputs = [[float(x) for x in line.split()] for line in open(os.path.join(out_dir, "inputs.txt"))]
    worst_id, worst_y, rows = 0.0, 0.0, []
    for x in inputs:
        q, qd, qdd = np.array(x[0:n]), np.array(x[n : 2 * n]), np.array(x[4 * n : 5 * n])
        tau = pin.rnea(model, data, q, qd, qdd).copy()
        rows.append(list(tau))
        ref = arcgen.inverse_dynamics(name, list(q), list(qd), list(qdd))
        worst_id = max(worst_id, M.rel_err(list(tau), ref))
        y = pin.computeJointTorqueRegressor(model, data, q, qd, qdd)
        worst_y = max(worst_y, M.rel_err(list(y @ params_pin), list(tau)))
    M.write_rows(os.path.join(out_dir, "pin_rnea.txt"), rows)
    report = {
        "robot": name,
        "pinocchio": pin.__version__,
        "urdf": source,
        "joints": [model.joints[i].shortname() for i in range(1, model.njoints)],
        "rnea_vs_arcgen_id_max_rel_err": worst_id,
        "regressor_times_params_vs_rnea_max_rel_err": worst_y,
        "params_vs_arcgen_max_rel_err": params_err,
    }
    with open(os.path.join(out_dir, "pinocchio.json"), "w") as f:
        json.dump(report, f, indent=1)
    print(
        f"{name}: Pinocchio {pin.__version__} from {source}: joints {' '.join(report['joints'])}; "
        f"RNEA vs arcgen ID {worst_id:.1e}, Y a vs RNEA {worst_y:.1e}"
        + (f", parameters vs arcgen {params_err:.1e}" if params_err is not None else "")
        + " (norm-wise relative)"
    )
    if worst_id > 1e-9 or worst_y > 1e-9:
        sys.exit(f"{name}: Pinocchio's model does not match arcgen's (tolerance 1e-9)")


if __name__ == "__main__":
    main()
