#!/usr/bin/env bash
# The Python module's checks, runnable from anywhere and idempotent: a venv at
# target/python-venv (made once) with pinned packages, the module built into it with
# `maturin develop --release`, rustfmt and clippy on the binding crate, then pytest (the
# MuJoCo closed loop of tests/test_mujoco.py included: MuJoCo is among the pinned packages).
#
# The build shares the repository's target/ (CARGO_TARGET_DIR): crates.io dependencies the root
# build already compiled are reused. The arcgen crates themselves are compiled again, since
# python/ is its own workspace (cargo keys path crates by their workspace). The CLI
# comparisons in the tests run target/release/arcgen (`cargo build --release`; CI builds it
# first, and the tests fail under CI without it).
#
# maturin warns that it cannot set an rpath without patchelf: the module links no library of
# ours, so the rpath is not needed.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
venv="$root/target/python-venv"
python="$venv/bin/python"

clock() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(clock)" 'BEGIN { printf "%.1f s", b - a }'; }
timings=()

start=$(clock)
if [[ ! -x "$python" ]]; then
  python3 -c 'import sys; sys.exit(sys.version_info < (3, 11))' ||
    { echo "python/check.sh: needs Python >= 3.11 as python3 (numpy 2.4)" >&2; exit 1; }
  python3 -m venv "$venv"
fi
"$python" -m pip install --quiet --disable-pip-version-check --only-binary=:all: \
  -r python/requirements-dev.txt
timings+=("venv+pip $(elapsed "$start")")

# maturin develop installs into the active venv; clippy then runs with the environment maturin
# gives cargo (PATH included), so that PyO3's build script does not rerun and rebuild PyO3.
export VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH"
start=$(clock)
maturin develop --release --manifest-path python/Cargo.toml
timings+=("build $(elapsed "$start")")

start=$(clock)
cargo fmt --manifest-path python/Cargo.toml --check
py_version=$("$python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
host=$(rustc -vV | sed -n 's/^host: //p')
pyo3_env=(PYO3_BUILD_EXTENSION_MODULE=1 "PYO3_ENVIRONMENT_SIGNATURE=cpython-$py_version-64bit"
  "PYO3_PYTHON=$python" "PYTHON_SYS_EXECUTABLE=$python")
config="$CARGO_TARGET_DIR/maturin/pyo3-config-$host-$py_version-abi3.txt"
[[ -f "$config" ]] && pyo3_env+=("PYO3_CONFIG_FILE=$config")
env "${pyo3_env[@]}" cargo clippy --release --manifest-path python/Cargo.toml -- -D warnings
timings+=("fmt+clippy $(elapsed "$start")")

start=$(clock)
"$python" -m pytest -q python/tests
timings+=("pytest $(elapsed "$start")")

printf 'python/check.sh: %s\n' "$(IFS=,; echo "${timings[*]}" | sed 's/,/, /g')"
