#!/usr/bin/env bash
# The Python package's tests: a virtual environment under target/ with maturin, numpy, scipy,
# pytest, matplotlib and PyRigi (the worked example reads its frameworks) and Playwright (it drives
# headless Chromium through the pages of `rigidity view`) from the package index, the wheel built
# and installed into it, and pytest over python/tests (which runs the examples). Debian's chromium
# is installed where it is missing and this runs as root (or with sudo without a password);
# where it cannot be, the page tests are skipped with the reason. Called by .ci/run.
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
    "maturin>=1.9,<2" "numpy>=1.21" "scipy>=1.8" "pytest>=7" "matplotlib>=3.5" "pyrigi>=1.3" \
    "playwright>=1.40"
# Headless Chromium for the page tests (Playwright drives the system's; it downloads none).
if ! command -v chromium > /dev/null; then
    sudo=""
    [ "$(id -u)" -ne 0 ] && command -v sudo > /dev/null && sudo -n true 2> /dev/null && sudo="sudo -n"
    if [ "$(id -u)" -eq 0 ] || [ -n "$sudo" ]; then
        echo "python/test.sh: installing Debian's chromium for the page tests" >&2
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq chromium > target/chromium-install.log 2>&1 ||
            { $sudo apt-get update -qq > /dev/null 2>&1 &&
                DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq chromium >> target/chromium-install.log 2>&1; } || true
    fi
    if ! command -v chromium > /dev/null; then
        export RIGIDITY_NO_CHROMIUM="chromium is not installed and could not be (apt-get install chromium needs root; see target/chromium-install.log)"
        echo "python/test.sh: $RIGIDITY_NO_CHROMIUM: the page tests are skipped" >&2
    fi
fi
# The `rigidity` binary as `cargo test --release --workspace` builds it (nothing compiled again).
bin=$(python3 -c 'import sys; sys.path.insert(0, ".ci"); import docs; print(docs.executables()["rigidity"])')
rm -rf target/wheels
"$venv/bin/maturin" build --release --quiet -m python/Cargo.toml --out target/wheels
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps \
    target/wheels/rigidity-*.whl
"$venv/bin/python" -c "import rigidity"
RIGIDITY_BIN="$bin" MPLBACKEND=Agg \
    "$venv/bin/python" -m pytest -q -p no:cacheprovider python/tests
