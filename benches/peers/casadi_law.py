#!/usr/bin/env python3
"""CasADi's SX graph of arcgen's Slotine-Li law for one robot, checked against arcgen's kernel,
then exported as C for benches/peers/harness.cpp.

Usage (run.sh calls it; from the repository root, in the peers venv):

    python benches/peers/casadi_law.py --robot puma560 --out target/peers \
        --lib target/release/libarcgen_c.so --arcgen target/release/arcgen

What it builds, for robot R with n joints:

- `R_law_cse`, `R_law_nocse`: the law of DEVELOPERS.md, traced over casadi.SX exactly as
  codegen/src/law.rs traces it over arcgen's symbols (same formulas, same order, the ½ of the
  regressor bracket in v once per link, the same dense 6x6 products whose zeros fold). The robot's
  constants are SX constants: DH twists through exact_sin_cos, URDF origins folded within 1e-9 rad
  of k pi/2, joint axes and the R_i bases as numbers, gravity as w'_0 (see model.py). Input: one
  vector of 27n in arcgen_law's flat layout (q, qd, q_d, qd_d, qdd_d, lambda, kd; P, â). Outputs:
  tau (n) and adot (10n). `_cse` is the Function built with CasADi's `cse` option (common
  subexpression elimination over the whole graph); `_nocse` the graph as traced (CasADi's own
  simplifications only: x*0, x*1, x+0, constant folding, -(-x), ...).
- `R_id`: torques-only inverse dynamics for context: Featherstone's RNEA in the same link
  frames (v, a upward; f = I a + v x* I v; forces down; tau = d' F), the robot's nominal
  parameters (arcgen_robot_params) folded in as SX constants, inputs q, qd, qdd (n each, three
  arguments), output tau; built with `cse`.

Before anything is written, each Function is evaluated by CasADi on --states random inputs
(model.random_inputs, seed --seed) and compared with arcgen's kernel through the C library
(arcgen_law, arcgen_inverse_dynamics via ctypes): the norm-wise relative error of tau and of
adot must be <= 1e-12 on every state, or the script exits with status 1.

Written to OUT/R/: law_cse.c, law_nocse.c, id.c (casadi.CodeGenerator, default options, C89 with
`casadi_real` = double), inputs.txt (--inputs random law inputs for the harness, one per line),
casadi.json (op counts of each Function by CasADi operation, the check's largest errors, versions).
"""

import argparse
import json
import os
import sys
import time

import casadi as ca
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model as M  # noqa: E402

TOL = 1e-12

# ---------------------------------------------------------------- spatial algebra (codegen/src/spatial.rs)


def mat_vec(m, v):
    out = []
    for i in range(6):
        acc = m[i][0] * v[0]
        for j in range(1, 6):
            acc = acc + m[i][j] * v[j]
        out.append(acc)
    return out


def mat_t_vec(m, v):
    out = []
    for i in range(6):
        acc = m[0][i] * v[0]
        for j in range(1, 6):
            acc = acc + m[j][i] * v[j]
        out.append(acc)
    return out


def add(a, b):
    return [x + y for x, y in zip(a, b)]


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def scale(v, s):
    return [x * s for x in v]


def dot(a, b):
    acc = a[0] * b[0]
    for i in range(1, 6):
        acc = acc + a[i] * b[i]
    return acc


def skew(r):
    return [[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]]


def crm(v):
    w, u = skew(v[0:3]), skew(v[3:6])
    m = [[0.0] * 6 for _ in range(6)]
    for r in range(3):
        for c in range(3):
            m[r][c] = w[r][c]
            m[r + 3][c] = u[r][c]
            m[r + 3][c + 3] = w[r][c]
    return m


def crf(v):
    m = crm(v)
    return [[-m[c][r] for c in range(6)] for r in range(6)]


def mat3(a, b):
    return [[a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c] for c in range(3)] for r in range(3)]


def basis(i):
    """R_i: the spatial inertia with parameter i = 1 (controller/src/inertia.rs)."""
    r = [[0.0] * 6 for _ in range(6)]
    if i <= 2:
        r[i][i] = 1.0
    elif i <= 5:
        a, b = {3: (0, 1), 4: (0, 2), 5: (1, 2)}[i]
        r[a][b] = r[b][a] = 1.0
    elif i <= 8:
        e = [0.0, 0.0, 0.0]
        e[i - 6] = 1.0
        px = skew(e)
        for a in range(3):
            for b in range(3):
                r[a][b + 3] = px[a][b]
                r[a + 3][b] = -px[a][b]
    else:
        for a in range(3):
            r[a + 3][a + 3] = 1.0
    return r


def joint_axis(link):
    a = link.axis if link.geometry == "joint" else [0.0, 0.0, 1.0]
    return list(a) + [0.0] * 3 if link.joint == "revolute" else [0.0] * 3 + list(a)


def link_transform(link, q):
    """X_k = [E 0; -E p x E], E = R', from the rotation R and origin p of frame k in frame k-1."""
    if link.geometry in ("standard", "modified"):
        r, p = dh_frame(link, q)
    else:
        r, p = joint_frame(link, q)
    e = [[r[j][i] for j in range(3)] for i in range(3)]
    lower = mat3(e, skew(p))
    x = [[0.0] * 6 for _ in range(6)]
    for a in range(3):
        for b in range(3):
            x[a][b] = e[a][b]
            x[a + 3][b] = -lower[a][b]
            x[a + 3][b + 3] = e[a][b]
    return x


def dh_frame(link, q):
    if link.joint == "revolute":
        theta = q + link.theta if link.theta != 0.0 else q
        st, ct, d = ca.sin(theta), ca.cos(theta), link.d
    else:
        st, ct = M.exact_sin_cos(link.theta)
        d = q + link.d if link.d != 0.0 else q
    sa, ca_ = M.exact_sin_cos(link.alpha)
    a = link.a
    rz = [[ct, -st, 0.0], [st, ct, 0.0], [0.0, 0.0, 1.0]]
    rx = [[1.0, 0.0, 0.0], [0.0, ca_, -sa], [0.0, sa, ca_]]
    if link.geometry == "standard":
        return mat3(rz, rx), [a * ct, a * st, d]
    return mat3(rx, rz), [a, -(sa * d), ca_ * d]


def joint_frame(link, q):
    ro, po, axis = link.rotation, list(link.xyz), link.axis
    if link.joint == "revolute":
        s, c = ca.sin(q), ca.cos(q)
        cross = {(0, 1): -axis[2], (1, 0): axis[2], (0, 2): axis[1], (2, 0): -axis[1], (1, 2): -axis[0], (2, 1): axis[0]}
        rj = [
            [axis[i] * axis[j] + ((1.0 if i == j else 0.0) - axis[i] * axis[j]) * c + cross.get((i, j), 0.0) * s for j in range(3)]
            for i in range(3)
        ]
        return mat3(ro, rj), po
    moved = []
    for i in range(3):
        acc = po[i]
        for j in range(3):
            acc = acc + ro[i][j] * axis[j] * q
        moved.append(acc)
    return ro, moved


# ---------------------------------------------------------------- the law (codegen/src/law.rs)


def trace_law(robot, x):
    n = robot.dof
    Q, QD, QDES, QDDES, QDDDES, LAM, KD = (lambda k, b=b: x[b * n + k] for b in range(7))
    P = lambda j: x[7 * n + j]  # noqa: E731
    A = lambda j: x[17 * n + j]  # noqa: E731
    qd_r = [QDDES(k) - LAM(k) * (Q(k) - QDES(k)) for k in range(n)]
    qdd_r = [QDDDES(k) - LAM(k) * (QD(k) - QDDES(k)) for k in range(n)]
    s = [QD(k) - qd_r[k] for k in range(n)]

    g = robot.gravity
    v = [0.0] * 6
    w = [0.0] * 6
    wd = [0.0, 0.0, 0.0] + [-g[0], -g[1], -g[2]]
    xs, fs = [], []
    tau = [None] * n
    adot = [None] * (10 * n)
    for k, link in enumerate(robot.links):
        xk = link_transform(link, Q(k))
        d = joint_axis(link)
        v_prev = v
        if link.axis_in_parent():
            v = mat_vec(xk, add(v, scale(d, QD(k))))
            w = mat_vec(xk, add(w, scale(d, qd_r[k])))
            coriolis = mat_vec(crm(v_prev), scale(d, qd_r[k]))
            wd = mat_vec(xk, add(add(wd, scale(d, qdd_r[k])), coriolis))
        else:
            v = add(mat_vec(xk, v), scale(d, QD(k)))
            w = add(mat_vec(xk, w), scale(d, qd_r[k]))
            coriolis = mat_vec(crm(v), scale(d, qd_r[k]))
            wd = add(add(mat_vec(xk, wd), scale(d, qdd_r[k])), coriolis)
        e = sub(v, w)
        v_half = [0.5 * c for c in v]
        crf_v, crf_w, w_x_v = crf(v_half), crf(w), mat_vec(crm(w), v_half)
        f_link = []
        for i in range(10):
            r = basis(i)
            bracket = add(add(mat_vec(crf_v, mat_vec(r, w)), mat_vec(crf_w, mat_vec(r, v_half))), mat_vec(r, w_x_v))
            f = add(mat_vec(r, wd), bracket)
            j = 10 * k + i
            adot[j] = -(P(j) * dot(e, f))
            f_link.append(f)
        fs.append(f_link)
        xs.append(xk)

    big_f = [0.0] * 6
    for k in reversed(range(n)):
        if k + 1 < n:
            big_f = mat_t_vec(xs[k + 1], big_f)
        for i, f in enumerate(fs[k]):
            big_f = add(big_f, scale(f, A(10 * k + i)))
        link = robot.links[k]
        d = joint_axis(link)
        t = dot(d, mat_t_vec(xs[k], big_f)) if link.axis_in_parent() else dot(d, big_f)
        tau[k] = t - KD(k) * s[k]
    return tau, adot


def spatial_inertia(p):
    """I = sum_i R_i a_i = [[J, p x], [-p x, m 1]] from the ten parameters of one link."""
    m = [[0.0] * 6 for _ in range(6)]
    for i in range(10):
        r = basis(i)
        for a in range(6):
            for b in range(6):
                if r[a][b] != 0.0:
                    m[a][b] += r[a][b] * p[i]
    return m


def trace_rnea(robot, q, qd, qdd, params):
    """Featherstone's RNEA in arcgen's link frames, nominal parameters as constants."""
    n = robot.dof
    g = robot.gravity
    v = [0.0] * 6
    acc = [0.0, 0.0, 0.0] + [-g[0], -g[1], -g[2]]
    xs, fs = [], []
    for k, link in enumerate(robot.links):
        xk = link_transform(link, q[k])
        d = joint_axis(link)
        v_prev = v
        if link.axis_in_parent():
            v = mat_vec(xk, add(v, scale(d, qd[k])))
            acc = mat_vec(xk, add(add(acc, scale(d, qdd[k])), mat_vec(crm(v_prev), scale(d, qd[k]))))
        else:
            v = add(mat_vec(xk, v), scale(d, qd[k]))
            acc = add(add(mat_vec(xk, acc), scale(d, qdd[k])), mat_vec(crm(v), scale(d, qd[k])))
        inertia = spatial_inertia(params[10 * k : 10 * k + 10])
        fs.append(add(mat_vec(inertia, acc), mat_vec(crf(v), mat_vec(inertia, v))))
        xs.append(xk)
    tau = [None] * n
    big_f = [0.0] * 6
    for k in reversed(range(n)):
        if k + 1 < n:
            big_f = mat_t_vec(xs[k + 1], big_f)
        big_f = add(big_f, fs[k])
        link = robot.links[k]
        d = joint_axis(link)
        tau[k] = dot(d, mat_t_vec(xs[k], big_f)) if link.axis_in_parent() else dot(d, big_f)
    return tau


def as_sx(values):
    return ca.vertcat(*[ca.SX(v) if isinstance(v, float) else v for v in values])


# ---------------------------------------------------------------- op counts


OP_NAMES = {getattr(ca, name): name[3:].lower() for name in dir(ca) if name.startswith("OP_") and isinstance(getattr(ca, name), int)}


def op_counts(fun):
    """CasADi operations of an SX Function by kind (inputs, outputs and constants left out), and
    multiplications + additions as arcgen counts them (mul, twice, sq; add, sub)."""
    counts = {}
    for k in range(fun.n_instructions()):
        name = OP_NAMES.get(fun.instruction_id(k), str(fun.instruction_id(k)))
        if name in ("input", "output", "const", "parameter"):
            continue
        counts[name] = counts.get(name, 0) + 1
    mul = sum(counts.get(k, 0) for k in ("mul", "twice", "sq"))
    add_ = sum(counts.get(k, 0) for k in ("add", "sub"))
    return {"by_op": dict(sorted(counts.items())), "mul": mul, "add": add_, "mul_add": mul + add_, "total": sum(counts.values())}


# ---------------------------------------------------------------- main


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", required=True)
    ap.add_argument("--out", default="target/peers")
    ap.add_argument("--lib", default="target/release/libarcgen_c.so")
    ap.add_argument("--arcgen", default="target/release/arcgen")
    ap.add_argument("--repo", default=".")
    ap.add_argument("--states", type=int, default=100, help="random states of the correctness check")
    ap.add_argument("--inputs", type=int, default=64, help="random inputs written for the harness")
    ap.add_argument("--seed", type=int, default=2026)
    args = ap.parse_args()

    name = args.robot
    arcgen = M.Arcgen(args.lib)
    robot = M.load_robot(args.repo, name, args.arcgen)
    n = robot.dof
    if arcgen.dof(name) != n:
        sys.exit(f"{name}: {n} links read from {robot.source}, arcgen says {arcgen.dof(name)}")
    a_nominal = arcgen.params(name)
    out_dir = os.path.join(args.out, name)
    os.makedirs(out_dir, exist_ok=True)

    t0 = time.time()
    x = ca.SX.sym("x", 27 * n)
    xs = [x[i] for i in range(27 * n)]
    tau, adot = trace_law(robot, xs)
    tau, adot = as_sx(tau), as_sx(adot)
    law_nocse = ca.Function(f"{name}_law_nocse", [x], [tau, adot], ["x"], ["tau", "adot"])
    law_cse = ca.Function(f"{name}_law_cse", [x], [tau, adot], ["x"], ["tau", "adot"], {"cse": True})
    q, qd, qdd = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("qdd", n)
    tau_id = as_sx(trace_rnea(robot, [q[k] for k in range(n)], [qd[k] for k in range(n)], [qdd[k] for k in range(n)], a_nominal))
    rnea = ca.Function(f"{name}_id", [q, qd, qdd], [tau_id], ["q", "qd", "qdd"], ["tau"], {"cse": True})
    built = time.time() - t0

    # The check, before anything is written.
    rng = np.random.default_rng(args.seed)
    states = M.random_inputs(rng, n, a_nominal, args.states)
    worst = {"law_cse": [0.0, 0.0], "law_nocse": [0.0, 0.0], "id": 0.0}
    failures = []
    for idx, xv in enumerate(states):
        ref = arcgen.law(name, xv)
        ref_tau, ref_adot = ref[:n], ref[n:]
        for key, fun in (("law_cse", law_cse), ("law_nocse", law_nocse)):
            t, ad = fun(xv)
            t, ad = list(np.array(t).ravel()), list(np.array(ad).ravel())
            et, ea = M.rel_err(t, ref_tau), M.rel_err(ad, ref_adot)
            worst[key] = [max(worst[key][0], et), max(worst[key][1], ea)]
            if not (et <= TOL and ea <= TOL):
                failures.append(f"state {idx}: {key} tau rel err {et:.3e}, adot rel err {ea:.3e}")
        qv, qdv, qddv = xv[0:n], xv[n : 2 * n], xv[4 * n : 5 * n]
        ref_id = arcgen.inverse_dynamics(name, qv, qdv, qddv)
        t = list(np.array(rnea(qv, qdv, qddv)).ravel())
        e = M.rel_err(t, ref_id)
        worst["id"] = max(worst["id"], e)
        if not e <= TOL:
            failures.append(f"state {idx}: id tau rel err {e:.3e}")
    print(
        f"{name}: CasADi vs arcgen on {args.states} random states (norm-wise relative, tolerance {TOL:g}): "
        f"law cse tau {worst['law_cse'][0]:.1e} adot {worst['law_cse'][1]:.1e}; "
        f"law no-cse tau {worst['law_nocse'][0]:.1e} adot {worst['law_nocse'][1]:.1e}; "
        f"ID tau {worst['id']:.1e} (vs arcgen_inverse_dynamics)"
    )
    if failures:
        print(f"{name}: CasADi's graph is NOT arcgen's law:", file=sys.stderr)
        for f in failures[:20]:
            print("  " + f, file=sys.stderr)
        sys.exit(1)

    files = {"law_cse": law_cse, "law_nocse": law_nocse, "id": rnea}
    for stem, fun in files.items():
        cg = ca.CodeGenerator(f"{name}_{stem}.c")
        cg.add(fun)
        path = cg.generate(out_dir + os.sep)
        if not os.path.exists(os.path.join(out_dir, f"{name}_{stem}.c")):
            sys.exit(f"CasADi wrote {path}, not {name}_{stem}.c")

    rng = np.random.default_rng(args.seed + 1)
    M.write_rows(os.path.join(out_dir, "inputs.txt"), M.random_inputs(rng, n, a_nominal, args.inputs))

    report = {
        "robot": name,
        "dof": n,
        "geometry_from": robot.source,
        "casadi": ca.__version__,
        "arcgen": arcgen.version,
        "check": {"states": args.states, "seed": args.seed, "tolerance": TOL, "max_rel_err": worst},
        "ops": {key: op_counts(fun) for key, fun in files.items()},
        "build_seconds": round(built, 2),
    }
    with open(os.path.join(out_dir, "casadi.json"), "w") as f:
        json.dump(report, f, indent=1)
    ops = report["ops"]
    print(
        f"{name}: CasADi ops (mul+add): law cse {ops['law_cse']['mul_add']}, no-cse {ops['law_nocse']['mul_add']}, "
        f"ID {ops['id']['mul_add']}; C in {out_dir}/"
    )


if __name__ == "__main__":
    main()
