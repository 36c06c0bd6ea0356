//! The first-order right-hand side of `M(q, t) q̈ = h(q, q̇, t)` for integrators:
//! state `x = (q, q̇)` (length 2n), `ẋ = (q̇, M⁻¹ h)`.
//!
//! The mass matrix is never inverted. How q̈ = M⁻¹ h is solved follows
//! [`SecondOrder::mass_structure`]: a general M is factored by LU with partial pivoting at every
//! evaluation; a diagonal M is divided by; a constant M (parameters only) is evaluated and
//! factored once and again only after [`FirstOrder::model_mut`] (the only way its parameters
//! can change). Every path works in preallocated buffers, so [`FirstOrder::rhs_into`] does not
//! allocate, and every path applies the same singularity test (pivot against `n ε max|M|`); on
//! a diagonal M the LU performs exactly the divisions, so the paths agree to the last bit.
//! Inputs (track irregularities) enter through the time argument of the model's forcing.

use crate::model::{MassStructure, SecondOrder};

/// The mass matrix was singular (or numerically so) at time `t`.
#[derive(Clone, Debug, PartialEq)]
pub struct SingularMass {
    /// Time of the evaluation, s.
    pub t: f64,
    /// Elimination step (column) at which no usable pivot was left.
    pub step: usize,
    /// The coordinate of that column.
    pub coord: String,
    /// The largest remaining pivot candidate (in absolute value).
    pub pivot: f64,
    /// The largest entry of M, the scale the pivot is compared with.
    pub scale: f64,
}

impl std::fmt::Display for SingularMass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the mass matrix is singular at t = {} s: pivot {:e} for coordinate `{}` (step {}), against entries up to {:e}",
            self.t, self.pivot, self.coord, self.step, self.scale
        )
    }
}
impl std::error::Error for SingularMass {}

/// Factors the row-major `n × n` matrix `a` in place (`P A = L U`, unit lower L) and returns
/// the pivot rows in `perm`. `Err((step, pivot, scale))` when a pivot is not larger than
/// `n ε · max|a_ij|`, below which the solve would only return rounding noise.
pub fn lu_factor(a: &mut [f64], n: usize, perm: &mut [usize]) -> Result<(), (usize, f64, f64)> {
    let scale = a[..n * n].iter().fold(0.0_f64, |s, x| s.max(x.abs()));
    let tiny = n as f64 * f64::EPSILON * scale;
    for k in 0..n {
        let (mut p, mut best) = (k, a[k * n + k].abs());
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > best {
                (p, best) = (i, v);
            }
        }
        // NaN entries count as singular too.
        if best.is_nan() || best <= tiny {
            return Err((k, best, scale));
        }
        perm[k] = p;
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        let pivot = a[k * n + k];
        for i in k + 1..n {
            let l = a[i * n + k] / pivot;
            a[i * n + k] = l;
            for j in k + 1..n {
                a[i * n + j] -= l * a[k * n + j];
            }
        }
    }
    Ok(())
}

/// Solves `A x = b` in place in `b`, with `a` and `perm` from [`lu_factor`].
pub fn lu_solve(a: &[f64], n: usize, perm: &[usize], b: &mut [f64]) {
    for (k, &p) in perm.iter().enumerate().take(n) {
        b.swap(k, p);
    }
    for i in 0..n {
        let mut s = b[i];
        for j in 0..i {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s / a[i * n + i];
    }
}

/// A diagonal M stored in a row-major `n × n` buffer: `Err((step, pivot, scale))` under the
/// pivot test of [`lu_factor`] (for a diagonal matrix its pivots are the diagonal entries).
fn check_diagonal(a: &[f64], n: usize) -> Result<(), (usize, f64, f64)> {
    let scale = (0..n).fold(0.0_f64, |s, i| s.max(a[i * (n + 1)].abs()));
    let tiny = n as f64 * f64::EPSILON * scale;
    for k in 0..n {
        let pivot = a[k * (n + 1)].abs();
        if pivot.is_nan() || pivot <= tiny {
            return Err((k, pivot, scale));
        }
    }
    Ok(())
}

/// A second-order model with the buffers its first-order right-hand side needs.
#[derive(Clone, Debug)]
pub struct FirstOrder<M> {
    model: M,
    mass: Vec<f64>,
    perm: Vec<usize>,
    /// `mass` (and `perm`) hold the checked, factored M of a constant mass matrix for the
    /// current parameters.
    factored: bool,
}

impl<M: SecondOrder> FirstOrder<M> {
    pub fn new(model: M) -> FirstOrder<M> {
        let n = model.n_coords();
        FirstOrder { model, mass: vec![0.0; n * n], perm: vec![0; n], factored: false }
    }
    pub fn model(&self) -> &M {
        &self.model
    }
    /// The model, e.g. to change a parameter between integrations. A constant mass matrix is
    /// evaluated and factored again at the next evaluation.
    pub fn model_mut(&mut self) -> &mut M {
        self.factored = false;
        &mut self.model
    }
    pub fn into_model(self) -> M {
        self.model
    }
    /// Length of the state, 2n.
    pub fn dim(&self) -> usize {
        2 * self.model.n_coords()
    }

    /// Writes `ẋ = (q̇, M⁻¹ h)` for `x = (q, q̇)` at time `t`.
    pub fn rhs_into(&mut self, t: f64, x: &[f64], xdot: &mut [f64]) -> Result<(), SingularMass> {
        let n = self.model.n_coords();
        let (q, qd) = x.split_at(n);
        let (qdot, qdd) = xdot.split_at_mut(n);
        qdot.copy_from_slice(qd);
        let structure = self.model.mass_structure();
        if !(structure.is_constant() && self.factored) {
            self.model.mass_into(t, q, &mut self.mass);
            let checked = if structure.is_diagonal() {
                check_diagonal(&self.mass, n)
            } else {
                lu_factor(&mut self.mass, n, &mut self.perm)
            };
            checked.map_err(|(step, pivot, scale)| SingularMass {
                t,
                step,
                coord: self.model.coord_name(step).to_string(),
                pivot,
                scale,
            })?;
            self.factored = structure.is_constant();
        }
        // M checked above: a constant diagonal one may be divided by inside the model.
        if structure == MassStructure::ConstantDiagonal && self.model.accelerations_into(t, q, qd, qdd) {
            return Ok(());
        }
        self.model.forcing_into(t, q, qd, qdd);
        if structure.is_diagonal() {
            for (i, a) in qdd.iter_mut().enumerate() {
                *a /= self.mass[i * (n + 1)];
            }
        } else {
            lu_solve(&self.mass, n, &self.perm, qdd);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{MassStructure, Model};

    /// Two coordinates with M = [[2, 1], [1, a]] and h = (q̇₀, q₁ + t).
    #[derive(Debug)]
    struct Coupled {
        a: f64,
    }
    impl Model for Coupled {
        fn name(&self) -> &str {
            "coupled"
        }
        fn n_coords(&self) -> usize {
            2
        }
        fn coord_name(&self, i: usize) -> &str {
            ["u", "w"][i]
        }
        fn coord_unit(&self, _: usize) -> &str {
            "m"
        }
        fn n_params(&self) -> usize {
            0
        }
        fn param_name(&self, _: usize) -> &str {
            unreachable!("Coupled has no parameters")
        }
        fn param_unit(&self, _: usize) -> &str {
            unreachable!("Coupled has no parameters")
        }
        fn param(&self, _: usize) -> f64 {
            unreachable!("Coupled has no parameters")
        }
        fn set_param(&mut self, _: usize, _: f64) {}
        fn speed_index(&self) -> Option<usize> {
            None
        }
    }
    impl SecondOrder for Coupled {
        fn mass_into(&self, _t: f64, _q: &[f64], m: &mut [f64]) {
            m.copy_from_slice(&[2.0, 1.0, 1.0, self.a]);
        }
        fn forcing_into(&self, t: f64, q: &[f64], qd: &[f64], h: &mut [f64]) {
            h[0] = qd[0];
            h[1] = q[1] + t;
        }
    }

    #[test]
    fn solves_the_mass_matrix() {
        let mut f = FirstOrder::new(Coupled { a: 3.0 });
        let mut xdot = [0.0; 4];
        f.rhs_into(1.0, &[0.0, 2.0, 5.0, 7.0], &mut xdot).unwrap();
        // h = (5, 3); [[2, 1], [1, 3]] q̈ = (5, 3) by Cramer: det 5, q̈ = ((15 − 3)/5, (6 − 5)/5).
        // A 2 × 2 elimination has a few roundings of order-1 values: 1e-15.
        assert_eq!(&xdot[..2], &[5.0, 7.0]);
        assert!((xdot[2] - 12.0 / 5.0).abs() < 1e-15);
        assert!((xdot[3] - 1.0 / 5.0).abs() < 1e-15);
    }

    #[test]
    fn singular_mass_names_the_time_and_coordinate() {
        // a = 1/2 makes det = 2a − 1 = 0: the second pivot vanishes.
        let mut f = FirstOrder::new(Coupled { a: 0.5 });
        let err = f.rhs_into(0.25, &[0.0; 4], &mut [0.0; 4]).unwrap_err();
        assert_eq!((err.t, err.step, err.coord.as_str()), (0.25, 1, "w"));
        assert!(err.to_string().contains("t = 0.25 s"));
    }

    /// Coupled with a claimed structure; counts its mass evaluations.
    #[derive(Debug)]
    struct Claimed {
        inner: Coupled,
        structure: MassStructure,
        mass_calls: std::cell::Cell<usize>,
    }
    impl Model for Claimed {
        fn name(&self) -> &str {
            "claimed"
        }
        fn n_coords(&self) -> usize {
            2
        }
        fn coord_name(&self, i: usize) -> &str {
            self.inner.coord_name(i)
        }
        fn coord_unit(&self, _: usize) -> &str {
            "m"
        }
        fn n_params(&self) -> usize {
            0
        }
        fn param_name(&self, _: usize) -> &str {
            unreachable!("Claimed has no parameters")
        }
        fn param_unit(&self, _: usize) -> &str {
            unreachable!("Claimed has no parameters")
        }
        fn param(&self, _: usize) -> f64 {
            unreachable!("Claimed has no parameters")
        }
        fn set_param(&mut self, _: usize, _: f64) {}
        fn speed_index(&self) -> Option<usize> {
            None
        }
    }
    impl SecondOrder for Claimed {
        fn mass_into(&self, t: f64, q: &[f64], m: &mut [f64]) {
            self.mass_calls.set(self.mass_calls.get() + 1);
            self.inner.mass_into(t, q, m);
            if self.structure.is_diagonal() {
                (m[1], m[2]) = (0.0, 0.0);
            }
        }
        fn forcing_into(&self, t: f64, q: &[f64], qd: &[f64], h: &mut [f64]) {
            self.inner.forcing_into(t, q, qd, h);
        }
        fn mass_structure(&self) -> MassStructure {
            self.structure
        }
    }

    fn claimed(a: f64, structure: MassStructure) -> FirstOrder<Claimed> {
        FirstOrder::new(Claimed { inner: Coupled { a }, structure, mass_calls: std::cell::Cell::new(0) })
    }

    #[test]
    fn constant_mass_is_factored_once_per_parameter_change() {
        let x = [0.0, 2.0, 5.0, 7.0];
        let mut f = claimed(3.0, MassStructure::Constant);
        let mut xdot = [0.0; 4];
        for _ in 0..3 {
            f.rhs_into(1.0, &x, &mut xdot).unwrap();
        }
        assert_eq!(f.model().mass_calls.get(), 1);
        // The same solution as the per-call LU (`solves_the_mass_matrix`): (12/5, 1/5).
        assert!((xdot[2] - 12.0 / 5.0).abs() < 1e-15 && (xdot[3] - 1.0 / 5.0).abs() < 1e-15);
        // A parameter change through model_mut: M = [[2, 1], [1, 1]], det 1, q̈ = (5 − 3, 6 − 5).
        f.model_mut().inner.a = 1.0;
        f.rhs_into(1.0, &x, &mut xdot).unwrap();
        assert_eq!(f.model().mass_calls.get(), 2);
        assert!((xdot[2] - 2.0).abs() < 1e-15 && (xdot[3] - 1.0).abs() < 1e-15, "{xdot:?}");
    }

    #[test]
    fn diagonal_mass_divides_like_the_lu() {
        // M = diag(2, a), h = (5, 3) at x = (0, 2, 5, 7), t = 1.
        for (structure, calls) in [(MassStructure::Diagonal, 2), (MassStructure::ConstantDiagonal, 1)] {
            let mut f = claimed(4.0, structure);
            let mut xdot = [0.0; 4];
            f.rhs_into(1.0, &[0.0, 2.0, 5.0, 7.0], &mut xdot).unwrap();
            f.rhs_into(1.0, &[0.0, 2.0, 5.0, 7.0], &mut xdot).unwrap();
            assert_eq!(f.model().mass_calls.get(), calls, "{structure:?}");
            // One correctly rounded division each, as the LU's back substitution does.
            assert_eq!(&xdot, &[5.0, 7.0, 5.0 / 2.0, 3.0 / 4.0]);
        }
        // A zero diagonal entry is singular on the divide path too, named as the LU names it.
        let mut f = claimed(0.0, MassStructure::Diagonal);
        let err = f.rhs_into(0.5, &[0.0; 4], &mut [0.0; 4]).unwrap_err();
        assert_eq!((err.step, err.coord.as_str(), err.pivot), (1, "w", 0.0));
    }

    #[test]
    fn lu_solves_a_permuted_system() {
        // A zero leading entry forces a row swap: [[0, 2, 1], [1, 1, 0], [3, 0, 1]] x = b with
        // x = (1, −1, 2): b = (0, 0, 5).
        let mut a = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let mut perm = [0; 3];
        lu_factor(&mut a, 3, &mut perm).unwrap();
        let mut b = [0.0, 0.0, 5.0];
        lu_solve(&a, 3, &perm, &mut b);
        for (x, want) in b.iter().zip([1.0, -1.0, 2.0]) {
            // Entries of order 1, a handful of roundings.
            assert!((x - want).abs() < 1e-14, "{b:?}");
        }
    }
}
