"""arcgen from Python: the built-in robots' generated Slotine–Li adaptive controllers.

Everything is the Rust code `arcgen simulate` and `arcgen dynamics` run, compiled into the
native module ``arcgen._native`` and re-exported here:

- ``Controller(robot, ...)``: the adaptive controller, stepped once per control cycle;
- ``Trajectory(robot, ...)`` and ``default_gains(robot, ...)``: the simulator's desired motion
  and gain rule;
- ``inverse_dynamics``, ``rnea``, ``gravity``, ``mass_matrix``, ``forward_dynamics``, ``law``:
  the robot's dynamics and the raw law;
- ``robots``, ``dof``, ``joint_names``, ``params``, ``limits``, ``robot_files``,
  ``export_urdf``, ``law_layout``: what the robots are.

Vectors go in as any sequence of real numbers (lists, tuples, numpy arrays of any real dtype) and
come out as float64 numpy arrays. Bad arguments raise ``TypeError`` (not numbers) or
``ValueError`` (wrong length, NaN or ±inf, out of range, unknown robot), naming the argument.

``arcgen.mujoco`` (imported on its own, it needs the ``mujoco`` package) loads the robots into
MuJoCo and closes these controllers' loop on it.
"""

from ._native import (
    Controller,
    Trajectory,
    __version__,
    default_gains,
    dof,
    export_urdf,
    forward_dynamics,
    gravity,
    inverse_dynamics,
    joint_names,
    law,
    law_layout,
    limits,
    mass_matrix,
    params,
    rnea,
    robot_files,
    robots,
)

__all__ = [
    "Controller",
    "Trajectory",
    "__version__",
    "default_gains",
    "dof",
    "export_urdf",
    "forward_dynamics",
    "gravity",
    "inverse_dynamics",
    "joint_names",
    "law",
    "law_layout",
    "limits",
    "mass_matrix",
    "params",
    "rnea",
    "robot_files",
    "robots",
]
