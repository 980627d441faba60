#!/usr/bin/env bash
# The Python package against the `rigidity` command and numpy/scipy on one sample (package.py;
# not part of the tests). Uses the virtual environment python/test.sh makes, with the package
# built and installed there.
set -euo pipefail
cd "$(dirname "$0")/../.."
[ -x target/pyenv/bin/python ] || { echo "run python/test.sh first (it makes target/pyenv)" >&2; exit 1; }
cargo build --release --quiet -p rigidity-models --bin rigidity
target/pyenv/bin/python bench/python/package.py target/release/rigidity "${1:-3}"
