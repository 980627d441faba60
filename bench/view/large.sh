#!/usr/bin/env bash
# The page of a 10^5-vertex spring network (50000 cells, seed 1, l0 = 0.61) in headless Chromium:
# generated, minimised and drawn by `rigidity view` (the sparse analysis), then opened three
# times beside the page of a braced square (the browser's own floor), each time to its first
# frame and through 20 frames of the animation. Needs target/pyenv with Playwright
# (bash python/test.sh makes it) and Debian's chromium.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release -q -p rigidity-models --bin rigidity
bin=target/release/rigidity py=target/pyenv/bin/python
dir=target/bench-view
mkdir -p "$dir"
if [ ! -f "$dir/big.json" ]; then
    $bin generate spring --cells 50000 --seed 1 --l0 0.61 -o "$dir/big.json"
    /usr/bin/time -f "minimise: %e s" $bin minimize "$dir/big.json" -o "$dir/big.json" > /dev/null
fi
/usr/bin/time -f "view (analysis and page): %e s, %M KB" $bin view "$dir/big.json" -o "$dir/big.html"
cat > "$dir/square.json" <<'JSON'
{"format": "rigidity/1", "kind": "framework", "positions": [[0,0],[1,0],[1,1],[0,1]],
 "edges": [[0,1],[1,2],[2,3],[3,0],[0,2]]}
JSON
$bin view "$dir/square.json" -o "$dir/square.html"
for run in 1 2 3; do
    echo "run $run"
    $py bench/view/open.py "$dir/square.html"
    $py bench/view/open.py "$dir/big.html"
done
