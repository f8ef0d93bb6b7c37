"""Fixtures shared by the Python tests: the arcgen release binary the CLI comparisons run.

The CLI comparisons run the release binary (`cargo build --release` puts it at
target/release/arcgen; ARCGEN_BIN or CARGO_TARGET_DIR point elsewhere). Without it they skip
locally, and fail under CI (env CI set), where the binary is built before these tests run.
"""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def arcgen_binary():
    candidates = []
    if os.environ.get("ARCGEN_BIN"):
        candidates.append(Path(os.environ["ARCGEN_BIN"]))
    if os.environ.get("CARGO_TARGET_DIR"):
        candidates.append(Path(os.environ["CARGO_TARGET_DIR"]) / "release" / "arcgen")
    candidates.append(REPO / "target" / "release" / "arcgen")
    candidates = list(dict.fromkeys(candidates))
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return path
    message = (
        f"the arcgen release binary is missing (looked at {', '.join(map(str, candidates))}); "
        "build it with `cargo build --release` from the repository root"
    )
    if os.environ.get("CI"):
        pytest.fail(message + " (CI builds it before the Python tests, so this is an error there)")
    pytest.skip(message)


@pytest.fixture(scope="session")
def cli():
    binary = arcgen_binary()

    def run(*args, stdin=None):
        done = subprocess.run(
            [str(binary), *args], input=stdin, capture_output=True, text=True, cwd=REPO, timeout=300
        )
        assert done.returncode == 0, f"arcgen {' '.join(args)} failed:\n{done.stderr}"
        return done.stdout

    return run
