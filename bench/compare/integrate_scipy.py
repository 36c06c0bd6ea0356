"""scipy solve_ivp (RK45 and Radau) on the SymPy car (17 DOF), the counterpart of
tests/benches/integrate_car.rs: 10 s from y1 = 1 mm at rtol 1e-6, atol 1e-9, V = 40 m/s.

The right-hand side is sympy_models.lambdify_rhs (lambdified M and forcing, numpy.linalg.solve
per call). Prints one JSON object with wall and CPU times, steps and evaluations.
Run: python3 bench/compare/integrate_scipy.py
"""

import json
import time

import numpy as np
from scipy.integrate import solve_ivp

import sympy_models as sm


def main():
    md = sm.car_passenger()
    lm = sm.derive(md)
    rhs = sm.lambdify_rhs(md, lm)
    params = md.defaults(40.0)
    n = len(md.coords)
    x0 = np.zeros(2 * n)
    names = [q.func.__name__ for q in md.coords]
    iy1 = names.index("y1")
    x0[iy1] = 1e-3
    out = {"model": "car_passenger", "dof": n, "t_end": 10.0, "rtol": 1e-6, "atol": 1e-9}
    for method in ("RK45", "Radau"):
        wall, cpu = time.perf_counter(), time.process_time()
        sol = solve_ivp(lambda t, x: rhs(x, params), (0.0, 10.0), x0, method=method, rtol=1e-6, atol=1e-9)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        out[method] = {
            "success": bool(sol.success),
            "wall_s": wall,
            "cpu_s": cpu,
            "steps": int(len(sol.t) - 1),
            "evaluations": int(sol.nfev),
            "jacobians": int(sol.njev),
            "y1_end": float(sol.y[iy1, -1]),
        }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
