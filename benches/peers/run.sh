#!/usr/bin/env bash
# benches/peers/run.sh: arcgen's generated Slotine-Li law against CasADi's generated C for the
# same law and against Pinocchio (RNEA, and a regressor law), measured side by side on one core.
# Not part of the test run (nothing in cargo test or .ci/run calls it). See benches/peers/README.md.
#
# Run from the repository root:
#
#     bash benches/peers/run.sh                      # puma560, ur5, panda
#     PEERS_ROBOTS="ur5" bash benches/peers/run.sh   # a subset (any built-in robot)
#
# Steps:
#   1. a venv (PEERS_VENV, default target/peers-venv; made if missing) with the pinned casadi,
#      pin (Pinocchio 4.1.0) and friends of benches/peers/requirements.txt, from PyPI;
#   2. cargo build --release -p arcgen-c -p arcgen: libarcgen_c.a (linked into the harness),
#      libarcgen_c.so (ctypes, for the Python checks) and the arcgen CLI (`arcgen export`);
#   3. per robot, casadi_law.py: CasADi's SX graph of the law, checked against arcgen_law on 100
#      random states to 1e-12 (the run stops otherwise), exported as C (cse, no cse, and an
#      inverse-dynamics-only function), plus the 64 timing inputs; then pin_model.py: Pinocchio's
#      model from the URDF, checked against arcgen's inverse dynamics;
#   4. compiles CasADi's C with $CC $PEERS_CFLAGS and the harness (Pinocchio header-only, the same
#      flags) with $CXX, linking target/release/libarcgen_c.a;
#   5. runs the harness per robot, pinned to one CPU (PEERS_CPU, default the last one), after
#      printing the load (`uptime`): per-round times and ratios, medians and ranges; JSON in
#      target/peers/results/<robot>.json; then a Markdown table of all robots (table.py).
#
# Flags: PEERS_CFLAGS (default "-O3 -march=native") for the C and C++ parts alike. arcgen's kernel
# is Rust, built by cargo's release profile; it is compiled for the baseline and for
# x86-64 AVX2+FMA and picks one at run time (multiversion). Knobs: PEERS_ROUNDS (31),
# PEERS_BATCHES (5), PEERS_BATCH_US (400).
set -euo pipefail

if [[ ! -f benches/peers/run.sh || ! -f Cargo.toml ]]; then
  echo "run.sh: run it from the repository root (bash benches/peers/run.sh)" >&2
  exit 2
fi

ROBOTS=${PEERS_ROBOTS:-"puma560 ur5 panda"}
VENV=${PEERS_VENV:-target/peers-venv}
OUT=target/peers
CFLAGS=${PEERS_CFLAGS:-"-O3 -march=native"}
CC=${CC:-cc}
CXX=${CXX:-c++}
PYTHON=${PYTHON:-python3}
start=$(date +%s)

echo "== 1. venv $VENV (benches/peers/requirements.txt)"
if [[ ! -x $VENV/bin/python ]]; then
  "$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))' || {
    echo "run.sh: needs CPython 3.11+ (tomllib); set PYTHON" >&2
    exit 2
  }
  "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r benches/peers/requirements.txt
PY=$VENV/bin/python
PREFIX=$("$PY" -c 'import cmeel, os; print(os.path.join(os.path.dirname(cmeel.__path__[0]), "cmeel.prefix"))')
[[ -f $PREFIX/include/pinocchio/algorithm/rnea.hpp && -d $PREFIX/include/eigen3 ]] || {
  echo "run.sh: no Pinocchio or Eigen headers under $PREFIX" >&2
  exit 1
}
"$PY" -c 'import casadi, pinocchio, numpy; print(f"   casadi {casadi.__version__}, pinocchio {pinocchio.__version__}, numpy {numpy.__version__}")'

echo "== 2. cargo build --release -p arcgen-c -p arcgen"
cargo build --release -p arcgen-c -p arcgen

mkdir -p "$OUT/obj" "$OUT/results"
for robot in $ROBOTS; do
  echo "== 3. $robot: CasADi's graph of the law, and Pinocchio's model"
  "$PY" benches/peers/casadi_law.py --robot "$robot" --out "$OUT" \
    --lib target/release/libarcgen_c.so --arcgen target/release/arcgen
  "$PY" benches/peers/pin_model.py --robot "$robot" --out "$OUT" \
    --lib target/release/libarcgen_c.so --arcgen target/release/arcgen
done

echo "== 4. compile ($CC / $CXX $CFLAGS)"
: >"$OUT/obj/registry.h"
objs=()
for robot in $ROBOTS; do
  echo "PEER_ROBOT($robot)" >>"$OUT/obj/registry.h"
  for stem in law_cse law_nocse id; do
    # shellcheck disable=SC2086
    "$CC" $CFLAGS -c "$OUT/$robot/${robot}_$stem.c" -o "$OUT/obj/${robot}_$stem.o"
    objs+=("$OUT/obj/${robot}_$stem.o")
  done
done
# Pinocchio's own interface definitions (lib/cmake/pinocchio/pinocchioTargets.cmake), header-only:
# no PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION, so rnea and the regressor are compiled here.
# shellcheck disable=SC2086
"$CXX" -std=c++17 $CFLAGS -DNDEBUG -DPEERS_CFLAGS="\"$CFLAGS\"" \
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS \
  -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
  -I "$OUT/obj" -I capi/include -isystem "$PREFIX/include" -isystem "$PREFIX/include/eigen3" \
  benches/peers/harness.cpp "${objs[@]}" target/release/libarcgen_c.a -lpthread -ldl -lm \
  -o "$OUT/harness"

echo "== 5. timing (load: $(uptime))"
for robot in $ROBOTS; do
  args=(--robot "$robot" --data "$OUT" --json-out "$OUT/results/$robot.json"
    --rounds "${PEERS_ROUNDS:-31}" --batches "${PEERS_BATCHES:-5}" --batch-us "${PEERS_BATCH_US:-400}")
  [[ -n ${PEERS_CPU:-} ]] && args+=(--cpu "$PEERS_CPU")
  "$OUT/harness" "${args[@]}"
  echo
done
"$PY" benches/peers/table.py --out "$OUT" $ROBOTS
echo "== done in $(($(date +%s) - start)) s; load: $(uptime)"
