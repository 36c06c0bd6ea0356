//! Shift of roots (seed stability-of-locomotives-and-cars): the substitution `x = e^{αt} y`
//! maps `ẋ = A x` to `ẏ = (A − αE) y` and `M q̈ + B q̇ + C q = 0` to
//! `M q̈ + (B + 2αM) q̇ + (C + αB + α²M) q = 0`; every root moves to `λ − α`.
//!
//! After [`shifted`] (or through [`Shifted`], which wraps any [`Linear`] model so that every
//! analysis runs on the shifted system): the second-order matrices of the shifted system, and
//! their parameter derivatives `∂B' = ∂B + 2α∂M`, `∂C' = ∂C + α∂B + α²∂M`. Choosing
//! `α > h_max` makes the shifted system asymptotically stable (the seed's use on analogue
//! computers); asking for `h_max < −α` is asking for a reserve of stability α.

use nalgebra::DMatrix;

use crate::model::{Linear, LinearMatrices, Model};

/// `(M, B + 2αM, C + αB + α²M)`: the second-order form of `A − αE`.
pub fn shifted(lin: &LinearMatrices, alpha: f64) -> LinearMatrices {
    LinearMatrices {
        m: lin.m.clone(),
        b: &lin.b + &lin.m * (2.0 * alpha),
        c: &lin.c + &lin.b * alpha + &lin.m * (alpha * alpha),
    }
}

/// `A − αE` of a first-order matrix.
pub fn shifted_state(a: &DMatrix<f64>, alpha: f64) -> DMatrix<f64> {
    a - DMatrix::identity(a.nrows(), a.ncols()) * alpha
}

/// A model seen through the shift of roots by α: the same coordinates and parameters, the
/// linear matrices of the shifted system.
#[derive(Debug)]
pub struct Shifted<'a, T: ?Sized> {
    pub model: &'a mut T,
    pub alpha: f64,
}

impl<'a, T: Linear + ?Sized> Shifted<'a, T> {
    pub fn new(model: &'a mut T, alpha: f64) -> Self {
        Shifted { model, alpha }
    }
}

impl<T: Linear + ?Sized> Model for Shifted<'_, T> {
    fn name(&self) -> &str {
        self.model.name()
    }
    fn n_coords(&self) -> usize {
        self.model.n_coords()
    }
    fn coord_name(&self, i: usize) -> &str {
        self.model.coord_name(i)
    }
    fn coord_unit(&self, i: usize) -> &str {
        self.model.coord_unit(i)
    }
    fn n_params(&self) -> usize {
        self.model.n_params()
    }
    fn param_name(&self, i: usize) -> &str {
        self.model.param_name(i)
    }
    fn param_unit(&self, i: usize) -> &str {
        self.model.param_unit(i)
    }
    fn param(&self, i: usize) -> f64 {
        self.model.param(i)
    }
    fn set_param(&mut self, i: usize, value: f64) {
        self.model.set_param(i, value)
    }
    fn speed_index(&self) -> Option<usize> {
        self.model.speed_index()
    }
}

/// `b ← b + 2α m`, `c ← c + α b + α² m` (with the unshifted b), element-wise.
fn shift_in_place(alpha: f64, m: &[f64], b: &mut [f64], c: &mut [f64]) {
    for ((mi, bi), ci) in m.iter().zip(b.iter_mut()).zip(c.iter_mut()) {
        *ci += alpha * *bi + alpha * alpha * mi;
        *bi += 2.0 * alpha * mi;
    }
}

impl<T: Linear + ?Sized> Linear for Shifted<'_, T> {
    fn linear_into(&self, m: &mut [f64], b: &mut [f64], c: &mut [f64]) {
        self.model.linear_into(m, b, c);
        shift_in_place(self.alpha, m, b, c);
    }

    fn linear_param_derivative_into(&self, p: usize, dm: &mut [f64], db: &mut [f64], dc: &mut [f64]) {
        self.model.linear_param_derivative_into(p, dm, db, dc);
        shift_in_place(self.alpha, dm, db, dc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eigen::{Vectors, eig, eig_linear, first_order, spectral_radius, spectrum_distance};
    use crate::model::LinearExt;
    use crate::reference::HandModel;

    #[test]
    fn shift_moves_every_root_by_exactly_alpha() {
        // Eigenvalues of A − αE are λ − α (seed 1). Both forms — the shifted first-order
        // matrix and the shifted second-order matrices — must reproduce that. Tolerance:
        // the spectra are computed independently, each to ~n ε ‖A‖ (‖A‖ ≈ 1e4 here), so
        // agreement to 1e-10 of the spectral radius.
        let mut chain = HandModel::wheelset_chain(4, false).with("V", 120.0);
        let lin = chain.linear();
        let base = eig_linear(&lin, Vectors::None).unwrap().values;
        let scale = spectral_radius(&base);
        for alpha in [0.5, 3.0, -2.0] {
            let expected: Vec<_> = base.iter().map(|l| l - alpha).collect();
            let second = eig_linear(&shifted(&lin, alpha), Vectors::None).unwrap().values;
            let state = eig(&shifted_state(&first_order(&lin).unwrap(), alpha), Vectors::None).unwrap().values;
            let through_model = eig_linear(&Shifted::new(&mut chain, alpha).linear(), Vectors::None).unwrap().values;
            for (what, found) in [("second-order", &second), ("state", &state), ("Shifted", &through_model)] {
                let d = spectrum_distance(&expected, found, scale).unwrap();
                assert!(d < 1e-10, "{what}, α = {alpha}: {d:e}");
            }
        }
    }

    #[test]
    fn shifted_derivatives_follow_the_product_rule() {
        // ∂B'/∂m = ∂B/∂m + 2α ∂M/∂m, ∂C'/∂m = ∂C/∂m + α ∂B/∂m + α² ∂M/∂m; for the wheelset
        // ∂M/∂m = e₀e₀ᵀ and ∂B/∂m = ∂C/∂m = 0, so ∂B'/∂m = 2α e₀e₀ᵀ, ∂C'/∂m = α² e₀e₀ᵀ.
        let mut w = HandModel::suspended_wheelset();
        let alpha = 1.5;
        let s = Shifted::new(&mut w, alpha);
        let d = s.linear_param_derivative(0);
        assert_eq!(d.b[(0, 0)], 2.0 * alpha);
        assert_eq!(d.c[(0, 0)], alpha * alpha);
        assert_eq!(d.b[(1, 1)] + d.c[(1, 1)] + d.c[(0, 1)], 0.0);
    }
}
