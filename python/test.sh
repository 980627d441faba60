#!/usr/bin/env bash
# The Python package's tests: a virtual environment under target/ with maturin, numpy, scipy,
# pytest, matplotlib and PyRigi (the worked example reads its frameworks) from the package index,
# the wheel built and installed into it, and pytest over python/tests (which runs the examples).
# Called by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/pyenv
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv" || {
        echo "python/test.sh: python3 -m venv failed (on Debian: apt install python3-venv)" >&2
        exit 1
    }
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    "maturin>=1.9,<2" "numpy>=1.21" "scipy>=1.8" "pytest>=7" "matplotlib>=3.5" "pyrigi>=1.3"
# The `rigidity` binary as `cargo test --release --workspace` builds it (nothing compiled again).
bin=$(python3 -c 'import sys; sys.path.insert(0, ".ci"); import docs; print(docs.executables()["rigidity"])')
rm -rf target/wheels
"$venv/bin/maturin" build --release --quiet -m python/Cargo.toml --out target/wheels
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps \
    target/wheels/rigidity-*.whl
"$venv/bin/python" -c "import rigidity"
RIGIDITY_BIN="$bin" MPLBACKEND=Agg \
    "$venv/bin/python" -m pytest -q -p no:cacheprovider python/tests
