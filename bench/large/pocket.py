"""Cut the neighbourhood of a spring network's second-order witness out as a framework in local
coordinates, to see whether the witness is a mechanism of the network or a floor of double
precision: the vertices holding 99% of the witness's weight and every vertex within RINGS springs
of them, unwrapped next to the witness's heaviest vertex and moved to the origin (coordinates of
size ~1, stored to ~1e-16 rather than ~1e-13 in a box of side 700), bars at the springs' rest
length l0 (f = L - l0, the spring's own residual up to sqrt(2 k_l)), the outermost ring pinned.
`rigidity minimize` and `rigidity analyze` on the result then say whether the pocket's flex
survives in the better-conditioned coordinates.

Usage: python pocket.py MINIMISED.json REPORT.json OUT.json [RINGS]"""

import collections
import json
import sys

import numpy as np

cfg = json.load(open(sys.argv[1]))
rep = json.load(open(sys.argv[2]))
out = sys.argv[3]
rings = int(sys.argv[4]) if len(sys.argv) > 4 else 3
x = np.asarray(cfg["positions"], dtype=float)
edges = [(int(e[0]), int(e[1]), int(e[2]), int(e[3])) for e in cfg["edges"]]
b = cfg["box"]
l0 = cfg["params"]["l0"]
u = np.asarray(rep["second_order"]["witness"]["mode"]).reshape(-1, 2)
a = np.sum(u * u, 1)
order = np.argsort(a)[::-1]
k = int(np.searchsorted(np.cumsum(a[order]) / a.sum(), 0.99) + 1)
core = [int(v) for v in order[:k]]


def shift(sx, sy):
    return np.array([sx * b["lx"] + sy * b.get("gamma", 0.0) * b["ly"], sy * b["ly"]])


adj = collections.defaultdict(list)
for e, (i, j, sx, sy) in enumerate(edges):
    d = x[j] - x[i] + shift(sx, sy)
    adj[i].append((j, d, e))
    adj[j].append((i, -d, e))
# Graph distance to the core, up to `rings`; then the region unwrapped from the heaviest vertex.
depth = {v: 0 for v in core}
queue = collections.deque(core)
while queue:
    v = queue.popleft()
    if depth[v] == rings:
        continue
    for w, _, _ in adj[v]:
        if w not in depth:
            depth[w] = depth[v] + 1
            queue.append(w)
at = {core[0]: np.zeros(2)}
queue = collections.deque([core[0]])
while queue:
    v = queue.popleft()
    for w, d, _ in adj[v]:
        if w in depth and w not in at:
            at[w] = at[v] + d
            queue.append(w)
region = sorted(at, key=lambda v: (depth[v], v))
index = {v: n for n, v in enumerate(region)}
bars = sorted({e for v in region for (w, _, e) in adj[v] if w in index})
positions = [at[v].tolist() for v in region]
doc = {
    "format": "rigidity/1",
    "kind": "framework",
    "description": f"the neighbourhood ({rings} rings) of the witness of {sys.argv[2]}, in local coordinates",
    "positions": positions,
    "edges": [[index[edges[e][0]], index[edges[e][1]]] for e in bars],
    "pinned": [index[v] for v in region if depth[v] == rings],
    "params": {"lengths": [l0] * len(bars)},
}
json.dump(doc, open(out, "w"))
tension = [float(np.hypot(*(np.array(positions[index[edges[e][1]]]) - positions[index[edges[e][0]]])) - l0) for e in bars]
inner = [t for e, t in zip(bars, tension) if depth[edges[e][0]] < rings and depth[edges[e][1]] < rings]
print(json.dumps({
    "core": len(core), "points": len(region), "bars": len(bars), "pinned": len(doc["pinned"]),
    "core_tensions": sorted(float(t) for e, t in zip(bars, tension) if edges[e][0] in core or edges[e][1] in core)[:12],
    "largest_inner_abs_tension": max(abs(t) for t in inner) if inner else None,
}))
