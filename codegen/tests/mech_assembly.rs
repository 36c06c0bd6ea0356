//! The derived linear matrices of the bogie and the car against an independent assembly
//! written here from the element list: masses and inertias on the diagonal, each spring's and
//! damper's stiffness from the first-order motion of its attachment points, the creep terms of
//! each conical wheelset from seed eq. 3. Nothing here uses the symbolic engine.

mod support;

use rail_codegen::mechanics::{self, DeriveOptions};
use rail_dsl::ir::{self, Expr};
use support::load_model;

/// Which coordinate moves a body laterally, in yaw and in roll.
#[derive(Clone, Copy, Debug, Default)]
struct BodyDofs {
    lateral: Option<usize>,
    yaw: Option<usize>,
    roll: Option<usize>,
}

fn coord_of(e: &Expr) -> Option<usize> {
    match e {
        Expr::Coord(c) => Some(c.index()),
        _ => None,
    }
}

fn dofs(body: &ir::Body) -> BodyDofs {
    let mut d = BodyDofs { lateral: coord_of(&body.position[1]), ..Default::default() };
    for r in &body.rotations {
        match (r.axis, coord_of(&r.angle)) {
            (ir::Axis::Z, Some(c)) => d.yaw = Some(c),
            (ir::Axis::X, Some(c)) => d.roll = Some(c),
            _ => {}
        }
    }
    d
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// The assembled (M, B, C), row-major.
fn assemble(model: &ir::Model, values: &[f64]) -> [Vec<f64>; 3] {
    let n = model.coords.len();
    let ev = |e: &Expr| e.eval_params(values);
    let mut m = vec![0.0; n * n];
    let mut b = vec![0.0; n * n];
    let mut c = vec![0.0; n * n];
    let body_dofs: Vec<BodyDofs> = model.bodies.iter().map(dofs).collect();
    // Inertia: at rest ω = (φ̇, 0, ψ̇) for yaw(ψ) roll(φ), and the centre moves by ẏ.
    for (body, d) in model.bodies.iter().zip(&body_dofs) {
        let i = |r: usize, s: usize| ev(&body.inertia[r][s]);
        if let Some(y) = d.lateral {
            m[y * n + y] += ev(&body.mass);
        }
        if let Some(p) = d.yaw {
            m[p * n + p] += i(2, 2);
        }
        if let Some(f) = d.roll {
            m[f * n + f] += i(0, 0);
        }
        if let (Some(p), Some(f)) = (d.yaw, d.roll) {
            m[p * n + f] += i(2, 0);
            m[f * n + p] += i(0, 2);
        }
    }
    // A point's rest position and its first-order displacement per coordinate:
    // δr = e_y δy + θ × p with the small rotation θ = (φ, 0, ψ).
    let place = |p: &ir::Point| -> ([f64; 3], Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let off = [ev(&p.offset[0]), ev(&p.offset[1]), ev(&p.offset[2])];
        let mut dr = vec![[0.0; 3]; n];
        let mut theta = vec![[0.0; 3]; n];
        match &p.frame {
            ir::FrameRef::Track => (off, dr, theta),
            ir::FrameRef::Body { body, .. } => {
                let bd = &model.bodies[body.index()];
                let d = body_dofs[body.index()];
                // The rest position relative to the track origin (the forward coordinate at 0).
                let centre = [0, 1, 2].map(|k| bd.position[k].eval(&|_| 0.0, values));
                if let Some(y) = d.lateral {
                    dr[y][1] += 1.0;
                }
                if let Some(q) = d.yaw {
                    theta[q] = [0.0, 0.0, 1.0];
                    let v = cross([0.0, 0.0, 1.0], off);
                    dr[q] = [dr[q][0] + v[0], dr[q][1] + v[1], dr[q][2] + v[2]];
                }
                if let Some(q) = d.roll {
                    theta[q] = [1.0, 0.0, 0.0];
                    let v = cross([1.0, 0.0, 0.0], off);
                    dr[q] = [dr[q][0] + v[0], dr[q][1] + v[1], dr[q][2] + v[2]];
                }
                ([centre[0] + off[0], centre[1] + off[1], centre[2] + off[2]], dr, theta)
            }
        }
    };
    for el in &model.elements {
        let (ra, dra, _) = place(&el.a);
        let (rb, drb, thb) = place(&el.b);
        let axes: Vec<(usize, f64)> = match &el.direction {
            ir::Direction::Axis(a, ir::Characteristic::Linear(k)) => vec![(a.index(), ev(k))],
            ir::Direction::Diagonal(ks) => (0..3).map(|j| (j, ev(&ks[j]))).collect(),
            other => panic!("the assembly handles linear elements only, not {other:?}"),
        };
        for (axis, k) in axes {
            let mut e = [0.0; 3];
            e[axis] = 1.0;
            // u ≈ (δr_a − δr_b)·e + (r_a − r_b)·(θ_b × e)
            let grad: Vec<f64> = (0..n)
                .map(|q| {
                    let rel: f64 = (0..3).map(|x| (dra[q][x] - drb[q][x]) * e[x]).sum();
                    let de = cross(thb[q], e);
                    rel + (0..3).map(|x| (ra[x] - rb[x]) * de[x]).sum::<f64>()
                })
                .collect();
            let target = match el.kind {
                ir::ElementKind::Spring => &mut c,
                ir::ElementKind::Damper => &mut b,
            };
            for i in 0..n {
                for j in 0..n {
                    target[i * n + j] += k * grad[i] * grad[j];
                }
            }
        }
    }
    // Creep, seed eq. 3 per wheelset with f11 longitudinal and f22 lateral:
    //   2 f22 (ẏ/V − ψ) in the lateral equation, 2 f11 d (d ψ̇/V + γ y/r0) in the yaw equation.
    let v = values[model.speed.unwrap().index()];
    for ws in &model.wheelsets {
        let d = body_dofs[ws.body.index()];
        let (y, p) = (d.lateral.unwrap(), d.yaw.unwrap());
        let ir::CreepLaw::Linear { f11, f22, .. } = &ws.creep else { panic!("linear creep") };
        let ir::Profile::Cone(g) = &ws.profile else { panic!("conical profile") };
        let (f11, f22, g) = (ev(f11), ev(f22), ev(g));
        let (hg, r0) = (ev(&ws.half_gauge), ev(&ws.radius));
        b[y * n + y] += 2.0 * f22 / v;
        c[y * n + p] += -2.0 * f22;
        b[p * n + p] += 2.0 * f11 * hg * hg / v;
        c[p * n + y] += 2.0 * f11 * hg * g / r0;
    }
    [m, b, c]
}

fn compare(name: &str) {
    let model = load_model(name);
    let eom = mechanics::derive(&model, &DeriveOptions::default()).unwrap();
    let n = eom.n();
    let mut values = model.param_values();
    for speed in [40.0, 83.0] {
        values[model.speed.unwrap().index()] = speed;
        let got = eom.linear_at(&values);
        let want = assemble(&model, &values);
        for (k, mat) in ["M", "B", "C"].iter().enumerate() {
            let scale = want[k].iter().fold(0.0f64, |a, x| a.max(x.abs()));
            for i in 0..n {
                for j in 0..n {
                    let (g, w) = (got[k][i * n + j], want[k][i * n + j]);
                    // Sums of a few dozen products: 1e-9 of the matrix scale is far above
                    // their round-off and far below any missing term.
                    assert!(
                        (g - w).abs() <= 1e-9 * scale,
                        "{name} at {speed} m/s: {mat}[{},{}] derived {g}, assembled {w}",
                        model.coords[i].name,
                        model.coords[j].name
                    );
                }
            }
        }
        // Force structure: M symmetric; G = 0 (no gyroscopic coupling without wheelset roll);
        // the skew part N of C is the creep's circulatory part, −f22 and f11 d γ/r0 halves.
        let [m, b, c] = &got;
        let (_, g) = mechanics::force_structure(b, n);
        let (_, nn) = mechanics::force_structure(c, n);
        let (_, nw) = mechanics::force_structure(&want[2], n);
        for i in 0..n {
            for j in 0..n {
                assert!((m[i * n + j] - m[j * n + i]).abs() <= 1e-12 * m[i * n + i].abs().max(1.0));
                assert!(g[i * n + j].abs() <= 1e-9 * b.iter().fold(0.0f64, |a, x| a.max(x.abs())));
                assert!((nn[i * n + j] - nw[i * n + j]).abs() <= 1e-9 * nw.iter().fold(1.0f64, |a, x| a.max(x.abs())));
            }
        }
    }
}

#[test]
fn bogie_two_axle_matches_the_independent_assembly() {
    compare("bogie_two_axle.rail");
}

#[test]
fn car_passenger_matches_the_independent_assembly() {
    compare("car_passenger.rail");
}
