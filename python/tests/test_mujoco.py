"""arcgen's controllers in closed loop on MuJoCo (`arcgen.mujoco`), a plant arcgen did not write.

Two kinds of check:

- **Loading.** MuJoCo's own inverse dynamics (``mj_inverse``), mass matrix (``mj_fullM``) and, with
  the payload, the true parameter vector agree with arcgen's reference and generated dynamics to
  round-off, for every built-in robot from its URDF and through ``arcgen export``. This is what
  catches a loading mistake: a damping, armature or friction term MuJoCo imported, a body it
  merged or an inertia it altered, a joint out of order.
- **The closed loop.** For UR5, Panda and xArm7 with a 2 kg payload (and the PUMA 560 with
  ``arcgen simulate``'s 2.5 kg), 20 s at 1 kHz: the adaptive controller tracks better than PD +
  gravity and computed torque with the nominal model, below 20 mrad RMS over the last 10 %;
  the Lyapunov function (with MuJoCo's mass matrix and the true parameters) rises between ticks
  only within the sampled loop's own terms (``arcgen.mujoco.sampling_bound``); and the whole run
  is ``arcgen simulate``'s to many digits.

MuJoCo is pinned in python/requirements-dev.txt; without it these tests skip, except under CI.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import arcgen

try:
    import mujoco
except ImportError:
    if os.environ.get("CI"):
        raise
    pytest.skip("mujoco is not installed (python/requirements-dev.txt pins it)", allow_module_level=True)

from arcgen import mujoco as amj
from conftest import REPO

URDF_ARMS = ["ur5", "panda", "xarm7"]
DH_ROBOTS = ["puma560", "stanford", "planar2", "arm12"]
#: Every robot MuJoCo loads, and from which URDF: the URDF arms from their own files and
#: round-tripped through `arcgen export`, the DH robots through `arcgen export`.
LOADS = [(r, "urdf") for r in URDF_ARMS] + [(r, "export") for r in DH_ROBOTS + URDF_ARMS]
LOAD_IDS = [f"{r}-{s}" for r, s in LOADS]
#: `mj_inverse` against arcgen: largest relative difference allowed.
DYNAMICS_TOLERANCE = 1e-9
PAYLOAD = 2.0
#: The closed-loop runs: robot and payload (kg).
RUNS = {"ur5": PAYLOAD, "panda": PAYLOAD, "xarm7": PAYLOAD, "puma560": 2.5}
PERIOD = 1e-3


def states(robot, count=50, seed=5):
    rng = np.random.default_rng(seed)
    n = arcgen.dof(robot)
    for _ in range(count):
        yield rng.uniform(-math.pi, math.pi, n), rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)


def relative(actual, expected):
    return float(np.abs(actual - expected).max() / max(np.abs(expected).max(), 1e-300))


def law_torque(robot, q, qd, qdd, a):
    """``Y(q, q̇, q̇, q̈) a`` by the generated law: inverse dynamics with parameters ``a``."""
    n = arcgen.dof(robot)
    zeros, p = np.zeros(n), np.zeros(10 * n)
    flat = np.concatenate([q, qd, q, qd, qdd, zeros, zeros, p, a])
    return arcgen.law(robot, flat)[:n]


# --- loading -----------------------------------------------------------------------------------


def test_arcgen_imports_without_mujoco():
    code = (
        "import sys; sys.modules['mujoco'] = None\n"
        "import arcgen; assert arcgen.dof('ur5') == 6\n"
        "try:\n    import arcgen.mujoco\nexcept ImportError as e:\n    print(e)\n"
        "else:\n    raise SystemExit('arcgen.mujoco imported without mujoco')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "needs the `mujoco` package" in done.stdout


@pytest.mark.parametrize("robot,source", LOADS, ids=LOAD_IDS)
def test_mj_inverse_is_arcgen(robot, source):
    """MuJoCo's inverse dynamics of the loaded robot (no payload) is arcgen's, reference and
    generated, on 50 random states. (The UR5 from its own URDF differs by about 1e-10: arcgen folds
    its origin angles 1.57079632679 to π/2, 4.9e-12 rad away; MuJoCo keeps them as written.)"""
    arm = amj.load(robot, source=source)
    worst = 0.0
    for q, qd, qdd in states(robot):
        tau = arm.inverse(q, qd, qdd)
        worst = max(worst, relative(tau, arcgen.rnea(robot, q, qd, qdd)))
        worst = max(worst, relative(tau, arcgen.inverse_dynamics(robot, q, qd, qdd)))
    assert worst <= DYNAMICS_TOLERANCE, f"{robot} ({source}): {worst:.2e}"


@pytest.mark.parametrize("robot,source", LOADS, ids=LOAD_IDS)
def test_mj_full_m_is_arcgen(robot, source):
    arm = amj.load(robot, source=source)
    for q, _, _ in states(robot, count=10):
        h = arm.mass_matrix(q)
        np.testing.assert_array_equal(h, h.T)
        assert relative(h, arcgen.mass_matrix(robot, q)) <= DYNAMICS_TOLERANCE


@pytest.mark.parametrize("robot,source", LOADS, ids=LOAD_IDS)
def test_payload_is_the_true_parameters(robot, source):
    """With the payload, MuJoCo's torques are the law's with ``Arm.truth``: the payload sits where
    arcgen's frame of the last link puts it (planar2's exported link frame is 0.8 m from its DH
    frame), and the true parameter vector is right in arcgen's convention."""
    offset = (0.05, -0.03, 0.1)
    arm = amj.load(robot, payload_mass=PAYLOAD, payload_offset=offset, source=source)
    np.testing.assert_array_equal(arm.truth, amj.true_params(robot, PAYLOAD, offset))
    nominal = arcgen.params(robot)
    assert arm.truth[-1] == nominal[-1] + PAYLOAD and np.all(arm.truth[:-10] == nominal[:-10])
    worst = nominal_miss = 0.0
    for q, qd, qdd in states(robot, count=20):
        tau = arm.inverse(q, qd, qdd)
        worst = max(worst, relative(tau, law_torque(robot, q, qd, qdd, arm.truth)))
        nominal_miss = max(nominal_miss, relative(tau, law_torque(robot, q, qd, qdd, nominal)))
    assert worst <= DYNAMICS_TOLERANCE
    assert nominal_miss > 1e-3, "the payload must change the dynamics"


def test_payload_params_convention():
    """A point mass in arcgen's ``{Jxx, Jyy, Jzz, Jxy, Jxz, Jyz, px, py, pz, m}``: the tensor's
    entries about the origin (``Jxy = −m x y``), ``p = m c``."""
    a = amj.payload_params(2.0, (1.0, 2.0, 3.0))
    np.testing.assert_array_equal(a, [26.0, 20.0, 10.0, -4.0, -6.0, -12.0, 2.0, 4.0, 6.0, 2.0])


@pytest.mark.parametrize("robot,source", LOADS, ids=LOAD_IDS)
def test_loading_decisions(robot, source):
    """What :func:`arcgen.mujoco.load` promises about the compiled model."""
    arm = amj.load(robot, payload_mass=PAYLOAD, source=source)
    m = arm.model
    # Nothing but bodies and joints: no geometry, no merged bodies (fusestatic off), one body per
    # URDF link plus the payload and MuJoCo's world (which a URDF link called "world" is).
    links = arm.urdf.count("<link ")
    world = int('<link name="world"' not in arm.urdf)
    assert m.ngeom == 0 and m.nbody == links + 1 + world
    assert m.nq == m.nv == m.njnt == arm.dof and arm.contiguous
    assert [m.joint(i).name for i in range(m.njnt)] == arcgen.joint_names(robot)
    # No passive forces and no constraints.
    for name in ("dof_damping", "dof_dampingpoly", "dof_frictionloss", "dof_armature", "jnt_stiffness",
                 "jnt_stiffnesspoly", "jnt_limited", "body_gravcomp"):
        assert not np.any(getattr(m, name)), name
    assert m.neq == 0 and m.nu == 0
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    gravity = [0.0, -9.81, 0.0] if robot == "planar2" else [0.0, 0.0, -9.81]
    np.testing.assert_array_equal(m.opt.gravity, gravity)
    assert m.opt.density == 0 and m.opt.viscosity == 0
    # Every inertia is the URDF's to round-off; only the bodies MuJoCo refuses are patched.
    assert arm.inertia_deviation < 1e-13
    # The PUMA 560's massless link 1 and link 3 (moments breaking the triangle inequality); the
    # Stanford arm's link 5 (likewise) and link 4 (0.001 + 0.001 = 0.002: on the edge, refused
    # after rounding).
    expected = {"puma560": ["link1", "link3"], "stanford": ["link4", "link5"]}.get(robot, [])
    assert arm.patched == expected
    assert m.body_mass[m.body("arcgen_payload").id] == PAYLOAD


def test_puma560_massless_link_is_exact():
    """The PUMA 560's link 1 (massless, 0.35 kg·m² about joint 1's axis) and link 3 (moments that
    break the triangle inequality) are in MuJoCo as the robot file has them."""
    arm = amj.load("puma560")
    m = arm.model
    link1, link3 = m.body("link1").id, m.body("link3").id
    assert m.body_mass[link1] == 0.0
    np.testing.assert_allclose(sorted(m.body_inertia[link1]), [0.0, 0.0, 0.35], rtol=0, atol=1e-16)
    np.testing.assert_allclose(sorted(m.body_inertia[link3]), [0.0125, 0.066, 0.086], rtol=1e-15)
    # MuJoCo's compiler itself refuses them.
    spec = mujoco.MjSpec.from_string(amj.clean_urdf(arcgen.export_urdf("puma560"), arcgen.joint_names("puma560")))
    with pytest.raises(ValueError, match="link1"):
        spec.compile()


def test_urdf_damping_would_show():
    """MuJoCo imports the xArm7's URDF damping (10 N·m·s/rad on joint 1); :func:`load` drops it,
    and kept, it would miss arcgen's torques by far more than the tolerance."""
    text = arcgen.robot_files("xarm7")[1][1]
    raw = mujoco.MjSpec.from_string(text.replace("<collision>", "<!--").replace("</collision>", "-->")
                                    .replace("<visual>", "<!--").replace("</visual>", "-->"))
    assert raw.joint("joint1").damping[0] == 10.0
    arm = amj.load("xarm7")
    q, qd, qdd = next(states("xarm7"))
    exact = arm.inverse(q, qd, qdd)
    arm.model.dof_damping[:] = [j.damping[0] for j in raw.joints]
    assert relative(arm.inverse(q, qd, qdd), exact) > 1e-2


def test_clean_urdf_locks_what_arcgen_does_not_move():
    text = amj.clean_urdf(arcgen.robot_files("panda")[1][1], arcgen.joint_names("panda"))
    assert "<visual" not in text and "<collision" not in text and "<dynamics" not in text and "<limit" not in text
    assert 'name="panda_finger_joint1" type="fixed"' in text
    with pytest.raises(ValueError, match="no moving joint named nope"):
        amj.clean_urdf(text, ["nope"])


def test_the_loop_step_is_mj_step():
    """``mj_forward`` then ``mj_RungeKutta(m, d, 4)`` is MuJoCo's ``mj_step`` with RK4, bit for bit."""
    a, b = amj.load("ur5", payload_mass=PAYLOAD), amj.load("ur5", payload_mass=PAYLOAD)
    q, qd, _ = next(states("ur5"))
    for arm in (a, b):
        arm.set_state(q, qd)
        arm.data.qfrc_applied[:] = np.linspace(-5, 5, arm.dof)
    for _ in range(20):
        mujoco.mj_forward(a.model, a.data)
        mujoco.mj_RungeKutta(a.model, a.data, 4)
        mujoco.mj_step(b.model, b.data)
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
    np.testing.assert_array_equal(a.data.qvel, b.data.qvel)


# --- the closed loop ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def runs():
    """The closed-loop runs, once each: summary and per-controller results."""
    cache = {}

    def get(robot):
        if robot not in cache:
            summary, results, _ = amj.run(robot, payload_mass=RUNS[robot], duration=20.0, progress=False)
            cache[robot] = (summary, results)
        return cache[robot]

    return get


@pytest.mark.parametrize("robot", RUNS)
def test_adaptive_removes_the_unknown_payload(runs, robot):
    summary, _ = runs(robot)
    assert summary["cycles"] == 20000
    adaptive = summary["adaptive"]["rms_last"]
    assert adaptive < summary["pd"]["rms_last"]
    assert adaptive < summary["computed_torque"]["rms_last"]
    assert adaptive < 0.020
    assert adaptive < summary["adaptive"]["rms_first"]
    a = summary["adaptation"]
    assert a["prediction_error_last"] < 0.2 * a["prediction_error_first"]


@pytest.mark.parametrize("robot", RUNS)
def test_lyapunov_rises_only_by_the_sampled_loop(runs, robot):
    """``V = ½ sᵀHs + ½ ãᵀP⁻¹ã`` (``H`` MuJoCo's, ``ã`` against the true parameters with the
    payload) falls over the run, and where it rises from one tick to the next (it does, by up to
    3e-7 V(0): the sampled loop holds the torque for a period and jumps the estimates, see
    ``arcgen.mujoco.sampling_bound``), each rise is within that bound ``b_k`` of the tick, with
    1e-12 V(0) for round-off."""
    summary, results = runs(robot)
    v = results["adaptive"].lyapunov
    rise = np.diff(v)
    bound = amj.sampling_bound(results["adaptive"], PERIOD)
    assert np.all(rise <= bound + 1e-12 * v[0]), f"worst excess {np.max(rise - bound):.3e}"
    lyapunov = summary["lyapunov"]
    assert lyapunov["end"] < 0.9 * lyapunov["start"]
    assert lyapunov["max_increase_over_bound"] < 1.0
    assert lyapunov["max_step_increase"] < 1e-6 * lyapunov["start"]
    assert lyapunov["max_increase"] < 1e-4 * lyapunov["start"]


def test_lyapunov_rises_vanish_at_twice_the_rate():
    """The UR5's rises (16 ticks at 1 kHz) are the sampling's: with the same gains at 2 kHz, V
    falls at every tick."""
    gains = arcgen.default_gains("ur5", period=PERIOD, duration=20.0)
    period = PERIOD / 2
    arm = amj.load("ur5", payload_mass=PAYLOAD, period=period)
    desired = amj.Desired.sample("ur5", 40000, period)
    result = amj.closed_loop(arm, "adaptive", desired, gains, period)
    rise = np.diff(result.lyapunov)
    assert rise.max() <= 1e-12 * result.lyapunov[0]


def test_a_wrong_truth_breaks_the_bound():
    """The bound has teeth: V computed with a payload 0.1 kg lighter than MuJoCo's rises far beyond
    it within 3 s (a plant that is not the model adds a first-order term)."""
    gains = arcgen.default_gains("ur5", period=PERIOD, duration=20.0)
    arm = amj.load("ur5", payload_mass=PAYLOAD)
    arm.truth = amj.true_params("ur5", PAYLOAD - 0.1)
    result = amj.closed_loop(arm, "adaptive", amj.Desired.sample("ur5", 3000, PERIOD), gains)
    rise, bound = np.diff(result.lyapunov), amj.sampling_bound(result, PERIOD)
    assert np.sum(rise > bound + 1e-12 * result.lyapunov[0]) > 50


@pytest.mark.parametrize("robot", RUNS)
def test_the_run_is_arcgen_simulate(cli, runs, robot):
    """Same controllers, gains, trajectory, hold and RK4 sub-steps, and dynamics equal to
    round-off: the MuJoCo run reproduces ``arcgen simulate`` to many digits (the UR5 to about
    1e-11, from arcgen's folded origin angles), and has every field of its summary."""
    summary, _ = runs(robot)
    expected = json.loads(cli("simulate", "--robot", robot, "--payload-mass", str(RUNS[robot]), "--json"))
    for name in amj.CONTROLLERS:
        assert set(summary[name]) == set(expected[name])
        for key in ("rms_first", "max_first", "rms_last", "max_last", "peak_torque"):
            assert summary[name][key] == pytest.approx(expected[name][key], rel=1e-7), (name, key)
    assert set(expected["adaptation"]) - set(summary["adaptation"]) == {"estimate_excursion_max"}
    for key, value in summary["adaptation"].items():
        assert value == pytest.approx(expected["adaptation"][key], rel=1e-7), key
    for key in ("start", "end", "max_increase", "applies"):
        assert summary["lyapunov"][key] == pytest.approx(expected["lyapunov"][key], rel=1e-5), key
    assert set(expected) - set(summary) == set()
    for key in ("cycles", "sim_seconds"):
        assert summary[key] == expected[key]


def test_example_script(tmp_path):
    script = REPO / "python" / "examples" / "mujoco_tracking.py"
    args = ["--robot", "puma560", "--duration", "0.5", "--plot", str(tmp_path), "--json", "--no-progress"]
    done = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["robot"] == "puma560" and summary["cycles"] == 500
    assert set(amj.CONTROLLERS) <= set(summary) and summary["plant"]["engine"] == "mujoco"
    png = tmp_path / "mujoco_puma560.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = subprocess.run([sys.executable, str(script), "--robot", "planar2", "--duration", "0.2"],
                           capture_output=True, text=True, timeout=120)
    assert table.returncode == 0 and "computed torque" in table.stdout and table.stderr == ""
