#!/usr/bin/env bash
# The executor's scale-up on long arms, generated on the fly: clones this repository into a
# temporary folder, adds arm24 and arm48 (robots/arm12.toml's twelve links repeated two and four
# times; not real robots, only their size matters), builds it there (release, its own target/)
# and runs `arcgen bench --scale` on every robot, 6 to 48 joints. Nothing in this checkout
# changes. Not part of the test run: the two arms add about a minute and a half to a cold build.
#
#   bash benches/scale/run.sh [--cycles N] [--json] [other `arcgen bench` options]
#
# ARCGEN_SCALE_DIR=DIR keeps the build in DIR (reused on the next run) instead of a temp folder.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
work="${ARCGEN_SCALE_DIR:-$(mktemp -d)}"
[[ -n "${ARCGEN_SCALE_DIR:-}" ]] || trap 'rm -rf "$work"' EXIT
if [[ ! -d "$work/arcgen/.git" ]]; then
  git clone --quiet "$root" "$work/arcgen"
else
  git -C "$work/arcgen" pull --quiet --ff-only
fi
cd "$work/arcgen"
for copies in 2 4; do
  n=$((12 * copies))
  {
    echo "# arm12's links $copies times, written by benches/scale/run.sh."
    sed -n '/^\[\[links\]\]/q; p' robots/arm12.toml | sed "s/^name = \"arm12\"/name = \"arm$n\"/"
    for _ in $(seq "$copies"); do sed -n '/^\[\[links\]\]/,$p' robots/arm12.toml; echo; done
  } >"robots/arm$n.toml"
done
echo "== building with arm24 and arm48 in $work/arcgen" >&2
cargo build --release --quiet
target/release/arcgen bench --scale "$@"
