"""Tests of the arcgen Python module against the arcgen CLI, the raw law, and its own promises.

The CLI comparisons run the release binary through conftest.py's `cli` fixture (it skips
locally without target/release/arcgen, and fails under CI).
"""

import ast
import csv
import inspect
import json
import math
import threading
from pathlib import Path

import numpy as np
import pytest

import arcgen
import arcgen._native as native

REPO = Path(__file__).resolve().parents[2]
ROBOTS = sorted(p.stem for p in (REPO / "robots").glob("*.toml"))
STUBS = Path(arcgen.__file__).with_name("__init__.pyi")
STEP_ARGS = ["q", "qd", "q_d", "qd_d", "qdd_d"]
BLOCKS = ["q", "qd", "q_d", "qd_d", "qdd_d", "lambda", "kd", "p", "a"]


def bits(x):
    """The IEEE bit patterns of a float array (so -0.0 differs from 0.0 and NaNs compare)."""
    return np.ascontiguousarray(np.asarray(x, dtype=np.float64)).view(np.uint64)


def assert_bits_equal(actual, expected):
    assert actual.shape == np.shape(expected)
    np.testing.assert_array_equal(bits(actual), bits(expected))


def random_states(robot, count, seed):
    rng = np.random.default_rng(seed)
    n = arcgen.dof(robot)
    return [
        (rng.uniform(-math.pi, math.pi, n), rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)) for _ in range(count)
    ]


def flat_input(robot, q, qd, q_d, qd_d, qdd_d, lambda_, kd, p, a):
    """The law's flat input, laid out by hand as DEVELOPERS.md documents it."""
    n = arcgen.dof(robot)
    parts = [q, qd, q_d, qd_d, qdd_d, lambda_, kd, p, a]
    lengths = [n] * 7 + [10 * n] * 2
    for part, length in zip(parts, lengths):
        assert len(part) == length
    return np.concatenate([np.asarray(x, dtype=np.float64) for x in parts])


def wiggle(robot, k, rng_seed=3):
    """A measured state near the default trajectory at tick k (1 kHz), and the desired motion."""
    trajectory = arcgen.Trajectory(robot)
    q_d, qd_d, qdd_d = trajectory.eval(k * 1e-3)
    n = arcgen.dof(robot)
    phase = np.arange(n) + rng_seed
    q = q_d + 0.02 * np.sin(0.01 * k + phase)
    qd = qd_d + 0.1 * np.cos(0.013 * k + phase)
    return q, qd, q_d, qd_d, qdd_d


# --- the robots -------------------------------------------------------------------------------


def test_robots_are_the_robot_files():
    assert arcgen.robots() == sorted(arcgen.robots())
    assert sorted(arcgen.robots()) == ROBOTS


@pytest.mark.parametrize("robot", ROBOTS)
def test_robot_description(robot):
    n = arcgen.dof(robot)
    names = arcgen.joint_names(robot)
    assert len(names) == n and len(set(names)) == n and all(isinstance(s, str) for s in names)
    params = arcgen.params(robot)
    assert params.dtype == np.float64 and params.shape == (10 * n,)
    assert np.all(params[9::10] >= 0) and params[9::10].sum() > 0, "masses"
    limits = arcgen.limits(robot)
    assert [entry["joint"] for entry in limits] == names
    for entry in limits:
        assert set(entry) == {"joint", "q", "qd", "tau"}
        if entry["q"] is not None:
            lower, upper = entry["q"]
            assert lower < upper
        for key in ("qd", "tau"):
            assert entry[key] is None or entry[key] > 0


def test_limits_are_none_where_absent():
    ur5 = arcgen.limits("ur5")
    assert ur5[0]["tau"] == 150.0 and ur5[0]["q"] is not None
    assert any(entry[key] is None for robot in ROBOTS for entry in arcgen.limits(robot) for key in ("q", "qd", "tau"))


@pytest.mark.parametrize("robot", ROBOTS)
def test_robot_files_are_the_sources(robot):
    files = arcgen.robot_files(robot)
    assert files[0][0] == f"robots/{robot}.toml"
    for path, text in files:
        assert (REPO / path).read_text() == text
    is_urdf = "urdf =" in files[0][1]
    assert len(files) == (2 if is_urdf else 1)
    if is_urdf:
        assert files[1][0].endswith(".urdf")


@pytest.mark.parametrize("robot", ROBOTS)
def test_export_urdf_is_the_cli_export(cli, robot):
    text = arcgen.export_urdf(robot)
    assert text.startswith("<?xml") and "<robot" in text
    assert text == cli("export", "--robot", robot)


# --- dynamics ---------------------------------------------------------------------------------


@pytest.mark.parametrize("robot", ROBOTS)
def test_inverse_dynamics_is_bit_identical_to_the_cli(cli, robot):
    states = random_states(robot, 25, seed=sum(map(ord, robot)))
    lines = "".join(
        json.dumps({"q": q.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist()}) + "\n" for q, qd, qdd in states
    )
    for engine, function in [("generated", arcgen.inverse_dynamics), ("reference", arcgen.rnea)]:
        out = cli("dynamics", "--robot", robot, "--engine", engine, stdin=lines).splitlines()
        assert len(out) == len(states)
        for (q, qd, qdd), line in zip(states, out):
            expected = np.array(json.loads(line)["tau"], dtype=np.float64)
            assert_bits_equal(function(robot, q, qd, qdd), expected)


@pytest.mark.parametrize("robot", ROBOTS)
def test_dynamics_agree_with_each_other(robot):
    for q, qd, qdd in random_states(robot, 5, seed=11):
        tau = arcgen.rnea(robot, q, qd, qdd)
        np.testing.assert_allclose(arcgen.inverse_dynamics(robot, q, qd, qdd), tau, rtol=1e-9, atol=1e-9)
        h = arcgen.mass_matrix(robot, q)
        assert h.shape == (len(q), len(q))
        np.testing.assert_allclose(h, h.T, rtol=0, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(h) > 0)
        bias = arcgen.rnea(robot, q, qd, np.zeros_like(q))
        np.testing.assert_allclose(h @ qdd + bias, tau, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(
            arcgen.gravity(robot, q), arcgen.rnea(robot, q, np.zeros_like(q), np.zeros_like(q)), rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(arcgen.forward_dynamics(robot, q, qd, tau), qdd, rtol=1e-7, atol=1e-7)


def test_vectors_of_any_real_kind_are_accepted():
    q, qd, qdd = random_states("puma560", 1, seed=5)[0]
    expected = arcgen.inverse_dynamics("puma560", q, qd, qdd)
    q_ints = np.arange(6)
    as_ints = arcgen.inverse_dynamics("puma560", q_ints, qd, qdd)
    assert_bits_equal(as_ints, arcgen.inverse_dynamics("puma560", q_ints.astype(float), qd, qdd))
    for convert in (list, tuple, lambda v: np.repeat(v, 2)[::2]):
        assert_bits_equal(arcgen.inverse_dynamics("puma560", convert(q), convert(qd), convert(qdd)), expected)
    q32 = q.astype(np.float32)
    assert_bits_equal(
        arcgen.inverse_dynamics("puma560", q32, qd, qdd), arcgen.inverse_dynamics("puma560", q32.astype(float), qd, qdd)
    )
    assert_bits_equal(
        arcgen.gravity("planar2", range(2)), arcgen.gravity("planar2", [0.0, 1.0])
    )


# --- the raw law ------------------------------------------------------------------------------


@pytest.mark.parametrize("robot", ROBOTS)
def test_law_layout(robot):
    n = arcgen.dof(robot)
    layout = arcgen.law_layout(robot)
    assert list(layout["input"]) == BLOCKS
    start = 0
    for name in BLOCKS:
        length = 10 * n if name in ("p", "a") else n
        assert layout["input"][name] == slice(start, start + length, 1)
        start += length
    assert start == 27 * n
    assert layout["output"] == {"tau": slice(0, n, 1), "a_dot": slice(n, 11 * n, 1)}


@pytest.mark.parametrize("robot", ROBOTS)
def test_law_with_the_state_as_desired_is_inverse_dynamics(robot):
    n = arcgen.dof(robot)
    for q, qd, qdd in random_states(robot, 3, seed=2):
        zeros = np.zeros(n)
        flat = flat_input(robot, q, qd, q, qd, qdd, zeros, zeros, np.zeros(10 * n), arcgen.params(robot))
        out = arcgen.law(robot, flat)
        assert out.shape == (11 * n,)
        assert_bits_equal(out[:n], arcgen.inverse_dynamics(robot, q, qd, qdd))
        assert np.all(out[n:] == 0), "no adaptation with P = 0"


# --- the controller ---------------------------------------------------------------------------


@pytest.mark.parametrize("robot", ROBOTS)
def test_first_cycle_is_the_law_with_the_initial_estimates(robot):
    c = arcgen.Controller(robot)
    assert c.robot == robot and c.dof == arcgen.dof(robot) and c.period == 1e-3
    assert_bits_equal(c.estimates, arcgen.params(robot))
    assert_bits_equal(c.tau, np.zeros(c.dof))
    q, qd, q_d, qd_d, qdd_d = wiggle(robot, 17)
    flat = flat_input(robot, q, qd, q_d, qd_d, qdd_d, c.lambda_, c.kd, c.p, arcgen.params(robot))
    tau = c.step(q, qd, q_d, qd_d, qdd_d, 1e-3)
    assert tau.dtype == np.float64 and tau.shape == (c.dof,)
    assert_bits_equal(tau, arcgen.law(robot, flat)[: c.dof])
    assert_bits_equal(c.tau, tau)
    assert_bits_equal(c.last_input, flat)
    # The first cycle only records ȧ: the estimates are still the initial ones.
    assert_bits_equal(c.estimates, arcgen.params(robot))


@pytest.mark.parametrize("robot", ["planar2", "puma560", "stanford", "panda", "arm12"])
def test_controller_is_the_trapezoidal_law(robot):
    """The whole controller, rebuilt from `law`: â_k = â_{k−1} + dt/2 (ȧ_{k−1} + ȧ_k), and the
    torque from a second run with â_k, bit for bit over 300 cycles with varying dt. The
    adaptation gains are scaled down so that the estimates stay well inside the projection
    box about the nominal parameters, except for its documented floor: masses and diagonal
    inertias are kept non-negative (the PUMA 560's first link has zero mass)."""
    p = arcgen.default_gains(robot)["p"] * 1e-5
    c = arcgen.Controller(robot, p=p)
    n, gains = c.dof, (c.lambda_, c.kd, c.p)
    a, rate = arcgen.params(robot), None
    nonnegative = np.isin(np.arange(10 * n) % 10, [0, 1, 2, 9])
    for k in range(300):
        dt = 1e-3 * (1 + 0.25 * math.sin(k))
        state = wiggle(robot, k)
        out = arcgen.law(robot, flat_input(robot, *state, *gains, a))
        a_dot = out[n:]
        if rate is None:
            expected = out[:n]
        else:
            a = a + (0.5 * dt) * (rate + a_dot)
            a = np.where(nonnegative & (a < 0), 0.0, a)
            expected = arcgen.law(robot, flat_input(robot, *state, *gains, a))[:n]
        rate = a_dot
        tau = c.step(*state, dt)
        assert_bits_equal(tau, expected)
        assert_bits_equal(c.estimates, a)
    assert np.any(c.estimates != arcgen.params(robot)), "the estimates moved"


@pytest.mark.parametrize("robot", ["planar2", "puma560", "xarm7"])
def test_every_torque_is_the_law_of_the_last_input(robot):
    """With the default gains (the projection box active): each cycle's torque is the law's
    with the estimates the controller reports."""
    c = arcgen.Controller(robot)
    n, blocks = c.dof, arcgen.law_layout(robot)["input"]
    for k in range(300):
        tau = c.step(*wiggle(robot, k), 1e-3)
        flat = c.last_input
        assert_bits_equal(flat[blocks["a"]], c.estimates)
        assert_bits_equal(arcgen.law(robot, flat)[:n], tau)
    assert np.any(c.estimates != arcgen.params(robot)), "the estimates moved"


def simulate_first_tick(cli, tmp_path, robot, *options):
    """The first recorded tick of an `arcgen simulate` run, as a CSV row."""
    path = tmp_path / f"{robot}.csv"
    cli("simulate", "--robot", robot, "--csv", str(path), "--record-every", "10", *options)
    with open(path, newline="") as f:
        row = next(csv.DictReader(f))
    assert float(row["t"]) == 0.0
    return row


def assert_first_tick(row, c):
    """The plant starts exactly on the trajectory at rest, so the first tick's measured state is
    known exactly: the CLI's adaptive torque must then be `c`'s, bit for bit, and so must the
    estimates (the nominal parameters: the first cycle does not integrate)."""
    n = c.dof
    q_d, qd_d, qdd_d = arcgen.Trajectory(c.robot).eval(0.0)
    assert_bits_equal(q_d, [float(row[f"q_d{j}"]) for j in range(n)])
    tau = c.step(q_d, qd_d, q_d, qd_d, qdd_d, 1e-3)
    assert_bits_equal(tau, [float(row[f"adaptive_tau{j}"]) for j in range(n)])
    columns = [name for name in row if name[0] == "a" and name[1].isdigit()]
    assert len(columns) == 10 * n
    assert_bits_equal(c.estimates, [float(row[name]) for name in columns])


def test_default_controller_is_arcgen_simulate(cli, tmp_path):
    """`Controller(robot)` is the adaptive controller of `arcgen simulate`'s default run."""
    row = simulate_first_tick(cli, tmp_path, "puma560")
    assert_first_tick(row, arcgen.Controller("puma560"))


@pytest.mark.parametrize("robot", ROBOTS)
def test_default_gains_are_arcgen_simulate(cli, tmp_path, robot):
    """`default_gains(robot, period, duration)` are the gains of
    `arcgen simulate --robot ROBOT --rate 1/period --duration DURATION` (a short run: the gains
    are sampled over min(duration, 20 s) of the trajectory)."""
    row = simulate_first_tick(cli, tmp_path, robot, "--duration", "0.05", "--rate", "500")
    gains = arcgen.default_gains(robot, period=2e-3, duration=0.05)
    assert np.any(gains["kd"] != arcgen.default_gains(robot, period=2e-3)["kd"]) or robot == "planar2"
    assert_first_tick(row, arcgen.Controller(robot, **gains))


@pytest.mark.parametrize("kind,seed", [("multisine", 1), ("quintic", 7)])
def test_trajectory_is_arcgen_simulate(cli, tmp_path, kind, seed):
    path = tmp_path / "run.csv"
    cli(
        "simulate", "--robot", "puma560", "--duration", "3", "--trajectory", kind, "--seed", str(seed),
        "--csv", str(path), "--record-every", "37",
    )
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 50
    trajectory = arcgen.Trajectory("puma560", kind=kind, duration=3.0, seed=seed)
    for row in rows:
        q_d, _, _ = trajectory.eval(float(row["t"]))
        assert_bits_equal(q_d, [float(row[f"q_d{j}"]) for j in range(6)])


def test_controllers_are_deterministic():
    gains = arcgen.default_gains("puma560")
    one = arcgen.Controller("puma560", **gains)
    two = arcgen.Controller("puma560", lambda_=gains["lambda_"], kd=gains["kd"], p=gains["p"])
    for k in range(200):
        state = wiggle("puma560", k)
        assert_bits_equal(one.step(*state, 1e-3), two.step(*state, 1e-3))
    assert_bits_equal(one.estimates, two.estimates)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("period", [1e-3, 2e-3])
def test_default_gains_are_the_controllers(robot, period):
    gains = arcgen.default_gains(robot, period=period)
    c = arcgen.Controller(robot, period=period)
    n = c.dof
    assert set(gains) == {"lambda_", "kd", "p"}
    assert_bits_equal(c.lambda_, gains["lambda_"])
    assert_bits_equal(c.kd, gains["kd"])
    assert_bits_equal(c.p, gains["p"])
    assert gains["lambda_"].shape == (n,) and gains["p"].shape == (10 * n,)
    assert np.all(gains["kd"] > 0) and np.all(gains["p"] > 0)


def test_given_gains_replace_the_defaults():
    defaults = arcgen.default_gains("puma560")
    kd = np.full(6, 0.5)
    c = arcgen.Controller("puma560", kd=kd)
    assert_bits_equal(c.kd, kd)
    assert_bits_equal(c.lambda_, defaults["lambda_"])
    assert_bits_equal(c.p, defaults["p"])
    c = arcgen.Controller("planar2", lambda_=[1, 2], kd=(3, 4), p=np.arange(20))
    assert_bits_equal(c.lambda_, [1.0, 2.0])
    assert_bits_equal(c.kd, [3.0, 4.0])
    assert_bits_equal(c.p, np.arange(20.0))
    c.set_gains([5, 6], [7, 8], np.ones(20))
    assert_bits_equal(c.lambda_, [5.0, 6.0])
    assert_bits_equal(c.p, np.ones(20))
    state = wiggle("planar2", 0)
    flat = flat_input("planar2", *state, [5, 6], [7, 8], np.ones(20), arcgen.params("planar2"))
    assert_bits_equal(c.step(*state, 1e-3), arcgen.law("planar2", flat)[:2])


def gravity_hold(c, q):
    """The safe torque after a rejection: the law at rest at q with the current estimates."""
    n = c.dof
    zeros = np.zeros(n)
    flat = flat_input(c.robot, q, zeros, q, zeros, zeros, c.lambda_, c.kd, c.p, c.estimates)
    return arcgen.law(c.robot, flat)[:n]


def run_a_while(robot="puma560", cycles=50):
    c = arcgen.Controller(robot)
    for k in range(cycles):
        state = wiggle(robot, k)
        c.step(*state, 1e-3)
    return c, state


def test_rejected_step_commands_gravity_hold_and_keeps_the_estimates():
    c, state = run_a_while()
    before = c.estimates.copy()
    assert np.any(before != arcgen.params("puma560"))
    bad = list(state)
    bad[0] = bad[0].copy()
    bad[0][2] = np.nan
    with pytest.raises(ValueError, match=r"`q\[2\]` is NaN"):
        c.step(*bad, 1e-3)
    assert_bits_equal(c.estimates, before)
    assert_bits_equal(c.tau, gravity_hold(c, state[0]))
    # The next accepted cycle restarts the integration: it records ȧ and leaves â alone.
    c.step(*wiggle("puma560", 50), 1e-3)
    assert_bits_equal(c.estimates, before)
    c.step(*wiggle("puma560", 51), 1e-3)
    assert np.any(c.estimates != before)


def test_safe_torque_with_the_nominal_estimates_is_gravity():
    c = arcgen.Controller("puma560")
    state = wiggle("puma560", 0)
    c.step(*state, 1e-3)
    with pytest.raises(ValueError, match="`qd_d`"):
        c.step(state[0], state[1], state[2], [0.0] * 5, state[4], 1e-3)
    np.testing.assert_allclose(c.tau, arcgen.gravity("puma560", state[0]), rtol=1e-9, atol=1e-9)


def test_rejected_first_step_commands_zero_torque():
    c = arcgen.Controller("planar2")
    with pytest.raises(ValueError, match="`dt`"):
        c.step([0, 0], [0, 0], [0, 0], [0, 0], [0, 0], 0.0)
    assert_bits_equal(c.tau, np.zeros(2))
    assert_bits_equal(c.estimates, arcgen.params("planar2"))


def bad_vectors(n):
    """(value, exception, message pattern) for one vector argument of an n-joint robot."""
    return [
        (np.zeros(n - 1), ValueError, f"has {n - 1} entries, robot `puma560` needs {n}"),
        (np.zeros(n + 1), ValueError, f"has {n + 1} entries"),
        ([], ValueError, "has 0 entries"),
        ([0.0] * (n - 1) + [math.nan], ValueError, rf"\[{n - 1}\]` is NaN, not a finite number"),
        ([math.inf] + [0.0] * (n - 1), ValueError, r"\[0\]` is inf, not a finite number"),
        ([0.0, -math.inf] + [0.0] * (n - 2), ValueError, r"\[1\]` is -inf, not a finite number"),
        (np.zeros((2, n)), ValueError, r"must be 1-D, got an array of shape \(2, 6\)"),
        ([[0.0] * n] * 2, ValueError, "must be 1-D"),
        ("abcdef", TypeError, "must be a 1-D sequence of real numbers, not str"),
        (None, TypeError, "not NoneType"),
        (3.0, TypeError, "not float"),
        (["a"] + [0.0] * (n - 1), TypeError, r"\[0\]` must be a real number, not str"),
        ([None] * n, TypeError, r"\[0\]` must be a real number, not NoneType"),
        (np.zeros(n, dtype=complex), TypeError, "dtype complex128"),
        (np.array(["x"] * n), TypeError, "must hold real numbers"),
        ({"q": 1}, TypeError, "not dict"),
    ]


@pytest.mark.parametrize("position", range(5))
@pytest.mark.parametrize("case", range(len(bad_vectors(6))))
def test_every_bad_step_vector_is_rejected_by_name(position, case):
    c, state = run_a_while(cycles=5)
    value, error, pattern = bad_vectors(6)[case]
    before, hold = c.estimates.copy(), gravity_hold(c, state[0])
    args = list(state)
    args[position] = value
    name = STEP_ARGS[position]
    with pytest.raises(error) as raised:
        c.step(*args, 1e-3)
    assert f"`{name}" in str(raised.value)
    assert raised.match(pattern)
    assert_bits_equal(c.estimates, before)
    assert_bits_equal(c.tau, hold)


@pytest.mark.parametrize(
    "dt,error",
    [(0.0, ValueError), (-1e-3, ValueError), (math.nan, ValueError), (math.inf, ValueError),
     (-math.inf, ValueError), ("0.001", TypeError), (None, TypeError), ([1e-3], TypeError)],
)
def test_bad_dt_is_rejected(dt, error):
    c, state = run_a_while(cycles=5)
    before, hold = c.estimates.copy(), gravity_hold(c, state[0])
    with pytest.raises(error, match="`dt`"):
        c.step(*state, dt)
    assert_bits_equal(c.estimates, before)
    assert_bits_equal(c.tau, hold)


def test_step_needs_every_argument():
    c = arcgen.Controller("planar2")
    with pytest.raises(TypeError):
        c.step([0, 0], [0, 0], [0, 0], [0, 0], [0, 0])


def test_estimates_setter():
    c, state = run_a_while(cycles=5)
    n = c.dof
    new = arcgen.params("puma560") * 1.5
    c.estimates = new
    assert_bits_equal(c.estimates, new)
    c.estimates = list(new)
    assert_bits_equal(c.estimates, new)
    # New estimates restart the integration, and the next torque uses them.
    c.step(*state, 1e-3)
    assert_bits_equal(c.estimates, new)
    assert_bits_equal(c.tau, arcgen.law("puma560", flat_input("puma560", *state, c.lambda_, c.kd, c.p, new))[:n])
    for value, error, pattern in [
        (new[:-1], ValueError, "`estimates` has 59 entries, robot `puma560` needs 60 .ten per link."),
        (np.append(new, 1.0), ValueError, "`estimates` has 61 entries"),
        (np.where(np.arange(60) == 7, np.nan, new), ValueError, r"`estimates\[7\]` is NaN"),
        (np.where(np.arange(60) == 0, -np.inf, new), ValueError, r"`estimates\[0\]` is -inf"),
        ("x" * 60, TypeError, "`estimates` must be a 1-D sequence"),
        (None, TypeError, "`estimates`"),
        (np.zeros((6, 10)), ValueError, "`estimates` must be 1-D"),
    ]:
        with pytest.raises(error, match=pattern):
            c.estimates = value
        assert_bits_equal(c.estimates, new)
    with pytest.raises((AttributeError, TypeError)):
        del c.estimates
    assert_bits_equal(c.estimates, new)


@pytest.mark.parametrize("name", ["tau", "dof", "robot", "period", "lambda_", "kd", "p", "last_input"])
def test_read_only_attributes(name):
    c = arcgen.Controller("planar2")
    with pytest.raises(AttributeError):
        setattr(c, name, getattr(c, name))


def test_returned_arrays_are_copies():
    c, state = run_a_while("planar2", cycles=3)
    saved = {name: getattr(c, name).copy() for name in ("estimates", "tau", "lambda_", "kd", "p", "last_input")}
    for name in saved:
        getattr(c, name)[:] = 7.0
    for name, value in saved.items():
        assert_bits_equal(getattr(c, name), value)
    returned = c.step(*state, 1e-3)
    expected = returned.copy()
    returned[:] = 7.0
    assert_bits_equal(c.tau, expected)


@pytest.mark.parametrize(
    "kwargs,error,pattern",
    [
        ({"robot": "nope"}, ValueError, "unknown robot `nope`; built-in robots: arm12, panda, planar2, puma560"),
        ({"robot": 560}, TypeError, "`robot` must be the name of a built-in robot .a str., not int"),
        ({"robot": None}, TypeError, "`robot`"),
        ({"robot": "puma560", "lambda_": [1.0] * 5}, ValueError, "`lambda_` has 5 entries"),
        ({"robot": "puma560", "kd": [1.0] * 5 + [math.nan]}, ValueError, r"`kd\[5\]` is NaN"),
        ({"robot": "puma560", "kd": "fast"}, TypeError, "`kd`"),
        ({"robot": "puma560", "p": np.ones(59)}, ValueError, "`p` has 59 entries, robot `puma560` needs 60"),
        ({"robot": "puma560", "p": -np.ones(60)}, ValueError, r"`p\[0\]` is -1; gains must not be negative"),
        ({"robot": "puma560", "kd": [-1.0] * 6}, ValueError, r"`kd\[0\]` is -1; gains must not be negative"),
        ({"robot": "puma560", "lambda_": [-1.0] * 6}, ValueError, r"`lambda_\[0\]`.*negative"),
        ({"robot": "puma560", "period": 0.0}, ValueError, "`period` = 0 s must be positive and finite"),
        ({"robot": "puma560", "period": -1e-3}, ValueError, "`period`"),
        ({"robot": "puma560", "period": math.nan}, ValueError, "`period`"),
        ({"robot": "puma560", "period": "1ms"}, TypeError, "`period` must be a real number, not str"),
    ],
)
def test_bad_controller_arguments(kwargs, error, pattern):
    with pytest.raises(error, match=pattern):
        arcgen.Controller(**kwargs)


def test_bad_gains_are_rejected_and_the_old_ones_kept():
    c = arcgen.Controller("planar2")
    before = (c.lambda_, c.kd, c.p)
    for args, pattern in [
        (([1.0], [1.0, 1.0], np.ones(20)), "`lambda_` has 1 entries"),
        (([1.0, 1.0], [1.0, math.inf], np.ones(20)), r"`kd\[1\]` is inf"),
        (([1.0, 1.0], [1.0, 1.0], -np.ones(20)), r"`p\[0\]`.*negative"),
    ]:
        with pytest.raises(ValueError, match=pattern):
            c.set_gains(*args)
        for now, old in zip((c.lambda_, c.kd, c.p), before):
            assert_bits_equal(now, old)


def test_controller_can_move_between_threads():
    c = arcgen.Controller("puma560")
    results = []

    def loop():
        for k in range(100):
            results.append(c.step(*wiggle("puma560", k), 1e-3))

    worker = threading.Thread(target=loop)
    worker.start()
    worker.join()
    reference = arcgen.Controller("puma560")
    for k, tau in enumerate(results):
        assert_bits_equal(tau, reference.step(*wiggle("puma560", k), 1e-3))


def test_concurrent_steps_raise_instead_of_racing():
    """Two threads stepping one controller: each step either runs whole or raises RuntimeError
    (the controller is borrowed); nothing else happens and the controller stays usable."""
    c = arcgen.Controller("arm12")
    state = wiggle("arm12", 0)
    failures = []

    def loop():
        for _ in range(2000):
            try:
                c.step(*state, 1e-3)
            except RuntimeError:
                pass
            except Exception as e:  # noqa: BLE001 - any other error is the failure looked for
                failures.append(e)

    workers = [threading.Thread(target=loop) for _ in range(2)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert failures == []
    tau = c.step(*state, 1e-3)
    assert_bits_equal(arcgen.law("arm12", c.last_input)[:12], tau)


def test_readme_example_runs():
    text = (REPO / "python" / "README.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    scope = {}
    exec(compile(code, "python/README.md", "exec"), scope)
    assert np.abs(scope["error"]).max() < 5e-3
    assert np.abs(scope["controller"].estimates - arcgen.params("puma560")).max() > 0


def test_repr():
    assert repr(arcgen.Controller("planar2")) == "arcgen.Controller('planar2', dof=2, period=0.001)"
    assert repr(arcgen.Trajectory("planar2")) == "arcgen.Trajectory('planar2', kind='multisine', duration=20.0, seed=1)"


# --- trajectories -----------------------------------------------------------------------------


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("kind", ["multisine", "quintic"])
def test_trajectory_derivatives_and_limits(robot, kind):
    trajectory = arcgen.Trajectory(robot, kind=kind, duration=6.0, seed=3)
    assert (trajectory.robot, trajectory.kind, trajectory.duration, trajectory.seed) == (robot, kind, 6.0, 3)
    n = trajectory.dof
    q0, qd0, _ = trajectory.eval(0.0)
    assert np.all(qd0 == 0), "starts at rest"
    h = 1e-6
    for t in np.linspace(0.1, 5.9, 13):
        q, qd, qdd = trajectory.eval(t)
        (qm, qdm, _), (qp, qdp, _) = trajectory.eval(t - h), trajectory.eval(t + h)
        np.testing.assert_allclose((qp - qm) / (2 * h), qd, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, rtol=1e-4, atol=1e-4)
        for value, entry in zip(q, arcgen.limits(robot)):
            if entry["q"] is not None:
                assert entry["q"][0] <= value <= entry["q"][1]
    assert trajectory.centre().shape == (n,)


def test_trajectory_seed_moves_quintic_waypoints_only():
    a, b = arcgen.Trajectory("puma560", "quintic", seed=1), arcgen.Trajectory("puma560", "quintic", seed=2)
    assert np.any(a.eval(2.0)[0] != b.eval(2.0)[0])
    a, b = arcgen.Trajectory("puma560", seed=1), arcgen.Trajectory("puma560", seed=2)
    assert_bits_equal(a.eval(2.0)[0], b.eval(2.0)[0])


@pytest.mark.parametrize(
    "kwargs,error,pattern",
    [
        ({"robot": "nope"}, ValueError, "unknown robot"),
        ({"robot": 1}, TypeError, "`robot`"),
        ({"robot": "puma560", "kind": "sine"}, ValueError, "unknown trajectory `kind` \"sine\"; kinds: multisine, quintic"),
        ({"robot": "puma560", "kind": 3}, TypeError, "`kind`"),
        ({"robot": "puma560", "duration": 0.0}, ValueError, "`duration` = 0 s must be positive and finite"),
        ({"robot": "puma560", "duration": math.inf}, ValueError, "`duration`"),
        ({"robot": "puma560", "duration": "long"}, TypeError, "`duration`"),
        ({"robot": "puma560", "seed": -1}, ValueError, r"`seed` = -1 must be an integer in \[0, 2\*\*64\)"),
        ({"robot": "puma560", "seed": 2**64}, ValueError, "`seed`"),
        ({"robot": "puma560", "seed": 1.5}, TypeError, "`seed` must be an integer, not float"),
    ],
)
def test_bad_trajectory_arguments(kwargs, error, pattern):
    with pytest.raises(error, match=pattern):
        arcgen.Trajectory(**kwargs)


@pytest.mark.parametrize("t,error", [(math.nan, ValueError), (math.inf, ValueError), ("1", TypeError), (None, TypeError)])
def test_bad_trajectory_time(t, error):
    with pytest.raises(error, match="`t`"):
        arcgen.Trajectory("planar2").eval(t)


@pytest.mark.parametrize(
    "kwargs,error,pattern",
    [
        ({"period": 0.0}, ValueError, "`period`"),
        ({"period": "x"}, TypeError, "`period`"),
        ({"duration": -1.0}, ValueError, "`duration`"),
        ({"duration": None}, TypeError, "`duration`"),
    ],
)
def test_bad_default_gains_arguments(kwargs, error, pattern):
    with pytest.raises(error, match=pattern):
        arcgen.default_gains("planar2", **kwargs)


# --- the module functions' boundary -----------------------------------------------------------

N = 6
FUNCTIONS = {
    "inverse_dynamics": (arcgen.inverse_dynamics, ["q", "qd", "qdd"], N),
    "rnea": (arcgen.rnea, ["q", "qd", "qdd"], N),
    "forward_dynamics": (arcgen.forward_dynamics, ["q", "qd", "tau"], N),
    "gravity": (arcgen.gravity, ["q"], N),
    "mass_matrix": (arcgen.mass_matrix, ["q"], N),
    "law": (arcgen.law, ["input"], 27 * N),
}


@pytest.mark.parametrize("name", FUNCTIONS)
def test_module_function_arguments_are_checked_by_name(name):
    function, args, length = FUNCTIONS[name]
    good = [np.full(length, 0.1) for _ in args]
    if name == "law":
        good[0][27 * N - 60:] = arcgen.params("puma560")
    function("puma560", *good)
    for position, arg in enumerate(args):
        for value, error, pattern in [
            (np.zeros(length - 1), ValueError, f"`{arg}` has {length - 1} entries, robot `puma560` needs {length}"),
            (np.where(np.arange(length) == 1, np.nan, 0.0), ValueError, rf"`{arg}\[1\]` is NaN"),
            (np.where(np.arange(length) == 2, np.inf, 0.0), ValueError, rf"`{arg}\[2\]` is inf"),
            ("q", TypeError, f"`{arg}` must be a 1-D sequence"),
            (np.zeros((2, 3)), ValueError, f"`{arg}` must be 1-D"),
        ]:
            bad = list(good)
            bad[position] = value
            with pytest.raises(error, match=pattern):
                function("puma560", *bad)
    with pytest.raises(ValueError, match="unknown robot `puma`; built-in robots:"):
        function("puma", *good)
    with pytest.raises(TypeError, match="`robot`"):
        function(b"puma560", *good)


@pytest.mark.parametrize(
    "function", [arcgen.dof, arcgen.joint_names, arcgen.params, arcgen.limits, arcgen.robot_files,
                 arcgen.export_urdf, arcgen.law_layout, arcgen.default_gains],
)
def test_robot_argument_is_checked(function):
    with pytest.raises(ValueError, match="unknown robot `Puma560`; built-in robots: " + ", ".join(ROBOTS)):
        function("Puma560")
    with pytest.raises(TypeError, match="`robot` must be the name of a built-in robot"):
        function(["puma560"])


# --- the package: stubs and documentation -----------------------------------------------------


def stub_tree():
    return ast.parse(STUBS.read_text())


def public(name):
    return not name.startswith("_") or name in ("__version__", "__all__")


def test_package_reexports_the_native_module():
    assert arcgen.__version__ == native.__version__
    names = sorted(n for n in dir(native) if not n.startswith("_")) + ["__version__"]
    assert sorted(arcgen.__all__) == sorted(names)
    for name in arcgen.__all__:
        assert getattr(arcgen, name) is getattr(native, name)
    assert Path(arcgen.__file__).with_name("py.typed").is_file()


def test_stubs_match_the_module():
    tree = stub_tree()
    stubbed = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            stubbed[node.name] = node
        elif isinstance(node, ast.AnnAssign):
            stubbed[node.target.id] = node
        elif isinstance(node, ast.Assign):
            stubbed.update({t.id: node for t in node.targets})
    declared = {name for name in stubbed if public(name)}
    assert declared == set(arcgen.__all__) | {"__all__"}
    for name, node in stubbed.items():
        if not public(name):
            continue
        assert hasattr(arcgen, name), f"the stubs declare arcgen.{name}, which does not exist"
        if isinstance(node, ast.FunctionDef):
            check_signature(getattr(arcgen, name), node, method=False)
        if isinstance(node, ast.ClassDef):
            cls = getattr(arcgen, name)
            members = {n.name: n for n in node.body if isinstance(n, ast.FunctionDef)}
            real = {n for n in dir(cls) if not n.startswith("_")}
            assert {n for n in members if not n.startswith("_")} == real, f"stub members of {name}"
            for member, fnode in members.items():
                if member == "__init__":
                    check_signature(cls, fnode, method=True)
                elif not any(isinstance(d, ast.Name) and d.id == "property" for d in fnode.decorator_list) and not any(
                    isinstance(d, ast.Attribute) for d in fnode.decorator_list
                ):
                    check_signature(getattr(cls, member), fnode, method=True)
                else:
                    assert isinstance(inspect.getattr_static(cls, member), type(inspect.getattr_static(cls, "dof")))
    estimates = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Controller")
    setters = [n.name for n in estimates.body if isinstance(n, ast.FunctionDef) and any(
        isinstance(d, ast.Attribute) and d.attr == "setter" for d in n.decorator_list)]
    assert setters == ["estimates"]


def check_signature(obj, node, method):
    """The stub's parameter names and defaults are the native signature's."""
    signature = inspect.signature(obj)
    args = node.args.args[1:] if method else node.args.args
    names = [a.arg for a in args]
    native_params = [p for p in signature.parameters.values() if p.name != "self"]
    assert names == [p.name for p in native_params], f"parameters of {node.name}"
    defaults = [ast.literal_eval(d) for d in node.args.defaults]
    native_defaults = [p.default for p in native_params if p.default is not inspect.Parameter.empty]
    assert defaults == native_defaults, f"defaults of {node.name}"


def test_everything_is_documented():
    assert arcgen.__doc__ and native.__doc__
    for name in arcgen.__all__:
        obj = getattr(arcgen, name)
        if name.startswith("__"):
            continue
        assert obj.__doc__ and len(obj.__doc__.strip()) > 20, name
        if inspect.isclass(obj):
            for member in dir(obj):
                if not member.startswith("_"):
                    assert getattr(obj, member).__doc__, f"{name}.{member}"
