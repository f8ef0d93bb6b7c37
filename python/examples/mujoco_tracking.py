#!/usr/bin/env python3
"""`arcgen simulate` with MuJoCo as the plant.

    python python/examples/mujoco_tracking.py --robot ur5 --payload-mass 2.0 --duration 20 --plot out --json

The robot is loaded into MuJoCo from the URDF arcgen reads (``arcgen.mujoco.load``: the DH robots
through ``arcgen export``), with a point-mass payload arcgen's model does not know. The adaptive
controller, PD + gravity and computed torque (arcgen's compiled kernels, through the Python
module) track ``arcgen simulate``'s trajectory at 1 kHz with its gains, the torque held while
MuJoCo's RK4 advances the plant. ``--json`` prints the summary in the shape of
``arcgen simulate --json`` (plus ``plant``); otherwise a table. ``--plot DIR`` writes
``DIR/mujoco_<robot>.png`` (tracking error per joint of each controller, and V(t)). A progress
line shows on stderr when it is a terminal.

Needs ``mujoco`` (and ``matplotlib`` for ``--plot``): python/requirements-dev.txt pins both.
"""

from __future__ import annotations

import argparse
import io
import json
import sys
from pathlib import Path

import numpy as np

import arcgen

try:
    from arcgen import mujoco as amj
except ImportError as error:
    sys.exit(f"mujoco_tracking.py: {error}")

LABELS = {"adaptive": "adaptive", "pd": "PD + gravity (nominal)", "computed_torque": "computed torque (nominal)"}


def offset(text: str) -> list[float]:
    parts = [float(x) for x in text.split(",")]
    if len(parts) != 3:
        raise argparse.ArgumentTypeError("the payload offset is three numbers: x,y,z (m)")
    return parts


def arguments(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", default="puma560", choices=arcgen.robots())
    parser.add_argument("--payload-mass", type=float, default=2.5, help="kg (default 2.5, as arcgen simulate)")
    parser.add_argument("--payload-offset", type=offset, default=[0.0, 0.0, 0.1], help="x,y,z in the last link's frame (m)")
    parser.add_argument("--duration", type=float, default=20.0, help="s")
    parser.add_argument("--rate", type=float, default=1000.0, help="control rate (Hz)")
    parser.add_argument("--substeps", type=int, default=2, help="MuJoCo RK4 steps per control period")
    parser.add_argument("--source", choices=["urdf", "export"], default="urdf",
                        help="the robot's own URDF, or `arcgen export`'s (always for DH robots)")
    parser.add_argument("--trajectory", choices=["multisine", "quintic"], default="multisine")
    parser.add_argument("--seed", type=int, default=1, help="seed of the quintic waypoints")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--plot", metavar="DIR", type=Path, help="write DIR/mujoco_<robot>.png")
    parser.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    return parser.parse_args(argv)


def table(summary: dict) -> str:
    lines = [
        f"{summary['robot']} on MuJoCo {summary['plant']['version']} ({summary['plant']['source']}), "
        f"{summary['settings']['payload']['mass']} kg payload, {summary['sim_seconds']:g} s at "
        f"{summary['settings']['rate']:g} Hz, {summary['wall_seconds']:.1f} s wall",
        "",
        f"{'last 10 % of the run':<28}{'RMS error':>12}{'max error':>12}{'peak torque':>14}",
    ]
    for name, label in LABELS.items():
        r = summary[name]
        lines.append(
            f"{label:<28}{1e3 * r['rms_last']:>8.2f} mrad{1e3 * r['max_last']:>7.2f} mrad{r['peak_torque']:>9.1f} N·m"
        )
    a, v = summary["adaptation"], summary["lyapunov"]
    lines += [
        "",
        f"prediction error ‖Y(â − a)‖: {a['prediction_error_first']:.3g} → {a['prediction_error_last']:.3g} N·m",
        f"V: {v['start']:.4g} → {v['end']:.4g}; largest rise {v['max_increase']:.2g} "
        f"({v['max_increase'] / v['start']:.1e} V(0)), {v['rising_steps']} rising ticks, "
        f"each within {v['max_increase_over_bound']:.2f} of the sampled loop's bound",
    ]
    return "\n".join(lines)


def plot(directory: Path, summary: dict, results: dict, period: float) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    names = list(results)
    fig, axes = plt.subplots(len(names) + 1, 1, figsize=(8, 2.0 * (len(names) + 1)), sharex=True)
    cycles = results[names[0]].error.shape[0]
    every = max(1, cycles // 2000)  # at most about 2000 points a line: small files, same picture
    t = np.arange(0, cycles, every) * period
    joints = arcgen.joint_names(summary["robot"])
    for ax, name in zip(axes, names):
        error = 1e3 * results[name].error[::every]
        for i in range(error.shape[1]):
            ax.plot(t, error[:, i], linewidth=0.7, label=f"{i + 1}")
        ax.set_ylabel("mrad")
        ax.set_title(
            f"{LABELS[name]}: q − q_d per joint, last 10 % RMS {1e3 * summary[name]['rms_last']:.2f} mrad",
            fontsize=9,
        )
        ax.grid(True, linewidth=0.3)
    axes[0].legend(ncol=len(joints), fontsize=7, loc="upper right", title="joint", title_fontsize=7)
    if "adaptive" in results:
        ax = axes[-1]
        ax.plot(t, results["adaptive"].lyapunov[::every], color="k", linewidth=0.8)
        ax.set_ylabel("V")
        ax.set_title("adaptive: V = ½ sᵀHs + ½ ãᵀP⁻¹ã (H from mj_fullM, a with the payload)", fontsize=9)
        ax.grid(True, linewidth=0.3)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(
        f"{summary['robot']} on MuJoCo, {summary['settings']['payload']['mass']} kg payload the model does not know",
        fontsize=10,
    )
    fig.tight_layout()
    path = directory / f"mujoco_{summary['robot']}.png"
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=72)
    plt.close(fig)
    # A palette PNG (matplotlib's pillow): a quarter of the size, no visible difference.
    from PIL import Image

    buffer.seek(0)
    Image.open(buffer).convert("RGB").quantize(colors=64).save(path, optimize=True)
    return path


def main(argv=None) -> int:
    args = arguments(argv)
    summary, results, _ = amj.run(
        args.robot,
        payload_mass=args.payload_mass,
        payload_offset=args.payload_offset,
        duration=args.duration,
        rate=args.rate,
        substeps=args.substeps,
        source=args.source,
        trajectory=args.trajectory,
        seed=args.seed,
        progress=not args.no_progress,
    )
    if args.plot is not None:
        path = plot(args.plot, summary, results, 1.0 / args.rate)
        print(f"wrote {path}", file=sys.stderr)
    print(json.dumps(summary) if args.json else table(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
