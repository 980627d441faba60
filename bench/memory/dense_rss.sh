#!/usr/bin/env bash
# The dense analysis's memory estimate against its measured peak: for each system, the estimate
# 8 (3 M N + 2 min(M, N)^2 + 5 N^2) + 1024 M + 16e6 bytes
# (rigidity_core::analysis::method::dense_bytes, which
# `--method dense` and `auto` weigh against the machine's memory) beside the peak resident set
# of `rigidity analyze --method dense` (GNU time's %M), and their ratio. k4_100 (100 disjoint
# K4s: 297 nontrivial zero modes, 100 self stresses) adds the second-order forms, which the
# estimate leaves out (they are bounded on their own).
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release -q -p rigidity-models --bin rigidity
bin=target/release/rigidity
dir=target/bench-memory
mkdir -p "$dir"
python3 - "$dir" <<'PY'
import json, sys
d = sys.argv[1]
def framework(name, pts, edges):
    json.dump({"format": "rigidity/1", "kind": "framework", "positions": pts, "params": {},
               "edges": edges}, open(f"{d}/{name}.json", "w"))
gen = lambda n: [[(i * 0.7548776662) % 1, (i * 0.5698402910) % 1] for i in range(n)]
framework("complete_200", gen(200), [[i, j] for i in range(200) for j in range(i + 1, 200)])
pairs = [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]
framework("duplicates_4", gen(4), [p for _ in range(16667) for p in pairs])
pts, edges = [], []
for k, p in enumerate(gen(400)[i:i + 4] for i in range(0, 400, 4)):
    b = len(pts)
    pts += [[x + 2 * k, y] for x, y in p]
    edges += [[b + i, b + j] for i in range(4) for j in range(i + 1, 4)]
framework("k4_100", pts, edges)
PY
[ -f "$dir/spring_500.json" ] || $bin generate spring --cells 500 --seed 1 --l0 0.61 -o "$dir/spring_500.json"
[ -f "$dir/spring_1000.json" ] || $bin generate spring --cells 1000 --seed 1 --l0 0.61 -o "$dir/spring_1000.json"
[ -f "$dir/vertex_1000.json" ] || $bin generate vertex --cells 1000 --seed 1 --p0 3.7 -o "$dir/vertex_1000.json"
printf "%-14s %7s %7s %10s %10s %6s %8s\n" system N_dof M estimate_MB peak_MB ratio seconds
for s in complete_200 duplicates_4 k4_100 spring_500 spring_1000 vertex_1000; do
    /usr/bin/time -f "%M %e" -o "$dir/$s.time" $bin analyze "$dir/$s.json" --method dense --json \
        --zero-tol-relative 1e-12 > "$dir/$s.report.json"
    python3 - "$dir/$s" "$s" <<'PY'
import json, sys
base, name = sys.argv[1], sys.argv[2]
r = json.load(open(base + ".report.json"))
kb, sec = open(base + ".time").read().split()
cfg = json.load(open(base + ".json"))
n = r["n_dof"]
m = len(cfg["edges"]) if "edges" in cfg else r["n_constraints"]
if cfg["kind"] == "vertex":
    m = 2 * len(cfg["cells"])
est = (8 * (3 * m * n + 2 * min(m, n) ** 2 + 5 * n * n) + 1024 * m + 16e6) / 1e6
peak = int(kb) / 1e3
print(f"{name:<14} {n:>7} {m:>7} {est:>10.1f} {peak:>10.1f} {peak / est:>6.2f} {float(sec):>8.1f}")
PY
done
