# %% [markdown]
# # A spring network across its rigidity transition, and PyRigi's frameworks
#
# Run as a script (`python transition.py [figure.png]`) or cell by cell in a notebook. The first
# part sweeps the rest length l0 of a spring network (E = k_l sum (L - l0)^2 on the edges of a
# periodic Voronoi tessellation) through its transition near l0* ~ 0.63 ("Energetic rigidity
# II", Fig. 2): below l0* the network is stressed and rigid, G > 0; above, it relaxes to zero
# energy and is floppy, G = 0. The second part reads frameworks from PyRigi's database through
# their positions and edges and decides them, including the ones PyRigi cannot decide.

# %%
import sys

import numpy as np

import rigidity

L0 = np.round(np.linspace(0.54, 0.70, 9), 3)
SEEDS = [1, 2, 3]
CELLS = 64

rows = []
for l0 in L0:
    for seed in SEEDS:
        m = rigidity.spring_network(cells=CELLS, seed=seed, l0=float(l0))
        m.minimize(progress=False)
        r = m.analyze(progress=False)
        rows.append((l0, seed, r.shear_modulus, r.energy, r.second_order.verdict))
        print(f"l0 {l0:.3f} seed {seed}: E {r.energy:.3e}, G {r.shear_modulus:.4f}, {r.second_order.verdict}")

# %% G against l0, the mean over seeds and its spread.
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

G = np.array([[r[2] for r in rows if r[0] == l0] for l0 in L0])
fig, ax = plt.subplots(figsize=(5, 3.5))
ax.errorbar(L0, G.mean(axis=1), yerr=G.std(axis=1), marker="o", capsize=3)
ax.axhline(0, color="0.6", lw=0.8)
ax.set_xlabel("rest length $l_0$")
ax.set_ylabel("shear modulus $G$")
ax.set_title(f"spring network, {CELLS} cells, {len(SEEDS)} seeds")
fig.tight_layout()
out = sys.argv[1] if len(sys.argv) > 1 else "transition.png"
fig.savefig(out, dpi=120)
print(f"wrote {out}")

# %% [markdown]
# Rigid below the transition, floppy above: the stressed networks have G > 0, the relaxed ones
# have E = 0 and G = 0 to rounding.

# %%
rigid = [r for r in rows if r[0] <= 0.58]
floppy = [r for r in rows if r[0] >= 0.68]
assert all(r[2] > 1e-3 and r[3] > 1e-6 for r in rigid), rigid
assert all(abs(r[2]) < 1e-8 and r[3] < 1e-20 for r in floppy), floppy

# %% [markdown]
# ## PyRigi's frameworks, decided
#
# A PyRigi `Framework` is a graph and a realisation; its positions and edges are all the engine
# needs. PyRigi decides infinitesimal rigidity; prestress stability and second-order rigidity it
# decides only where the flex space or the stress space is one-dimensional.

# %%
from pyrigi import frameworkDB  # noqa: E402


def decide(name, F):
    nodes = list(F.graph.nodes)
    where = {v: k for k, v in enumerate(nodes)}
    x = np.array([F.realization(as_points=True, numerical=True)[v] for v in nodes], float)
    edges = [(where[u], where[v]) for u, v in F.graph.edges]
    r = rigidity.framework(x, edges).analyze(progress=False)

    def ask(method):
        try:
            return getattr(F, method)()
        except (ValueError, NotImplementedError):
            return "cannot say"

    theirs = (F.is_inf_rigid(), ask("is_prestress_stable"), ask("is_second_order_rigid"))
    print(
        f"{name:22} {F.dim}D  m {r.zero_modes.nontrivial}  N_s {r.zero_modes.self_stresses}  "
        f"ours: {r.second_order.verdict:24} PyRigi: inf. rigid {theirs[0]}, "
        f"prestress stable {theirs[1]}, second-order rigid {theirs[2]}"
    )
    return r, theirs


frameworks = {
    "square": frameworkDB.Square(),
    "diamond": frameworkDB.Diamond(),
    "K_3,3": frameworkDB.CompleteBipartite(3, 3),
    "three-prism": frameworkDB.ThreePrism(),
    "octahedron": frameworkDB.Octahedron(),
    "second-order rigid": frameworkDB.SecondOrderRigid(),
}
decided = {name: decide(name, F) for name, F in frameworks.items()}

# %% Where PyRigi answers, the two agree.
for name, (r, (inf_rigid, pss, sor)) in decided.items():
    assert (r.second_order.verdict == "first-order-rigid") == inf_rigid, name
    if pss is True:
        assert r.second_order.verdict in ("first-order-rigid", "prestress-stable"), name
    if sor is False:
        assert r.second_order.verdict == "not-second-order-rigid", name
