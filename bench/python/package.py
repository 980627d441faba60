"""The Python package against the `rigidity` command and against numpy/scipy, side by side on this
machine (run by package.sh, not part of the tests).

One sample, a 1000-vertex spring network (500 cells, seed 1, l0 = 0.60, 5 Lloyd steps), generated,
minimised and analysed by the sparse method three ways, interleaved, `repeats` times each:

* the command line: `rigidity generate spring`, `rigidity minimize`, `rigidity analyze --method
  sparse --json`, each a process, their wall-clock times summed;
* the package, in this process: `spring_network`, `minimize`, `analyze(method="sparse")`;
* numpy/scipy (compare.py's pipelines): FIRE in numpy from the package's own Voronoi start to the
  paper's 1e-12, then the scipy.sparse analysis (ARPACK shift-invert on SuperLU) or the dense
  numpy one (four eigendecompositions, the paper's method); its generation is
  scipy.spatial.Voronoi with the same Lloyd steps. Once each.

The reports of the command line and the package must be equal byte for byte, and the numpy G
must agree with theirs to 1e-8.
"""

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import rigidity

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare  # noqa: E402

CELLS, SEED, L0 = 500, 1, 0.60


def cli_run(exe, d):
    t = time.perf_counter()
    g = os.path.join(d, "g.json")
    m = os.path.join(d, "m.json")
    subprocess.run([exe, "generate", "spring", "--cells", str(CELLS), "--seed", str(SEED), "--l0", str(L0), "-o", g], check=True, capture_output=True)
    subprocess.run([exe, "minimize", g, "-o", m], check=True, capture_output=True)
    out = subprocess.run([exe, "analyze", m, "--method", "sparse", "--json"], check=True, capture_output=True, text=True)
    return time.perf_counter() - t, out.stdout


def package_run():
    t = time.perf_counter()
    m = rigidity.spring_network(cells=CELLS, seed=SEED, l0=L0)
    m.minimize(progress=False)
    r = m.analyze(method="sparse", progress=False)
    return time.perf_counter() - t, r


def main():
    exe, repeats = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 3
    cli_t, py_t = [], []
    with tempfile.TemporaryDirectory() as d:
        for _ in range(repeats):
            t, text = cli_run(exe, d)
            cli_t.append(t)
            t, report = package_run()
            py_t.append(t)
            if report.to_json() != text:
                sys.exit("the package's report differs from the command line's")
    start = rigidity.spring_network(cells=CELLS, seed=SEED, l0=L0)
    doc = start.to_dict()
    edges = np.array(doc["edges"], float)
    b = doc["box"]
    box = np.array([b["lx"], b["ly"], b["gamma"], doc["params"]["k_l"], L0])
    t0 = time.perf_counter()
    compare.generate(CELLS, 5, SEED)
    t_gen = time.perf_counter() - t0
    t0 = time.perf_counter()
    x_min, steps = compare.fire(start.positions.copy(), edges, box, box[3], L0)
    t_min = time.perf_counter() - t0
    t0 = time.perf_counter()
    _, _, g_np = compare.sparse_analysis(x_min, edges, box, box[3], L0)
    t_an = time.perf_counter() - t0
    t0 = time.perf_counter()
    g_dense = compare.analysis(x_min, edges, box, box[3], L0)
    t_dense = time.perf_counter() - t0
    g = report.shear_modulus
    for name, other in (("scipy.sparse", g_np), ("numpy dense", g_dense)):
        if abs(other - g) > 1e-8 * abs(g):
            sys.exit(f"the {name} G {other} differs from the package's {g}")
    np_t = t_gen + t_min + t_an
    dense_t = t_gen + t_min + t_dense
    med = lambda ts: sorted(ts)[len(ts) // 2]  # noqa: E731
    print(f"{CELLS}-cell spring network (1000 vertices), l0 {L0}: generate, minimise, sparse analysis")
    print(f"command line   {', '.join(f'{t:.3f}' for t in cli_t)} s (median {med(cli_t):.3f})")
    print(f"Python package {', '.join(f'{t:.3f}' for t in py_t)} s (median {med(py_t):.3f})")
    print(f"numpy/scipy    {np_t:.2f} s (generation {t_gen:.2f}, FIRE {steps} steps {t_min:.2f}, scipy.sparse analysis {t_an:.2f})")
    print(f"numpy dense    {dense_t:.2f} s (the same, with the dense numpy analysis {t_dense:.2f}: the paper's method)")
    print(f"package / command line: {med(py_t) / med(cli_t):.3f}; numpy/scipy.sparse / package: {np_t / med(py_t):.1f}x; numpy dense / package: {dense_t / med(py_t):.1f}x")
    print(f"G: package {g:.10e}, numpy/scipy {g_np:.10e}; the two reports equal byte for byte")


if __name__ == "__main__":
    main()
