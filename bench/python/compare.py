"""The Python side of the comparison (run by compare.sh, which runs the Rust side first).

Reads the sample the Rust example wrote (NPY files) and its timings (JSON), does the same work with
numpy, scipy and jax on this machine, and prints each pair with its ratio:

* dense eigh of the same 2000 x 2000 Hessian: numpy.linalg.eigh (LAPACK) against
  rigidity_core::linalg::eigen::eigh (faer's Householder tridiagonalisation and divide and
  conquer);
* the Hessian of the same 1500-spring energy: jax.hessian (jit-compiled, compile time excluded),
  checked against the Rust Hessian to 1e-10 of its scale, against the DSL, num-dual and
  hand-written springs;
* one sample, stage by stage: generation (scipy.spatial.Voronoi of the 9 periodic images and the
  same 5 Lloyd steps), minimisation from the same Voronoi start (FIRE in numpy with the paper's
  settings to max force 1e-12, the paper's method), and two analyses of the minimum: dense (R,
  R^T R, R R^T, P and H built in numpy, then the same four eigendecompositions: H, R^T R and R R^T
  with vectors, P values only, and G by Eq. 1 from H's eigenpairs) and sparse (scipy.sparse
  matrices, the lowest eigenvalues of R R^T, H and P by ARPACK's shift-invert eigsh on SuperLU, and
  G by a sparse solve with one point held), each checked against the Rust G to 1e-8.
"""

import json
import sys
import time

import numpy as np
import scipy.sparse
import scipy.sparse.linalg
import scipy.spatial


def median_time(f, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return sorted(ts)[len(ts) // 2]


def bonds(x, edges, box):
    lx, ly, gamma = box[0], box[1], box[2]
    i, j = edges[:, 0].astype(int), edges[:, 1].astype(int)
    sx, sy = edges[:, 2], edges[:, 3]
    shift = np.stack([sx * lx + sy * gamma * ly, sy * ly], axis=1)
    return i, j, x[j] - x[i] + shift


def forces(x, edges, box, k, l0):
    i, j, d = bonds(x, edges, box)
    length = np.linalg.norm(d, axis=1)
    w = (2.0 * k * (length - l0) / length)[:, None] * d  # dE/dx_j for each bond
    n = len(x)
    g = np.zeros_like(x)
    for c in range(2):
        g[:, c] = np.bincount(j, w[:, c], n) - np.bincount(i, w[:, c], n)
    return -g


def fire(x, edges, box, k, l0, tol=1e-12, max_steps=2_000_000):
    # The paper's FIRE: dt from 0.001 up to 0.1.
    dt, dt_max, alpha0, f_alpha, f_inc, f_dec, n_min = 1e-3, 0.1, 0.1, 0.99, 1.1, 0.5, 5
    v = np.zeros_like(x)
    alpha, since = alpha0, 0
    f = forces(x, edges, box, k, l0)
    for step in range(max_steps):
        if np.abs(f).max() <= tol:
            return x, step
        p = np.sum(f * v)
        if p > 0:
            fn, vn = np.linalg.norm(f), np.linalg.norm(v)
            v = (1 - alpha) * v + alpha * vn * f / fn
            since += 1
            if since > n_min:
                dt, alpha = min(dt * f_inc, dt_max), alpha * f_alpha
        else:
            v[:] = 0
            dt, alpha, since = dt * f_dec, alpha0, 0
        v = v + dt * f
        x = x + dt * v
        f = forces(x, edges, box, k, l0)
    return x, max_steps


def analysis(x, edges, box, k, l0):
    i, j, d = bonds(x, edges, box)
    m, n = len(edges), 2 * len(x)
    length = np.linalg.norm(d, axis=1)
    u = d / length[:, None]
    c = np.sqrt(2 * k)
    r = np.zeros((m, n))
    rows = np.arange(m)
    for a in range(2):
        r[rows, 2 * i + a] -= c * u[:, a]
        r[rows, 2 * j + a] += c * u[:, a]
    f = c * (length - l0)
    p = np.zeros((n, n))
    block = (f * c / length)[:, None, None] * (np.eye(2)[None] - u[:, :, None] * u[:, None, :])
    for a in range(2):
        for b in range(2):
            np.add.at(p, (2 * i + a, 2 * i + b), block[:, a, b])
            np.add.at(p, (2 * j + a, 2 * j + b), block[:, a, b])
            np.add.at(p, (2 * i + a, 2 * j + b), -block[:, a, b])
            np.add.at(p, (2 * j + a, 2 * i + b), -block[:, a, b])
    gram = r.T @ r
    h = gram + p
    lam, vec = np.linalg.eigh(h)
    np.linalg.eigh(gram)
    np.linalg.eigh(r @ r.T)
    np.linalg.eigvalsh(p)
    # G by Eq. 1 over the nonzero modes of H.
    b, d2 = shear_blocks(x, edges, box, k, l0)
    keep = np.abs(lam) > 1e-10
    proj = vec[:, keep].T @ b
    return (d2 - np.sum(proj**2 / lam[keep])) / (box[0] * box[1])


def shear_blocks(x, edges, box, k, l0):
    # b = d2E/dgamma dx and d2E/dgamma2 for the Lees-Edwards shift: d(bond)/dgamma = (sy ly, 0).
    i, j, d = bonds(x, edges, box)
    length = np.linalg.norm(d, axis=1)
    u = d / length[:, None]
    uu = u[:, :, None] * u[:, None, :]
    kb = 2 * k * (uu + (1 - l0 / length)[:, None, None] * (np.eye(2)[None] - uu))
    e = np.stack([edges[:, 3] * box[1], np.zeros(len(edges))], axis=1)
    ke = np.einsum("bij,bj->bi", kb, e)
    n = len(x)
    b = np.zeros((n, 2))
    for c in range(2):
        b[:, c] = np.bincount(j, ke[:, c], n) - np.bincount(i, ke[:, c], n)
    return b.ravel(), np.sum(e * ke)


def sparse_analysis(x, edges, box, k, l0, lowest=20):
    i, j, d = bonds(x, edges, box)
    m, n = len(edges), 2 * len(x)
    length = np.linalg.norm(d, axis=1)
    u = d / length[:, None]
    c = np.sqrt(2 * k)
    rows = np.repeat(np.arange(m), 4)
    cols = np.stack([2 * i, 2 * i + 1, 2 * j, 2 * j + 1], axis=1).ravel()
    vals = (c * np.concatenate([-u, u], axis=1)).ravel()
    r = scipy.sparse.csr_matrix((vals, (rows, cols)), shape=(m, n))
    f = c * (length - l0)
    block = (f * c / length)[:, None, None] * (np.eye(2)[None] - u[:, :, None] * u[:, None, :])
    pr, pc, pv = [], [], []
    for a in range(2):
        for bb in range(2):
            for (p, q, s) in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
                pr.append(2 * p + a)
                pc.append(2 * q + bb)
                pv.append(s * block[:, a, bb])
    p = scipy.sparse.csr_matrix((np.concatenate(pv), (np.concatenate(pr), np.concatenate(pc))), shape=(n, n))
    h = (r.T @ r + p).tocsc()
    rrt = (r @ r.T).tocsc()
    sigma = -1e-6 * abs(h.diagonal()).max()
    w = scipy.sparse.linalg.eigsh(rrt, k=4, sigma=sigma, which="LM", return_eigenvectors=False)
    n_s = int(np.sum(np.abs(w) < 1e-10))
    scipy.sparse.linalg.eigsh(h, k=lowest, sigma=sigma, which="LM", return_eigenvectors=False)
    scipy.sparse.linalg.eigsh(p.tocsc(), k=lowest, sigma=sigma, which="LM", return_eigenvectors=False)
    # G with point 0 held (the two translations removed).
    b, d2 = shear_blocks(x, edges, box, k, l0)
    free = np.arange(2, n)
    sol = scipy.sparse.linalg.spsolve(h[free][:, free].tocsc(), b[free])
    g = (d2 - b[free] @ sol) / (box[0] * box[1])
    return n_s, n - m + n_s, g


def generate(cells, lloyd, seed):
    # Random points in a periodic square of side sqrt(N), then Lloyd steps on the Voronoi of the
    # 9 periodic images (the Rust generator's preparation).
    side = np.sqrt(cells)
    pts = np.random.default_rng(seed).random((cells, 2)) * side
    offsets = np.array([[a, b] for a in (-1, 0, 1) for b in (-1, 0, 1)]) * side
    for _ in range(lloyd + 1):
        tiled = (pts[None] + offsets[:, None]).reshape(-1, 2)
        vor = scipy.spatial.Voronoi(tiled)
        centroids = np.empty_like(pts)
        for q in range(cells):
            poly = vor.vertices[vor.regions[vor.point_region[4 * cells + q]]]
            xs, ys = poly[:, 0], poly[:, 1]
            cross = xs * np.roll(ys, -1) - np.roll(xs, -1) * ys
            area = cross.sum() / 2
            centroids[q] = [((xs + np.roll(xs, -1)) * cross).sum() / (6 * area), ((ys + np.roll(ys, -1)) * cross).sum() / (6 * area)]
        pts = np.mod(centroids, side)
    return vor


def main():
    d, rust = sys.argv[1], json.load(open(sys.argv[2]))
    h_rust = np.load(f"{d}/hessian.npy")
    start, pos = np.load(f"{d}/start.npy"), np.load(f"{d}/positions.npy")
    edges, box = np.load(f"{d}/edges.npy"), np.load(f"{d}/box.npy")
    k, l0 = box[3], box[4]
    rows = []

    t = median_time(lambda: np.linalg.eigh(h_rust), 3)
    rows.append(("dense eigh of H, 2000 x 2000, with vectors", t, "numpy.linalg.eigh", rust["eigh_with_vectors"], "rigidity_core eigh"))

    import jax
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    i, j = jnp.asarray(edges[:, 0].astype(int)), jnp.asarray(edges[:, 1].astype(int))
    shift = jnp.asarray(np.stack([edges[:, 2] * box[0] + edges[:, 3] * box[2] * box[1], edges[:, 3] * box[1]], axis=1))

    def energy(flat):
        x = flat.reshape(-1, 2)
        dd = x[j] - x[i] + shift
        return k * jnp.sum((jnp.linalg.norm(dd, axis=1) - l0) ** 2)

    hess = jax.jit(jax.hessian(energy))
    xj = jnp.asarray(pos.ravel())
    h_jax = np.asarray(hess(xj).block_until_ready())
    err = np.abs(h_jax - h_rust).max() / np.abs(h_rust).max()
    if err > 1e-10:
        sys.exit(f"jax.hessian and the Rust Hessian differ by {err:.2e} of the scale")
    t = median_time(lambda: hess(xj).block_until_ready(), 5)
    for name in ("DSL", "num-dual", "hand-written"):
        rows.append((f"Hessian of 1500 springs ({name})", t, "jax.hessian (jit)", rust["hessian_assembly"][name], name))

    s = rust["sample"]
    t = median_time(lambda: generate(500, 5, 1), 1)
    rows.append(("sample: generation (Voronoi + 5 Lloyd steps)", t, "scipy.spatial.Voronoi", s["generate"], "rigidity"))
    t0 = time.perf_counter()
    x_min, steps = fire(start.copy(), edges, box, k, l0)
    t = time.perf_counter() - t0
    rows.append((f"sample: minimisation (numpy FIRE {steps} steps to 1e-12)", t, "numpy FIRE", s["minimise"], f"FIRE {s['fire_steps']} + Newton {s['newton_steps']}"))
    t_gen, t_min = rows[-2][1], rows[-1][1]
    t0 = time.perf_counter()
    g_dense = analysis(x_min, edges, box, k, l0)
    t_dense = time.perf_counter() - t0
    t0 = time.perf_counter()
    n_s, n0, g_sparse = sparse_analysis(x_min, edges, box, k, l0)
    t_sparse = time.perf_counter() - t0
    g_rust = s["shear_modulus"]
    for name, g in (("dense numpy", g_dense), ("scipy.sparse", g_sparse)):
        if abs(g - g_rust) > 1e-8 * abs(g_rust):
            sys.exit(f"G from the {name} analysis {g} differs from the Rust G {g_rust}")
    rows.append(("sample: dense analysis (4 eigendecompositions, G by Eq. 1)", t_dense, "numpy", s["analyse"], "rigidity analyze --method dense"))
    rows.append((f"sample: sparse analysis (N_s = {n_s}, N0 = {n0}, G, lowest 20 of H and P)", t_sparse, "scipy.sparse eigsh + spsolve", s["analyse_sparse"], "rigidity analyze --method sparse"))
    rust_gm = s["generate"] + s["minimise"]
    rows.append(("sample total, dense analysis", t_gen + t_min + t_dense, "numpy/scipy", rust_gm + s["analyse"], "rigidity"))
    rows.append(("sample total, sparse analysis", t_gen + t_min + t_sparse, "numpy/scipy", rust_gm + s["analyse_sparse"], "rigidity"))
    rows.append(("sample total: numpy dense (the paper's method) against rigidity sparse", t_gen + t_min + t_dense, "numpy/scipy", rust_gm + s["analyse_sparse"], "rigidity"))

    print(f"jax.hessian agrees with the Rust Hessian to {err:.1e} of its scale")
    print(f"G: Rust {g_rust:.10e}, numpy dense {g_dense:.10e}, scipy.sparse {g_sparse:.10e}")
    print()
    print("| task | Python | seconds | Rust | seconds | Python / Rust |")
    print("|---|---|---|---|---|---|")
    for task, tp, wp, tr, wr in rows:
        print(f"| {task} | {wp} | {tp:.4g} | {wr} | {tr:.4g} | {tp / tr:.2f} |")


if __name__ == "__main__":
    main()
