#!/usr/bin/env python3
"""Peer baseline: rail's models in sympy.physics.mechanics.

The models wheelset_suspended, bogie_two_axle and car_passenger of ../../models/*.rail, built
with the same coordinates, parameters (same names, same SI defaults) and elements:

- rigid bodies with König's kinetic energy (sympy's RigidBody), orientations as the same
  sequences of elementary rotations (yaw, then roll);
- springs as potential energy 1/2 k u^2, dampers as equal and opposite point forces -c u' e, with
  u = (r_a - r_b) . e, e an axis of the second point's frame, measured from the undisturbed
  place (all attachment pairs coincide in the undisturbed state, so u vanishes there);
- wheel-rail contact forces as generalised forces (LagrangesMethod's forcelist): the velocity
  of the wheel's material point at the contact, divided by V, gives the creepages in the
  axle-box frame; linear creep X = -f11 xi_x, Y = -f22 xi_y; conical profile, rolling radius
  r0 +- gamma y;
- the forward motion and the wheel spin taken as steady (the track origin moves at V, each
  wheel spins at V/r0 relative to its axle box), which is what rail's Routh elimination of the
  cyclic coordinates gives for these models (no coupling between the cyclic and the position
  velocities in T).

For each model: derive (LagrangesMethod.form_lagranges_equations), linearise about the
undisturbed motion (LagrangesMethod.linearize, mass-matrix form, no symbolic inversion), and
lambdify the nonlinear first-order right-hand side (mass matrix and forcing, solved
numerically per call, cse=True). Prints one JSON object with the timings, the number of
degrees of freedom, and checks at the default parameters: the largest real part of the
eigenvalues at the default speed, the critical speed in 1..150 m/s (scan in 1 m/s steps, then
bisection) with the hunting frequency there, and for wheelset_suspended the closed-form
critical speed of seed eq. 6. `--matrices` adds the linear M, B, C (second-order form, SI, coordinates in
declaration order) at the default speed, for a cross-check against `rail linear --json`.

Run: pip install sympy numpy scipy; python3 sympy_models.py [--models a,b] [--calls N]
"""

import argparse
import json
import platform
import sys
import time

import numpy as np
import sympy as sp
from sympy.physics.mechanics import (
    LagrangesMethod,
    Point,
    ReferenceFrame,
    RigidBody,
    dynamicsymbols,
    inertia,
)

T_SYM = dynamicsymbols._t


class Model:
    """A multibody model moving along the track at steady speed V (sympy mechanics objects)."""

    def __init__(self, name, params):
        self.name = name
        # Parameters: name -> (symbol, default SI value), in declaration order as in the .rail.
        self.params = {k: (sp.Symbol(k, positive=True), v) for k, v in params.items()}
        self.V = sp.Symbol("V", positive=True)
        self.N = ReferenceFrame("N")
        self.O = Point("O")
        self.O.set_vel(self.N, 0)
        self.coords = []
        self.bodies = []
        self.potential = sp.Integer(0)
        self.forces = []
        # Frames by name: (frame, position of the body centre relative to the track origin).
        self.frames = {"track": (self.N, sp.S(0) * self.N.x)}

    def p(self, name):
        return self.params[name][0]

    def coord(self, name):
        q = dynamicsymbols(name)
        self.coords.append(q)
        return q

    def body(self, name, mass, inertias, position, rotations, spin=None):
        """A rigid body; `position` (x, y, z) relative to the track origin (s, 0, 0);
        `rotations` a list of (axis, angle) applied intrinsically; `spin` a steady rate about
        the last frame's y axis (the wheel spin), the inertia being symmetric about it."""
        frame = self.N
        for i, (axis, angle) in enumerate(rotations):
            frame = frame.orientnew(f"{name}_R{i}", "Axis", (angle, getattr(frame, axis)))
        rel = position[0] * self.N.x + position[1] * self.N.y + position[2] * self.N.z
        centre = Point(f"{name}_C")
        centre.set_vel(self.N, self.V * self.N.x + rel.dt(self.N))
        box = frame
        if spin is not None:
            # Steady spin relative to the axle box: only the angular velocity is needed; the
            # inertia (Jx = Jz) is the same in the box axes at every spin angle.
            body_frame = ReferenceFrame(f"{name}_W")
            body_frame.set_ang_vel(self.N, box.ang_vel_in(self.N) + spin * box.y)
        else:
            body_frame = box
        dyadic = inertia(box, *inertias)
        rb = RigidBody(name, centre, body_frame, mass, (dyadic, centre))
        self.bodies.append(rb)
        self.frames[name] = (box, rel)
        self.frames[name + ".W"] = (body_frame, rel)
        return rb

    def _point(self, frame_name, offset):
        frame, rel = self.frames[frame_name]
        r = rel + offset[0] * frame.x + offset[1] * frame.y + offset[2] * frame.z
        pt = Point(f"P{len(self.forces)}_{frame_name}")
        pt.set_vel(self.N, self.V * self.N.x + r.dt(self.N))
        return pt, r, frame

    def _u(self, a, pa, b, pb, axis):
        _, ra, _ = self._point(a, pa)
        _, rb, fb = self._point(b, pb)
        return (ra - rb).dot(getattr(fb, axis))

    def spring(self, a, pa, b, pb, axis, k):
        u = self._u(a, pa, b, pb, axis)
        self.potential += k * u**2 / 2

    def damper(self, a, pa, b, pb, axis, c):
        """Equal and opposite point forces -c u' e on the two attachment points."""
        pt_a, ra, _ = self._point(a, pa)
        pt_b, rb, fb = self._point(b, pb)
        e = getattr(fb, axis)
        u_dot = sp.diff((ra - rb).dot(e), T_SYM)
        self.forces.append((pt_a, -c * u_dot * e))
        self.forces.append((pt_b, c * u_dot * e))

    def wheelset(self, body, y, d, r0, gamma, f11, f22):
        """Two conical wheels of the body, contacts at ±d, rolling radii r0 ± gamma y; linear
        creep in the axle-box frame."""
        rb = next(b for b in self.bodies if b.name == body)
        box, rel = self.frames[body]
        omega = rb.frame.ang_vel_in(self.N)
        v_centre = rb.masscenter.vel(self.N)
        for side in (+1, -1):
            radius = r0 + side * gamma * y
            arm = side * d * box.y - radius * box.z
            v_contact = v_centre + omega.cross(arm)
            xi_x = v_contact.dot(box.x) / self.V
            xi_y = v_contact.dot(box.y) / self.V
            pt = Point(f"{body}_contact{side}")
            pt.set_vel(self.N, v_contact)
            self.forces.append((pt, -f11 * xi_x * box.x - f22 * xi_y * box.y))

    def lagrangian(self):
        kinetic = sum(b.kinetic_energy(self.N) for b in self.bodies)
        return kinetic - self.potential

    def symbols(self):
        return [s for s, _ in self.params.values()] + [self.V]

    def defaults(self, speed):
        return [v for _, v in self.params.values()] + [speed]


# ---- the models (mirroring ../../models/*.rail) ----------------------------------------------

WHEELSET_SUSPENDED = dict(
    m=1500.0, J=800.0, r0=0.45, d=0.75, gamma=0.05, f=6.0e6, ky=1.5e6, kx=0.8e6, b=1.0
)
MANCHESTER_WHEELSET = dict(
    mw=1813.0, Jw=1120.0, Jwy=112.0, r0=0.46, d=0.75, gamma=0.15, f11=9.75e6, f22=8.77e6
)
MANCHESTER_BOGIE = dict(
    mf=2615.0, Jfx=1722.0, Jfy=1476.0, Jfz=3067.0, hf=0.6, a=1.28, b1=1.0,
    kx1=31.391e6, ky1=3.884e6, cx1=15e3, cy1=2e3,
)
MANCHESTER_SECONDARY = dict(b2=1.0, hs=0.83, kx2=160e3, ky2=160e3, cy2=32e3, cx2=200e3)
CAR_BODY = dict(
    mc=32000.0, Jcx=56800.0, Jcy=1970000.0, Jcz=1970000.0, hc=1.8, lc=9.5,
    kz1=1.22e6, cz1=4e3, kz2=430e3, cz2=20e3,
)


def wheelset_suspended():
    md = Model("wheelset_suspended", WHEELSET_SUSPENDED)
    p = md.p
    y, psi = md.coord("y"), md.coord("psi")
    md.body("axle", p("m"), (p("J"), 100, p("J")), (0, y, 0), [("z", psi)],
            spin=md.V / p("r0"))
    for side in (+1, -1):
        pt = (0, side * p("b"), 0)
        md.spring("axle", pt, "track", pt, "y", p("ky"))
        md.spring("axle", pt, "track", pt, "x", p("kx"))
    md.wheelset("axle", y, p("d"), p("r0"), p("gamma"), p("f"), p("f"))
    return md


def _axle(md, name, x, y, psi):
    p = md.p
    md.body(name, p("mw"), (p("Jw"), p("Jwy"), p("Jw")), (x, y, p("r0")), [("z", psi)],
            spin=md.V / p("r0"))


def _primary(md, axle, frame, x, springs_z=False):
    """Primary suspension of one axle at longitudinal offset x in the frame."""
    p = md.p
    for side in (+1, -1):
        pa = (0, side * p("b1"), 0)
        pb = (x, side * p("b1"), p("r0") - p("hf"))
        axes = [("x", "kx1", "cx1"), ("y", "ky1", "cy1")]
        if springs_z:
            axes.append(("z", "kz1", "cz1"))
        for axis, k, c in axes:
            md.spring(axle, pa, frame, pb, axis, p(k))
            md.damper(axle, pa, frame, pb, axis, p(c))


def bogie_two_axle():
    md = Model("bogie_two_axle", {**MANCHESTER_WHEELSET, **MANCHESTER_BOGIE,
                                  **MANCHESTER_SECONDARY})
    p = md.p
    yf, psif = md.coord("yf"), md.coord("psif")
    y1, psi1 = md.coord("y1"), md.coord("psi1")
    y2, psi2 = md.coord("y2"), md.coord("psi2")
    md.body("frame", p("mf"), (p("Jfx"), p("Jfy"), p("Jfz")), (0, yf, p("hf")), [("z", psif)])
    _axle(md, "axle1", p("a"), y1, psi1)
    _axle(md, "axle2", -p("a"), y2, psi2)
    _primary(md, "axle1", "frame", p("a"))
    _primary(md, "axle2", "frame", -p("a"))
    for side in (+1, -1):
        pa = (0, side * p("b2"), p("hs") - p("hf"))
        pb = (0, side * p("b2"), p("hs"))
        md.spring("frame", pa, "track", pb, "x", p("kx2"))
        md.spring("frame", pa, "track", pb, "y", p("ky2"))
        md.damper("frame", pa, "track", pb, "y", p("cy2"))
        md.damper("frame", pa, "track", pb, "x", p("cx2"))
    for axle, y in (("axle1", y1), ("axle2", y2)):
        md.wheelset(axle, y, p("d"), p("r0"), p("gamma"), p("f11"), p("f22"))
    return md


def car_passenger():
    md = Model("car_passenger", {**MANCHESTER_WHEELSET, **MANCHESTER_BOGIE,
                                 **MANCHESTER_SECONDARY, **CAR_BODY})
    p = md.p
    yc, psic, phic = md.coord("yc"), md.coord("psic"), md.coord("phic")
    frames = []
    for i in (1, 2):
        frames.append((md.coord(f"yf{i}"), md.coord(f"psif{i}"), md.coord(f"phif{i}")))
    axles = [(md.coord(f"y{k}"), md.coord(f"psi{k}")) for k in (1, 2, 3, 4)]
    md.body("carbody", p("mc"), (p("Jcx"), p("Jcy"), p("Jcz")), (0, yc, p("hc")),
            [("z", psic), ("x", phic)])
    lc, a = p("lc"), p("a")
    for i, (yf, psif, phif) in enumerate(frames, start=1):
        xf = lc if i == 1 else -lc
        md.body(f"frame{i}", p("mf"), (p("Jfx"), p("Jfy"), p("Jfz")), (xf, yf, p("hf")),
                [("z", psif), ("x", phif)])
    x_axle = [lc + a, lc - a, -lc + a, -lc - a]
    for k, (y, psi) in enumerate(axles, start=1):
        _axle(md, f"axle{k}", x_axle[k - 1], y, psi)
        frame = "frame1" if k <= 2 else "frame2"
        _primary(md, f"axle{k}", frame, a if k % 2 == 1 else -a, springs_z=True)
    for i in (1, 2):
        xb = lc if i == 1 else -lc
        for side in (+1, -1):
            pa = (xb, side * p("b2"), p("hs") - p("hc"))
            pb = (0, side * p("b2"), p("hs") - p("hf"))
            for axis, k, c in (("x", "kx2", "cx2"), ("y", "ky2", "cy2"), ("z", "kz2", "cz2")):
                md.spring("carbody", pa, f"frame{i}", pb, axis, p(k))
                md.damper("carbody", pa, f"frame{i}", pb, axis, p(c))
    for k, (y, _) in enumerate(axles, start=1):
        md.wheelset(f"axle{k}", y, p("d"), p("r0"), p("gamma"), p("f11"), p("f22"))
    return md


MODELS = {
    "wheelset_suspended": (wheelset_suspended, 30.0),
    "bogie_two_axle": (bogie_two_axle, 40.0),
    "car_passenger": (car_passenger, 40.0),
}


# ---- derivation, linearisation, lambdify -----------------------------------------------------


def derive(md):
    lm = LagrangesMethod(md.lagrangian(), md.coords, forcelist=md.forces, frame=md.N)
    lm.form_lagranges_equations()
    return lm


def linearise(md, lm):
    """M, A of the first-order linear system M x' = A x, x = (q, q'), about q = q' = 0."""
    qd = [q.diff(T_SYM) for q in md.coords]
    op = {q: 0 for q in md.coords}
    op.update({v: 0 for v in qd})
    op.update({v.diff(T_SYM): 0 for v in qd})
    m_full, a_full, _, _ = lm.linearize(q_ind=md.coords, qd_ind=qd, op_point=op, A_and_B=False)
    return m_full, a_full


def second_order(m_full, a_full, n):
    """M, B, C of M q'' + B q' + C q = 0 from the first-order form [[I,0],[0,M]] x' = A x."""
    mass = m_full[n:, n:]
    stiffness = -a_full[n:, :n]
    damping = -a_full[n:, n:]
    return mass, damping, stiffness


def linear_evaluator(md, mbc):
    """(speed, overrides) -> numeric M, B, C, via lambdify (parameters as arguments)."""
    funcs = [sp.lambdify([md.symbols()], x, "numpy", cse=True) for x in mbc]
    names = list(md.params)

    def at(speed, overrides=None):
        vals = md.defaults(speed)
        for k, v in (overrides or {}).items():
            vals[names.index(k)] = v
        return [np.array(f(vals), dtype=float) for f in funcs]

    return at


def eigenvalues(mass, damping, stiffness):
    n = mass.shape[0]
    minv = np.linalg.inv(mass)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ stiffness, -minv @ damping]])
    return np.linalg.eigvals(a)


def critical_speed(at, lo=1.0, hi=150.0, step=1.0):
    """Lowest speed in [lo, hi] where max Re(lambda) crosses zero (scan, then bisection), with
    the frequency of the root that crosses; None when stable over the whole range."""

    def h(v):
        return max(eigenvalues(*at(v)).real)

    prev = lo
    if h(lo) > 0:
        return None
    v = lo + step
    while v <= hi:
        if h(v) > 0:
            a, b = prev, v
            for _ in range(60):
                mid = 0.5 * (a + b)
                a, b = (mid, b) if h(mid) <= 0 else (a, mid)
            lam = eigenvalues(*at(b))
            root = lam[np.argmax(lam.real)]
            return float(b), float(abs(root.imag) / (2 * np.pi))
        prev, v = v, v + step
    return None


def lambdify_rhs(md, lm):
    """x' = F(x, p) as a numpy callable: lambdified mass matrix and forcing, solved per call."""
    qd = [q.diff(T_SYM) for q in md.coords]
    xs = sp.symbols(f"x0:{2 * len(md.coords)}")
    to_x = dict(zip(md.coords + qd, xs))
    mass_full = lm.mass_matrix_full.xreplace(to_x)
    forcing_full = lm.forcing_full.xreplace(to_x)
    args = (xs, md.symbols())
    f_mass = sp.lambdify(args, mass_full, "numpy", cse=True)
    f_forcing = sp.lambdify(args, forcing_full, "numpy", cse=True)

    def rhs(x, params):
        return np.linalg.solve(f_mass(x, params), f_forcing(x, params)).ravel()

    return rhs


class Clock:
    """Wall and CPU time of a stage (the machine may be shared: CPU time is the steadier)."""

    def __enter__(self):
        self.wall, self.cpu = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.wall
        self.cpu = time.process_time() - self.cpu


def run(name, calls, with_matrices):
    build, speed = MODELS[name]
    with Clock() as c_derive:
        md = build()
        lm = derive(md)
    with Clock() as c_linear:
        m_full, a_full = linearise(md, lm)
    with Clock() as c_lambdify:
        rhs = lambdify_rhs(md, lm)
    n = len(md.coords)
    params = md.defaults(speed)
    x = np.full(2 * n, 1e-3)
    rhs(x, params)  # warm-up
    with Clock() as c_calls:
        for _ in range(calls):
            rhs(x, params)

    at = linear_evaluator(md, second_order(m_full, a_full, n))
    mass, damping, stiffness = at(speed)
    lam = eigenvalues(mass, damping, stiffness)
    crit = critical_speed(at)
    out = {
        "model": name,
        "dof": n,
        "coords": [str(q.func) for q in md.coords],
        "derive_s": c_derive.wall,
        "derive_cpu_s": c_derive.cpu,
        "linearise_s": c_linear.wall,
        "linearise_cpu_s": c_linear.cpu,
        "lambdify_s": c_lambdify.wall,
        "rhs_calls": calls,
        "rhs_us_per_call": c_calls.wall / calls * 1e6,
        "rhs_cpu_us_per_call": c_calls.cpu / calls * 1e6,
        "speed": speed,
        "h_max": float(max(lam.real)),
        "critical_speed": crit[0] if crit else None,
        "critical_frequency_hz": crit[1] if crit else None,
    }
    if name == "wheelset_suspended":
        # Seed eq. 6 with tau = 2 ky/m (equal partial frequencies ky/m = kx b^2/J).
        v = WHEELSET_SUSPENDED
        out["closed_form_critical_speed"] = float(
            np.sqrt(2 * v["ky"] / v["m"] * v["d"] * v["r0"] / v["gamma"])
        )
    if with_matrices:
        out["M"], out["B"], out["C"] = (x.tolist() for x in (mass, damping, stiffness))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default=",".join(MODELS), help="comma-separated model names")
    ap.add_argument("--calls", type=int, default=2000, help="right-hand-side calls to time")
    ap.add_argument("--matrices", action="store_true", help="print linear M, B, C too")
    args = ap.parse_args()
    results = []
    for name in args.models.split(","):
        if name not in MODELS:
            sys.exit(f"unknown model {name!r}; known: {', '.join(MODELS)}")
        results.append(run(name, args.calls, args.matrices))
    print(json.dumps({
        "sympy": sp.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "machine": platform.processor() or platform.machine(),
        "results": results,
    }, indent=1))


if __name__ == "__main__":
    main()
