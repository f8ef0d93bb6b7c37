#!/usr/bin/env python3
"""Markdown tables of a benches/peers run: times, ratios and operation counts per robot.

    python benches/peers/table.py [--out target/peers] puma560 ur5 panda

Reads OUT/results/<robot>.json (the harness's --json-out), OUT/<robot>/casadi.json (casadi_law.py)
and the total row of generated/<robot>/EQUATIONS.md (arcgen's own counts).
"""

import argparse
import json
import os
import re


def arcgen_ops(robot):
    """(mul, add, neg, sin/cos) of the generated kernel, from its EQUATIONS.md total row."""
    text = open(os.path.join("generated", robot, "EQUATIONS.md")).read()
    m = re.search(r"\| \*\*total\*\* \| (\d+) \| (\d+) \| (\d+) \| (\d+) \|", text)
    return tuple(int(x) for x in m.groups()) if m else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="target/peers")
    ap.add_argument("robots", nargs="+")
    args = ap.parse_args()
    res = {r: json.load(open(os.path.join(args.out, "results", f"{r}.json"))) for r in args.robots}
    cas = {r: json.load(open(os.path.join(args.out, r, "casadi.json"))) for r in args.robots}

    def ns(r, key):
        s = res[r]["ns"][key]
        return f"{s['median']:.0f} ({s['min']:.0f}–{s['max']:.0f})"

    def ratio(r, key, digits=2):
        s = res[r]["ratios"][key]
        return f"**{s['median']:.{digits}f}** ({s['min']:.{digits}f}–{s['max']:.{digits}f})"

    print("ns per call, median of rounds (range):\n")
    print("| robot | arcgen law | arcgen law, 4 states a call, per state (target ≤ 70) | CasADi law, cse | CasADi law, no cse | CasADi ID only | Pinocchio RNEA | Pinocchio regressor law |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in args.robots:
        cells = [ns(r, k) for k in ("arcgen", "arcgen_x4", "casadi_cse", "casadi_nocse", "casadi_id", "pin_rnea", "pin_reglaw")]
        print(f"| {r} | " + " | ".join(cells) + " |")
    print("\nratios per round, median (range):\n")
    print("| robot | arcgen / CasADi cse (target ≤ 0.5) | arcgen / CasADi no cse | Pinocchio RNEA / arcgen (target ≥ 4) | Pinocchio regressor law / arcgen (target ≥ 10) | arcgen 4 states a call, per state / CasADi cse | load before → after |")
    print("|---|---:|---:|---:|---:|---:|---|")
    for r in args.robots:
        cells = [ratio(r, "arcgen/casadi_cse", 3), ratio(r, "arcgen/casadi_nocse", 3), ratio(r, "pin_rnea/arcgen"), ratio(r, "pin_reglaw/arcgen"), ratio(r, "arcgen_x4/casadi_cse", 3)]
        print(f"| {r} | " + " | ".join(cells) + f" | {res[r]['load_before']} → {res[r]['load_after']} |")
    print("\noperations (multiplications + additions; negations, sin, cos apart):\n")
    print("| robot | arcgen law | CasADi law, cse | CasADi law, no cse | CasADi ID only |")
    print("|---|---:|---:|---:|---:|")
    for r in args.robots:
        a = arcgen_ops(r)
        cells = [f"{a[0] + a[1]} (+{a[2]} neg, {a[3]} sin/cos)" if a else "?"]
        for key in ("law_cse", "law_nocse", "id"):
            o = cas[r]["ops"][key]
            b = o["by_op"]
            cells.append(f"{o['mul_add']} (+{b.get('neg', 0)} neg, {b.get('sin', 0)} sin, {b.get('cos', 0)} cos)")
        print(f"| {r} | " + " | ".join(cells) + " |")
    first = res[args.robots[0]]
    print(
        f"\nCPU {first['cpu']} ({first['cpu_model']}), {first['compiler']}, flags `{first['cflags']}`; arcgen {first['arcgen']}, "
        f"CasADi {cas[args.robots[0]]['casadi']}, Pinocchio {first['pinocchio']} (Eigen {first['eigen']}); "
        f"{first['rounds']} rounds × {first['batches']} batches of ~{first['batch_us']:g} µs."
    )


if __name__ == "__main__":
    main()
