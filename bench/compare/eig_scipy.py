"""Side-by-side: rail's eigen-decomposition (faer evd_real + balancing) against
scipy.linalg.eig (LAPACK dgeev, which balances too) on the same first-order matrices.

    cargo run --release -p rail-runtime --example dump_eig_matrices > /tmp/eig_matrices.json
    python3 bench/compare/eig_scipy.py /tmp/eig_matrices.json

Both sides single-threaded (faer Par::Seq; BLAS threads set to 1 below). Run the two commands
back to back: on a shared machine the timings move with the load. Prints per matrix: order, rail's and scipy's time for eigenvalues + left + right vectors, the
ratio, and the largest distance between the two spectra relative to the spectral radius.
"""

import json
import os
import sys
import timeit

# rail runs faer with Par::Seq: compare against single-threaded LAPACK/BLAS.
for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import numpy as np
import scipy.linalg


def spectrum_distance(a, b):
    """Greedy nearest matching of two multisets of complex numbers."""
    b = list(b)
    worst = 0.0
    for z in a:
        k = min(range(len(b)), key=lambda i: abs(b[i] - z))
        worst = max(worst, abs(b[k] - z))
        b.pop(k)
    return worst


def main(path):
    cases = json.load(open(path))
    print(f"{'matrix':<26} {'order':>5} {'rail us':>10} {'scipy us':>10} {'ratio':>6} {'rel. diff':>10}")
    for case in cases:
        a = np.array(case["a"], dtype=float)
        ours = np.array([complex(re, im) for re, im in case["rail_eigenvalues"]])
        w, vl, vr = scipy.linalg.eig(a, left=True, right=True)
        number, total = timeit.Timer(lambda: scipy.linalg.eig(a, left=True, right=True)).autorange()
        reps = max(number, int(number * 0.3 / total) + 1)
        seconds = timeit.timeit(lambda: scipy.linalg.eig(a, left=True, right=True), number=reps)
        scipy_us = seconds / reps * 1e6
        scale = max(abs(w))
        diff = spectrum_distance(w, ours) / scale
        rail_us = case["rail_us_left_right"]
        print(f"{case['name']:<26} {case['order']:>5} {rail_us:>10.1f} {scipy_us:>10.1f} {rail_us / scipy_us:>6.2f} {diff:>10.2e}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "/tmp/eig_matrices.json")
