"""One row of bench/large/scale.sh: from a minimised spring network and its sparse report, the
size, seed, l0, the force, the Hessian's zero count beyond the trivial ones, its lowest
nontrivial eigenvalues, the compressed springs (L < l0), P's negative eigenvalues, the case, the
verdict, and the witness's participation ratio PR = (sum_i |u_i|^2)^2 / (N sum_i |u_i|^4) over
the vertices (1 spread over all, 1/N on one) with the number of vertices holding half of it."""

import json
import sys

import numpy as np

cfg = json.load(open(sys.argv[1]))
try:
    r = json.load(open(sys.argv[2]))
except (json.JSONDecodeError, FileNotFoundError):
    r = {}
x = np.asarray(cfg["positions"], dtype=float)
e = np.asarray(cfg["edges"], dtype=float)
b = cfg["box"]
i, j = e[:, 0].astype(int), e[:, 1].astype(int)
d = x[j] - x[i] + np.stack([e[:, 2] * b["lx"] + e[:, 3] * b.get("gamma", 0.0) * b["ly"], e[:, 3] * b["ly"]], 1)
length = np.hypot(d[:, 0], d[:, 1])
l0 = cfg["params"]["l0"]
compressed = int(np.sum(length < l0))
z = r.get("zero_modes", {})
so = r.get("second_order", {})
low = r.get("lowest_eigenvalues", {})
pr, half, near, near_compressed = float("nan"), -1, float("nan"), -1
tension = length - l0
w = (so.get("witness") or {}).get("mode")
if w:
    u = np.asarray(w).reshape(-1, 2)
    a = np.sum(u * u, 1)
    pr = a.sum() ** 2 / (len(a) * np.sum(a * a))
    order = np.argsort(a)[::-1]
    half = int(np.searchsorted(np.cumsum(a[order]) / a.sum(), 0.5) + 1)
    # The springs at the vertices holding half the witness: their tensions L - l0.
    core = np.zeros(len(x), bool)
    core[order[:half]] = True
    at = core[i] | core[j]
    near = float(np.median(np.abs(tension[at])))
    near_compressed = int(np.sum(tension[at] < 0))
row = {
    "vertices": len(x), "seed": cfg.get("preparation", {}).get("seed"), "l0": l0,
    "max_force": cfg.get("minimization", {}).get("max_force"),
    "hessian_zeros": z.get("hessian"), "trivial": z.get("trivial"),
    "n_s": z.get("self_stresses"), "lowest_hessian": low.get("hessian_all") or low.get("hessian"),
    "compressed": compressed, "springs": len(e),
    "prestress_below_shift": low.get("prestress_below_shift"),
    "case": r.get("energetic_case"), "verdict": so.get("verdict"), "method": so.get("method"),
    "shear_modulus": r.get("shear_modulus"), "witness_pr": pr, "witness_half": half,
    "median_abs_tension": float(np.median(np.abs(tension))),
    "witness_median_abs_tension": near, "witness_compressed": near_compressed,
    "smallest_abs_tension": float(np.min(np.abs(tension))),
}
print(json.dumps(row))
