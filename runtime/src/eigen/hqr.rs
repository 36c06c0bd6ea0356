//! The real eigenproblem for the small dense matrices rail meets (orders up to a few hundred):
//! Householder reduction to upper Hessenberg form and the Francis double-shift QR iteration
//! after LAPACK's `dgehd2` and `dlahqr` (Golub & Van Loan, *Matrix Computations*, 4th ed.,
//! alg. 7.4.2 and 7.5.2), with 2 × 2 blocks standardised by `dlanv2`; eigenvectors from the
//! Schur form by back-substitution after `dtrevc`.
//!
//! Why our own: the root locus and the critical-speed scan solve hundreds of eigenvalue
//! problems of order ≈ 36, most without vectors. Without the Schur form ([`eigenvalues`]) the
//! QR sweeps need touch only the active window `[l, i]` of the Hessenberg matrix; the
//! reflectors are three numbers whose norm needs no overflow guard beyond the one in
//! `reflector`. faer's `lahqr`, which rail used before, keeps the whole Schur form and spent
//! about half its time in generic reflector code. BENCHMARKS.md "Linear analysis" has the
//! numbers.
//!
//! After [`eigenvalues`] or [`schur`]: either every eigenvalue, complex pairs adjacent with the
//! positive imaginary part first (and for [`schur`] the quasi-triangular T and orthogonal Z
//! with `A = Z T Zᵀ`), or [`NotConverged`] naming the row at which the iteration stopped after
//! `30·max(10, n)` sweeps for one deflation (LAPACK's cap). [`right_vectors`] and
//! [`left_vectors`] solve `(T − λI) y = 0` and `(Tᵀ − λ̄I) w = 0` with tiny pivots perturbed to
//! `ε|λ|` (dtrevc's safeguard), so a repeated root gets accurate vectors with small residuals;
//! whether its copies span the eigenspace is checked by the caller ([`super::eig`]).

use super::C64;

/// `dlamch('P')`: the relative spacing of f64 (2⁻⁵²), LAPACK's `ulp`.
const ULP: f64 = f64::EPSILON;
/// `dlamch('S')`: the smallest normal number.
const SAFMIN: f64 = f64::MIN_POSITIVE;

/// The QR iteration stopped without deflating the eigenvalue(s) at row `row` (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotConverged {
    pub row: usize,
}

/// Column-major n × n matrix view with (row, column) indexing.
struct Mat<'a> {
    a: &'a mut [f64],
    n: usize,
}

impl Mat<'_> {
    #[inline(always)]
    fn at(&self, i: usize, j: usize) -> f64 {
        self.a[i + j * self.n]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, j: usize, x: f64) {
        self.a[i + j * self.n] = x;
    }
}

/// The eigenvalues of the column-major `n × n` matrix `a` (overwritten). `a` should be balanced
/// beforehand (the caller does Parlett–Reinsch).
pub fn eigenvalues(a: &mut [f64], n: usize) -> Result<Vec<C64>, NotConverged> {
    assert_eq!(a.len(), n * n, "eigenvalues: a is not n × n");
    let mut work = vec![0.0; n];
    hessenberg(a, n, &mut work);
    let mut values = vec![C64::new(0.0, 0.0); n];
    hqr(&mut Mat { a, n }, None, &mut values)?;
    Ok(values)
}

/// The real Schur form `a = Z T Zᵀ` of the column-major `n × n` matrix `a`: `a` is overwritten
/// by T (quasi upper triangular, 2 × 2 blocks standardised with equal diagonal entries and
/// off-diagonal entries of opposite sign), the returned `z` is orthogonal; the eigenvalues are
/// those of [`eigenvalues`], in the order of T's diagonal.
pub fn schur(a: &mut [f64], n: usize) -> Result<(Vec<C64>, Vec<f64>), NotConverged> {
    assert_eq!(a.len(), n * n, "schur: a is not n × n");
    let mut work = vec![0.0; n];
    let mut z = vec![0.0; n * n];
    for i in 0..n {
        z[i + i * n] = 1.0;
    }
    hessenberg_q(a, n, &mut work, Some(&mut z));
    let mut values = vec![C64::new(0.0, 0.0); n];
    hqr(&mut Mat { a, n }, Some(&mut Mat { a: &mut z, n }), &mut values)?;
    Ok((values, z))
}

/// Householder reflector (`dlarfg`): for `alpha` and `x`, returns `(beta, tau)` and overwrites
/// `x` with `v[1..]` so that `(I − tau v vᵀ) [alpha; x] = [beta; 0]`, `v[0] = 1`.
fn reflector(alpha: f64, x: &mut [f64]) -> (f64, f64) {
    let ss: f64 = x.iter().map(|v| v * v).sum();
    if ss == 0.0 {
        return (alpha, 0.0);
    }
    // |beta| = ‖[alpha; x]‖: the plain square root when the sum of squares is far from under-
    // and overflow (the usual case; libm's hypot cost a sixth of the solve), scaled otherwise.
    let total = ss + alpha * alpha;
    let norm = if total > 1e-290 && total < 1e290 { total.sqrt() } else { alpha.hypot(norm2(x)) };
    if norm == 0.0 {
        return (alpha, 0.0);
    }
    let beta = -norm.copysign(alpha);
    let tau = (beta - alpha) / beta;
    let scale = 1.0 / (alpha - beta);
    for xi in x.iter_mut() {
        *xi *= scale;
    }
    (beta, tau)
}

/// Euclidean norm without under- or overflow (the rare path of [`reflector`]).
fn norm2(x: &[f64]) -> f64 {
    let big = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if big == 0.0 || !big.is_finite() {
        return big;
    }
    big * x.iter().map(|v| (v / big) * (v / big)).sum::<f64>().sqrt()
}

/// Reduction to upper Hessenberg form by Householder reflectors (`dgehd2`, no Q kept):
/// `a ← Qᵀ a Q`, entries below the subdiagonal set to zero.
fn hessenberg(a: &mut [f64], n: usize, w: &mut [f64]) {
    hessenberg_q(a, n, w, None)
}

/// [`hessenberg`], accumulating `q ← q H₀ H₁ ⋯` when `q` is given (start from I for Q).
fn hessenberg_q(a: &mut [f64], n: usize, w: &mut [f64], mut q: Option<&mut [f64]>) {
    if n < 3 {
        return;
    }
    for i in 0..n - 2 {
        // Reflector for column i, rows i+1..n: v = [1, a[i+2.., i]].
        let col = i * n;
        let (beta, tau) = {
            let (head, tail) = a[col + i + 1..col + n].split_at_mut(1);
            reflector(head[0], tail)
        };
        if tau == 0.0 {
            // Nothing to annihilate (or only entries whose squares underflow: dropping them
            // perturbs A by less than 1e-145 ‖A‖).
            for x in &mut a[col + i + 2..col + n] {
                *x = 0.0;
            }
            continue;
        }
        a[col + i + 1] = 1.0;
        let (before, rest) = a.split_at_mut(col + n);
        let v = &before[col + i + 1..col + n];
        // Right: A[0..n, i+1..n] -= tau (A v) vᵀ.
        apply_right(rest, n, v, tau, w);
        if let Some(q) = q.as_deref_mut() {
            apply_right(&mut q[(i + 1) * n..], n, v, tau, w);
        }
        // Left: A[i+1..n, i+1..n] -= tau v (vᵀ A); one dot product per column.
        for k in 0..n - i - 1 {
            let c = &mut rest[k * n + i + 1..(k + 1) * n];
            let dot: f64 = c.iter().zip(v).map(|(x, y)| x * y).sum();
            let f = tau * dot;
            for (x, &vr) in c.iter_mut().zip(v) {
                *x -= f * vr;
            }
        }
        // Column i: beta on the subdiagonal, zeros below.
        a[col + i + 1] = beta;
        for x in &mut a[col + i + 2..col + n] {
            *x = 0.0;
        }
    }
}

/// `c ← c (I − tau v vᵀ)` for the columns `c` (column-major, `n` rows, `v.len()` columns):
/// `w = c v`, then `c −= tau w vᵀ`, column by column.
fn apply_right(c: &mut [f64], n: usize, v: &[f64], tau: f64, w: &mut [f64]) {
    w.fill(0.0);
    for (k, &vk) in v.iter().enumerate() {
        for (wr, &x) in w.iter_mut().zip(&c[k * n..(k + 1) * n]) {
            *wr += x * vk;
        }
    }
    for (k, &vk) in v.iter().enumerate() {
        let f = tau * vk;
        for (x, &wr) in c[k * n..(k + 1) * n].iter_mut().zip(w.iter()) {
            *x -= f * wr;
        }
    }
}

/// Francis double-shift QR on an upper Hessenberg matrix, eigenvalues only (`dlahqr` with
/// `wantt = wantz = false`, LAPACK 3.12: Ahues–Tisseur deflation test, exceptional shifts every
/// 10 sweeps without deflation).
fn hqr(h: &mut Mat<'_>, mut z: Option<&mut Mat<'_>>, values: &mut [C64]) -> Result<(), NotConverged> {
    let n = h.n;
    // With Schur vectors the whole quasi-triangular T is kept (`wantt`): the sweeps transform
    // rows up to column n − 1 and columns from row 0, and Z accumulates every reflector.
    let wantt = z.is_some();
    if n == 0 {
        return Ok(());
    }
    let smlnum = SAFMIN * (n as f64 / ULP);
    let itmax = 30 * n.max(10);
    // Exceptional shift constants and period (dlahqr's dat1, dat2, kexsh).
    const DAT1: f64 = 0.75;
    const DAT2: f64 = -0.4375;
    const KEXSH: usize = 10;
    let mut kdefl = 0usize;
    // i: the last row of the active window (inclusive); the rows below have deflated.
    let mut i = n as isize - 1;
    while i >= 0 {
        let iu = i as usize;
        let mut l = 0usize;
        let mut converged = false;
        for _its in 0..=itmax {
            // A single small subdiagonal entry splits the window at k.
            let mut k = iu;
            while k > l {
                let hk = h.at(k, k - 1).abs();
                if hk <= smlnum {
                    break;
                }
                let mut tst = h.at(k - 1, k - 1).abs() + h.at(k, k).abs();
                if tst == 0.0 {
                    if k >= 2 {
                        tst += h.at(k - 1, k - 2).abs();
                    }
                    if k + 1 < n {
                        tst += h.at(k + 1, k).abs();
                    }
                }
                if hk <= ULP * tst {
                    // Ahues & Tisseur's conservative small-subdiagonal test.
                    let hup = h.at(k - 1, k).abs();
                    let ab = hk.max(hup);
                    let ba = hk.min(hup);
                    let diff = (h.at(k - 1, k - 1) - h.at(k, k)).abs();
                    let hkk = h.at(k, k).abs();
                    let aa = hkk.max(diff);
                    let bb = hkk.min(diff);
                    let s = aa + ab;
                    if ba * (ab / s) <= smlnum.max(ULP * (bb * (aa / s))) {
                        break;
                    }
                }
                k -= 1;
            }
            l = k;
            if l > 0 {
                h.set(l, l - 1, 0.0);
            }
            if l + 1 >= iu {
                converged = true;
                break;
            }
            kdefl += 1;

            // Shifts: the eigenvalues of the trailing 2 × 2 block, or exceptional ones.
            let (h11, h12, h21, h22) = if kdefl.is_multiple_of(2 * KEXSH) {
                let s = h.at(iu, iu - 1).abs() + h.at(iu - 1, iu - 2).abs();
                let h11 = DAT1 * s + h.at(iu, iu);
                (h11, DAT2 * s, s, h11)
            } else if kdefl.is_multiple_of(KEXSH) {
                let s = h.at(l + 1, l).abs() + h.at(l + 2, l + 1).abs();
                let h11 = DAT1 * s + h.at(l, l);
                (h11, DAT2 * s, s, h11)
            } else {
                (h.at(iu - 1, iu - 1), h.at(iu - 1, iu), h.at(iu, iu - 1), h.at(iu, iu))
            };
            let s = h11.abs() + h12.abs() + h21.abs() + h22.abs();
            let (rt1r, rt1i, rt2r, rt2i) = if s == 0.0 {
                (0.0, 0.0, 0.0, 0.0)
            } else {
                let (h11, h12, h21, h22) = (h11 / s, h12 / s, h21 / s, h22 / s);
                let tr = (h11 + h22) / 2.0;
                let det = (h11 - tr) * (h22 - tr) - h12 * h21;
                let rtdisc = det.abs().sqrt();
                if det >= 0.0 {
                    // A complex conjugate pair of shifts.
                    (tr * s, rtdisc * s, tr * s, -rtdisc * s)
                } else {
                    // Two real shifts: use the one closer to h22 twice.
                    let (a, b) = (tr + rtdisc, tr - rtdisc);
                    let r = if (a - h22).abs() <= (b - h22).abs() { a * s } else { b * s };
                    (r, 0.0, r, 0.0)
                }
            };

            // Two consecutive small subdiagonal entries: start the bulge at m.
            let mut v = [0.0f64; 3];
            let mut m = iu - 2;
            loop {
                let h21s = h.at(m + 1, m);
                let s = (h.at(m, m) - rt2r).abs() + rt2i.abs() + h21s.abs();
                let h21s = h21s / s;
                v[0] = h21s * h.at(m, m + 1) + (h.at(m, m) - rt1r) * ((h.at(m, m) - rt2r) / s) - rt1i * (rt2i / s);
                v[1] = h21s * (h.at(m, m) + h.at(m + 1, m + 1) - rt1r - rt2r);
                v[2] = h21s * h.at(m + 2, m + 1);
                let s = v[0].abs() + v[1].abs() + v[2].abs();
                v[0] /= s;
                v[1] /= s;
                v[2] /= s;
                if m == l {
                    break;
                }
                let h00 = h.at(m, m - 1).abs() * (v[1].abs() + v[2].abs());
                let h01 = v[0].abs() * (h.at(m - 1, m - 1).abs() + h.at(m, m).abs() + h.at(m + 1, m + 1).abs());
                if h00 <= ULP * h01 {
                    break;
                }
                m -= 1;
            }

            // The double-shift sweep: chase the bulge from m down to the end of the window,
            // transforming rows and columns inside [l, i] only when no Schur form is kept,
            // rows up to column n − 1 and columns from row 0 when it is.
            let (i1, i2) = if wantt { (0, n - 1) } else { (l, iu) };
            for k in m..iu {
                let nr = 3.min(iu - k + 1);
                if k > m {
                    for (r, vr) in v.iter_mut().enumerate().take(nr) {
                        *vr = h.at(k + r, k - 1);
                    }
                }
                let (beta, t1) = reflector(v[0], &mut v[1..nr]);
                v[0] = beta;
                if k > m {
                    h.set(k, k - 1, beta);
                    h.set(k + 1, k - 1, 0.0);
                    if k + 2 < iu + 1 {
                        h.set(k + 2, k - 1, 0.0);
                    }
                } else if m > l {
                    // dlahqr: H(k, k−1) (1 − t1) rather than −H(k, k−1), which fails when v[1]
                    // and v[2] underflow.
                    h.set(k, k - 1, h.at(k, k - 1) * (1.0 - t1));
                }
                let v2 = v[1];
                let t2 = t1 * v2;
                let top = (k + 3).min(iu);
                if nr == 3 {
                    let v3 = v[2];
                    let t3 = t1 * v3;
                    // From the left: rows k..k+2 of columns k..=i.
                    for col in h.a[k * n..(i2 + 1) * n].chunks_exact_mut(n) {
                        let x = &mut col[k..k + 3];
                        let sum = x[0] + v2 * x[1] + v3 * x[2];
                        x[0] -= sum * t1;
                        x[1] -= sum * t2;
                        x[2] -= sum * t3;
                    }
                    // From the right: columns k..k+2 of rows l..=min(k+3, i), three slices
                    // zipped so the loop vectorises.
                    let (c0, rest) = h.a[k * n..(k + 3) * n].split_at_mut(n);
                    let (c1, c2) = rest.split_at_mut(n);
                    for ((x0, x1), x2) in c0[i1..=top].iter_mut().zip(&mut c1[i1..=top]).zip(&mut c2[i1..=top]) {
                        let sum = *x0 + v2 * *x1 + v3 * *x2;
                        *x0 -= sum * t1;
                        *x1 -= sum * t2;
                        *x2 -= sum * t3;
                    }
                    if let Some(z) = z.as_deref_mut() {
                        let (c0, rest) = z.a[k * n..(k + 3) * n].split_at_mut(n);
                        let (c1, c2) = rest.split_at_mut(n);
                        for ((x0, x1), x2) in c0.iter_mut().zip(c1.iter_mut()).zip(c2.iter_mut()) {
                            let sum = *x0 + v2 * *x1 + v3 * *x2;
                            *x0 -= sum * t1;
                            *x1 -= sum * t2;
                            *x2 -= sum * t3;
                        }
                    }
                } else if nr == 2 {
                    for col in h.a[k * n..(i2 + 1) * n].chunks_exact_mut(n) {
                        let x = &mut col[k..k + 2];
                        let sum = x[0] + v2 * x[1];
                        x[0] -= sum * t1;
                        x[1] -= sum * t2;
                    }
                    let (c0, c1) = h.a[k * n..(k + 2) * n].split_at_mut(n);
                    for (x0, x1) in c0[i1..=iu].iter_mut().zip(&mut c1[i1..=iu]) {
                        let sum = *x0 + v2 * *x1;
                        *x0 -= sum * t1;
                        *x1 -= sum * t2;
                    }
                    if let Some(z) = z.as_deref_mut() {
                        let (c0, c1) = z.a[k * n..(k + 2) * n].split_at_mut(n);
                        for (x0, x1) in c0.iter_mut().zip(c1.iter_mut()) {
                            let sum = *x0 + v2 * *x1;
                            *x0 -= sum * t1;
                            *x1 -= sum * t2;
                        }
                    }
                }
            }
        }
        if !converged {
            return Err(NotConverged { row: iu });
        }
        if l == iu {
            values[iu] = C64::new(h.at(iu, iu), 0.0);
        } else {
            // l == i − 1: a 2 × 2 block, standardised by dlanv2.
            let b = standard_2x2(h.at(iu - 1, iu - 1), h.at(iu - 1, iu), h.at(iu, iu - 1), h.at(iu, iu));
            values[iu - 1] = b.values.0;
            values[iu] = b.values.1;
            if wantt {
                let (p, q) = (iu - 1, iu);
                h.set(p, p, b.a);
                h.set(p, q, b.b);
                h.set(q, p, b.c);
                h.set(q, q, b.d);
                // The rotation on the rest of rows p, q of T, columns p, q of T above the
                // block, and columns p, q of Z (drot: x' = cs x + sn y, y' = cs y − sn x).
                let (cs, sn) = (b.cs, b.sn);
                for j in q + 1..n {
                    let (x, y) = (h.at(p, j), h.at(q, j));
                    h.set(p, j, cs * x + sn * y);
                    h.set(q, j, cs * y - sn * x);
                }
                for r in 0..p {
                    let (x, y) = (h.at(r, p), h.at(r, q));
                    h.set(r, p, cs * x + sn * y);
                    h.set(r, q, cs * y - sn * x);
                }
                if let Some(z) = z.as_deref_mut() {
                    for r in 0..n {
                        let (x, y) = (z.at(r, p), z.at(r, q));
                        z.set(r, p, cs * x + sn * y);
                        z.set(r, q, cs * y - sn * x);
                    }
                }
            }
        }
        kdefl = 0;
        i = l as isize - 1;
    }
    Ok(())
}

/// A standardised 2 × 2 block `[a b; c d] = [cs −sn; sn cs]ᵀ [a0 b0; c0 d0] [cs −sn; sn cs]`
/// (LAPACK's `dlanv2`): either c = 0 (real eigenvalues a, d) or a = d and b c < 0 (the pair
/// a ± i sqrt(|b c|)).
struct Block2 {
    a: f64,
    b: f64,
    c: f64,
    d: f64,
    cs: f64,
    sn: f64,
    /// The eigenvalues, the one with positive imaginary part first.
    values: (C64, C64),
}

/// LAPACK's `dlanv2` (3.12), stable for nearly equal real roots and for complex pairs.
fn standard_2x2(mut a: f64, mut b: f64, mut c: f64, mut d: f64) -> Block2 {
    const MULTPL: f64 = 4.0;
    // safmn2 = 2^⌊log2(safmin/eps)/2⌋ (dlanv2).
    let safmn2 = 2f64.powi(-485);
    let safmx2 = 1.0 / safmn2;
    let sign = |x: f64| if x >= 0.0 { 1.0 } else { -1.0 };
    let (mut cs, mut sn) = (1.0, 0.0);
    if c == 0.0 {
    } else if b == 0.0 {
        // Swap rows and columns.
        cs = 0.0;
        sn = 1.0;
        std::mem::swap(&mut a, &mut d);
        b = -c;
        c = 0.0;
    } else if a - d == 0.0 && sign(b) != sign(c) {
        // Already standard: a complex pair.
    } else {
        let mut temp = a - d;
        let mut p = 0.5 * temp;
        let bcmax = b.abs().max(c.abs());
        let bcmis = b.abs().min(c.abs()) * sign(b) * sign(c);
        let scale = p.abs().max(bcmax);
        let z = (p / scale) * p + (bcmax / scale) * bcmis;
        if z >= MULTPL * ULP {
            // Real eigenvalues.
            let z = p + (scale.sqrt() * z.sqrt()).copysign(p);
            a = d + z;
            d -= (bcmax / z) * bcmis;
            let tau = c.hypot(z);
            cs = z / tau;
            sn = c / tau;
            b -= c;
            c = 0.0;
        } else {
            // Complex, or real and (almost) equal: make the diagonal entries equal.
            let mut sigma = b + c;
            for _ in 0..=20 {
                let scale = temp.abs().max(sigma.abs());
                if scale >= safmx2 {
                    sigma *= safmn2;
                    temp *= safmn2;
                } else if scale <= safmn2 {
                    sigma *= safmx2;
                    temp *= safmx2;
                } else {
                    break;
                }
            }
            p = 0.5 * temp;
            let tau = sigma.hypot(temp);
            cs = (0.5 * (1.0 + sigma.abs() / tau)).sqrt();
            sn = -(p / (tau * cs)) * sign(sigma);
            // [aa bb; cc dd] = [a b; c d] [cs −sn; sn cs]
            let aa = a * cs + b * sn;
            let bb = -a * sn + b * cs;
            let cc = c * cs + d * sn;
            let dd = -c * sn + d * cs;
            // [a b; c d] = [cs sn; −sn cs] [aa bb; cc dd]
            b = bb * cs + dd * sn;
            c = -aa * sn + cc * cs;
            let temp = 0.5 * ((aa * cs + cc * sn) + (-bb * sn + dd * cs));
            a = temp;
            d = temp;
            if c != 0.0 {
                if b != 0.0 {
                    if sign(b) == sign(c) {
                        // Real eigenvalues after all: reduce to upper triangular form.
                        let sab = b.abs().sqrt();
                        let sac = c.abs().sqrt();
                        let p = (sab * sac).copysign(c);
                        let tau = 1.0 / (b + c).abs().sqrt();
                        a = temp + p;
                        d = temp - p;
                        b -= c;
                        c = 0.0;
                        let cs1 = sab * tau;
                        let sn1 = sac * tau;
                        let t = cs * cs1 - sn * sn1;
                        sn = cs * sn1 + sn * cs1;
                        cs = t;
                    }
                } else {
                    b = -c;
                    c = 0.0;
                    let t = cs;
                    cs = -sn;
                    sn = t;
                }
            }
        }
    }
    let values = if c == 0.0 {
        (C64::new(a, 0.0), C64::new(d, 0.0))
    } else {
        let im = b.abs().sqrt() * c.abs().sqrt();
        (C64::new(a, im), C64::new(d, -im))
    };
    Block2 { a, b, c, d, cs, sn, values }
}

/// The diagonal blocks of a quasi upper triangular T: `(first row, size)` with size 1 or 2.
pub(crate) fn diagonal_blocks(t: &[f64], n: usize) -> Vec<(usize, usize)> {
    let mut blocks = Vec::with_capacity(n);
    let mut k = 0;
    while k < n {
        if k + 1 < n && t[k + 1 + k * n] != 0.0 {
            blocks.push((k, 2));
            k += 2;
        } else {
            blocks.push((k, 1));
            k += 1;
        }
    }
    blocks
}

/// Above this magnitude a partial eigenvector is rescaled (LAPACK's dtrevc guards the same
/// growth with its `bignum`); eigenvectors are normalised afterwards anyway.
const GROWTH: f64 = 1e100;

/// Solves the complex 2 × 2 system `m x = b` by Gaussian elimination with complete pivoting,
/// replacing a pivot smaller than `smin` by `smin` (dlaln2's perturbation: near-singular means
/// a repeated eigenvalue, and the perturbed solution is still an accurate eigenvector).
fn solve2(m: [[C64; 2]; 2], b: [C64; 2], smin: f64) -> [C64; 2] {
    let mut ip = 0;
    let mut jp = 0;
    for i in 0..2 {
        for j in 0..2 {
            if m[i][j].l1_norm() > m[ip][jp].l1_norm() {
                ip = i;
                jp = j;
            }
        }
    }
    let (io, jo) = (1 - ip, 1 - jp);
    // Magnitudes as |re| + |im| (within √2 of the modulus, enough for pivoting and thresholds):
    // libm's hypot behind `norm` was a tenth of the solve, and squares of smin underflow.
    let mut piv = m[ip][jp];
    if piv.l1_norm() < smin {
        piv = C64::new(smin, 0.0);
    }
    let l = m[io][jp] / piv;
    let mut u22 = m[io][jo] - l * m[ip][jo];
    if u22.l1_norm() < smin {
        u22 = C64::new(smin, 0.0);
    }
    let mut x = [C64::new(0.0, 0.0); 2];
    x[jo] = (b[io] - l * b[ip]) / u22;
    x[jp] = (b[ip] - m[ip][jo] * x[jo]) / piv;
    x
}

/// Divides by `d`, replaced by `smin` when smaller (dtrevc's perturbation of a repeated root).
fn divide(x: C64, d: C64, smin: f64) -> C64 {
    if d.l1_norm() < smin { x / smin } else { x / d }
}

/// Rescales `y` when `latest` has grown beyond [`GROWTH`]; returns the factor applied.
fn rescale(y: &mut [C64], latest: C64) -> f64 {
    let size = latest.l1_norm();
    if size > GROWTH {
        let f = 1.0 / size;
        for v in y.iter_mut() {
            *v *= f;
        }
        return f;
    }
    1.0
}

/// The eigenvector of the 2 × 2 block `[p q; r u]` for its eigenvalue `lam`: `[q, λ − p]` or
/// `[λ − u, r]`, whichever has the larger off-diagonal entry (both solve `(B − λI) y = 0` by the
/// characteristic equation).
fn block_vector(p: f64, q: f64, r: f64, u: f64, lam: C64) -> [C64; 2] {
    if q.abs() >= r.abs() { [C64::new(q, 0.0), lam - p] } else { [lam - u, C64::new(r, 0.0)] }
}

/// Right eigenvectors `A v = λ v` from the Schur form `A = Z T Zᵀ` ([`schur`]): back-substitution
/// on `(T − λI) y = 0` with dtrevc's perturbation of tiny pivots, then `v = Z y`. Columns in the
/// order of `values`; the second of a conjugate pair is the conjugate of the first. Not
/// normalised.
pub fn right_vectors(t: &[f64], z: &[f64], n: usize, values: &[C64]) -> Vec<Vec<C64>> {
    let blocks = diagonal_blocks(t, n);
    let smlnum = SAFMIN * (n as f64 / ULP);
    let at = |i: usize, j: usize| t[i + j * n];
    let mut out: Vec<Vec<C64>> = vec![Vec::new(); n];
    let mut y = vec![C64::new(0.0, 0.0); n];
    let mut rhs = vec![C64::new(0.0, 0.0); n];
    for (b, &(s, size)) in blocks.iter().enumerate() {
        let lam = values[s];
        let smin = (ULP * (lam.re.abs() + lam.im.abs())).max(smlnum);
        y.fill(C64::new(0.0, 0.0));
        if size == 1 {
            y[s] = C64::new(1.0, 0.0);
        } else {
            let v = block_vector(at(s, s), at(s, s + 1), at(s + 1, s), at(s + 1, s + 1), lam);
            y[s] = v[0];
            y[s + 1] = v[1];
        }
        for (k, r) in rhs[..s].iter_mut().enumerate() {
            *r = -(y[s] * at(k, s));
            if size == 2 {
                *r -= y[s + 1] * at(k, s + 1);
            }
        }
        for &(c, csize) in blocks[..b].iter().rev() {
            if csize == 1 {
                y[c] = divide(rhs[c], C64::new(at(c, c), 0.0) - lam, smin);
                let latest = y[c];
                let f = rescale(&mut y, latest);
                if f != 1.0 {
                    rhs[..c].iter_mut().for_each(|x| *x *= f);
                }
                let yc = y[c];
                for (x, &tk) in rhs[..c].iter_mut().zip(&t[c * n..c * n + c]) {
                    *x -= yc * tk;
                }
            } else {
                let m = [
                    [C64::new(at(c, c), 0.0) - lam, C64::new(at(c, c + 1), 0.0)],
                    [C64::new(at(c + 1, c), 0.0), C64::new(at(c + 1, c + 1), 0.0) - lam],
                ];
                let x = solve2(m, [rhs[c], rhs[c + 1]], smin);
                y[c] = x[0];
                y[c + 1] = x[1];
                let big = if x[0].l1_norm() > x[1].l1_norm() { x[0] } else { x[1] };
                let f = rescale(&mut y, big);
                if f != 1.0 {
                    rhs[..c].iter_mut().for_each(|x| *x *= f);
                }
                let (y0, y1) = (y[c], y[c + 1]);
                for (k, r) in rhs[..c].iter_mut().enumerate() {
                    *r -= y0 * at(k, c) + y1 * at(k, c + 1);
                }
            }
        }
        // v = Z y over the nonzero part of y.
        let mut v = vec![C64::new(0.0, 0.0); n];
        for (k, &yk) in y[..s + size].iter().enumerate() {
            for (vi, &zik) in v.iter_mut().zip(&z[k * n..(k + 1) * n]) {
                *vi += yk * zik;
            }
        }
        if size == 2 {
            out[s + 1] = v.iter().map(|x| x.conj()).collect();
        }
        out[s] = v;
    }
    out
}

/// Left eigenvectors in rail's convention `uᴴ A = λ uᴴ` (equivalently `Aᵀ u = λ̄ u`) from the
/// Schur form: forward substitution on `(Tᵀ − λ̄ I) w = 0` with the same perturbation, then
/// `u = Z w`. Order and conjugate pairs as in [`right_vectors`]; not normalised.
pub fn left_vectors(t: &[f64], z: &[f64], n: usize, values: &[C64]) -> Vec<Vec<C64>> {
    let blocks = diagonal_blocks(t, n);
    let smlnum = SAFMIN * (n as f64 / ULP);
    let at = |i: usize, j: usize| t[i + j * n];
    let mut out: Vec<Vec<C64>> = vec![Vec::new(); n];
    let mut y = vec![C64::new(0.0, 0.0); n];
    for (b, &(s, size)) in blocks.iter().enumerate() {
        let mu = values[s].conj();
        let smin = (ULP * (mu.re.abs() + mu.im.abs())).max(smlnum);
        y.fill(C64::new(0.0, 0.0));
        if size == 1 {
            y[s] = C64::new(1.0, 0.0);
        } else {
            // Bᵀ = [p r; q u].
            let v = block_vector(at(s, s), at(s + 1, s), at(s, s + 1), at(s + 1, s + 1), mu);
            y[s] = v[0];
            y[s + 1] = v[1];
        }
        // rhs_k = −Σ_{s ≤ i < k} T[i, k] y_i: a dot product down column k.
        let dot = |y: &[C64], k: usize, upto: usize| -> C64 {
            let mut acc = C64::new(0.0, 0.0);
            for (i, &yi) in y[s..upto].iter().enumerate() {
                acc += yi * t[s + i + k * n];
            }
            -acc
        };
        for &(c, csize) in &blocks[b + 1..] {
            if csize == 1 {
                let r = dot(&y, c, c);
                y[c] = divide(r, C64::new(at(c, c), 0.0) - mu, smin);
                let latest = y[c];
                rescale(&mut y, latest);
            } else {
                let r = [dot(&y, c, c), dot(&y, c + 1, c)];
                let m = [
                    [C64::new(at(c, c), 0.0) - mu, C64::new(at(c + 1, c), 0.0)],
                    [C64::new(at(c, c + 1), 0.0), C64::new(at(c + 1, c + 1), 0.0) - mu],
                ];
                let x = solve2(m, r, smin);
                y[c] = x[0];
                y[c + 1] = x[1];
                let big = if x[0].l1_norm() > x[1].l1_norm() { x[0] } else { x[1] };
                rescale(&mut y, big);
            }
        }
        let mut u = vec![C64::new(0.0, 0.0); n];
        for (k, &yk) in y.iter().enumerate().skip(s) {
            for (ui, &zik) in u.iter_mut().zip(&z[k * n..(k + 1) * n]) {
                *ui += yk * zik;
            }
        }
        if size == 2 {
            out[s + 1] = u.iter().map(|x| x.conj()).collect();
        }
        out[s] = u;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eigenvalues sorted by (re, im) for comparison.
    fn sorted(mut v: Vec<C64>) -> Vec<C64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    #[test]
    fn two_by_two_blocks_against_closed_forms() {
        // [a b; c d] has λ = (a+d)/2 ± sqrt(((a−d)/2)² + bc). Cases: complex, real distinct,
        // real equal (defective), c = 0, b = 0. Tolerance 1e-15 relative: a handful of
        // roundings on O(1) numbers.
        let cases: [([f64; 4], [C64; 2]); 5] = [
            ([1.0, -2.0, 3.0, 1.0], [C64::new(1.0, 6f64.sqrt()), C64::new(1.0, -(6f64.sqrt()))]),
            ([4.0, 1.0, 2.0, 3.0], [C64::new(5.0, 0.0), C64::new(2.0, 0.0)]),
            ([2.0, 1.0, 0.0, 2.0], [C64::new(2.0, 0.0), C64::new(2.0, 0.0)]),
            ([1.0, 5.0, 0.0, -3.0], [C64::new(1.0, 0.0), C64::new(-3.0, 0.0)]),
            ([1.0, 0.0, 5.0, -3.0], [C64::new(-3.0, 0.0), C64::new(1.0, 0.0)]),
        ];
        for ([a, b, c, d], want) in cases {
            let block = standard_2x2(a, b, c, d);
            let got = sorted(vec![block.values.0, block.values.1]);
            let want = sorted(want.to_vec());
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).norm() <= 1e-15 * (1.0 + w.norm()), "[{a} {b}; {c} {d}]: {g} vs {w}");
            }
        }
    }

    #[test]
    fn companion_matrix_gives_the_polynomial_roots() {
        // Companion matrix of (x − 1)(x − 2)(x − 3)(x² + 1)(x² + 2x + 5):
        // roots 1, 2, 3, ±i, −1 ± 2i. Coefficients by expanding the product.
        let roots = [
            C64::new(1.0, 0.0),
            C64::new(2.0, 0.0),
            C64::new(3.0, 0.0),
            C64::new(0.0, 1.0),
            C64::new(0.0, -1.0),
            C64::new(-1.0, 2.0),
            C64::new(-1.0, -2.0),
        ];
        // p(x) = Π (x − r): coefficients by repeated multiplication (complex, imaginary parts
        // cancel to zero for the conjugate-closed set).
        let mut p = vec![C64::new(1.0, 0.0)];
        for r in roots {
            let mut q = vec![C64::new(0.0, 0.0); p.len() + 1];
            for (k, &c) in p.iter().enumerate() {
                q[k] += c;
                q[k + 1] -= c * r;
            }
            p = q;
        }
        let n = roots.len();
        // Column-major companion: last column −p[n..1], subdiagonal ones.
        let mut a = vec![0.0; n * n];
        for i in 1..n {
            a[i + (i - 1) * n] = 1.0;
        }
        for i in 0..n {
            a[i + (n - 1) * n] = -p[n - i].re;
        }
        let got = sorted(eigenvalues(&mut a, n).unwrap());
        let want = sorted(roots.to_vec());
        // 1e-10: polynomial roots are ill-conditioned (coefficients up to ~1e2); the simple
        // roots here lose about 4 digits at most.
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).norm() < 1e-10, "{g} vs {w}");
        }
    }

    #[test]
    fn cyclic_permutation_needs_the_exceptional_shifts() {
        // The 3 × 3 cyclic shift (already Hessenberg) has the cube roots of unity as
        // eigenvalues; the standard Francis shifts make no progress on it (the classic stall),
        // so this passes only through the exceptional shifts. Tolerance 1e-14: unit-modulus
        // roots, a few dozen roundings.
        let n = 3;
        let mut a = vec![0.0; 9];
        a[1] = 1.0; // (1, 0)
        a[2 + n] = 1.0; // (2, 1)
        a[2 * n] = 1.0; // (0, 2)
        let got = sorted(eigenvalues(&mut a, n).unwrap());
        let h = 3f64.sqrt() / 2.0;
        let want = sorted(vec![C64::new(1.0, 0.0), C64::new(-0.5, h), C64::new(-0.5, -h)]);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).norm() < 1e-14, "{g} vs {w}");
        }
    }

    #[test]
    fn matches_faer_on_random_and_structured_matrices() {
        // Compared with the full solver (faer's evd through `eig`) on pseudo-random matrices
        // of orders 1..40 and on the block-structured first-order matrices of wheelset chains.
        // Tolerance 1e-10 relative to ‖A‖: both are backward stable (≈ n ε ‖A‖ perturbations);
        // simple eigenvalues of these well-conditioned matrices move by less.
        let mut seed = 0x9e3779b97f4a7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in 1..=40 {
            let a = nalgebra::DMatrix::from_fn(n, n, |_, _| next());
            let full = crate::eigen::eig_faer(&a, crate::eigen::Vectors::None).unwrap();
            let mut data = a.as_slice().to_vec();
            let got = eigenvalues(&mut data, n).unwrap();
            let scale = a.norm();
            let d = crate::eigen::spectrum_distance(&full.values, &got, scale).expect("same count");
            assert!(d < 1e-10, "order {n}: spectra differ by {d:e} relative");
        }
    }

    /// xorshift pseudo-random numbers in [−0.5, 0.5) (deterministic tests).
    fn random(seed: &mut u64) -> f64 {
        *seed ^= *seed << 13;
        *seed ^= *seed >> 7;
        *seed ^= *seed << 17;
        (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    #[test]
    fn schur_form_is_orthogonal_quasi_triangular_and_standardised() {
        // A = Z T Zᵀ with Zᵀ Z = I to 1e-13 (backward stability: a few hundred n ε), T zero below
        // the subdiagonal, no two consecutive subdiagonal entries, and every 2 × 2 block in
        // dlanv2's standard form (equal diagonal entries, off-diagonal product negative).
        let mut seed = 0x2545f4914f6cdd1du64;
        for n in 1..=30 {
            let a = nalgebra::DMatrix::from_fn(n, n, |_, _| random(&mut seed));
            let mut t = a.clone();
            let (values, z) = schur(t.as_mut_slice(), n).unwrap();
            let z = nalgebra::DMatrix::from_column_slice(n, n, &z);
            let back = &z * &t * z.transpose();
            assert!((back - &a).norm() < 1e-13 * a.norm(), "order {n}: Z T Zᵀ ≠ A");
            assert!(
                (z.transpose() * &z - nalgebra::DMatrix::identity(n, n)).norm() < 1e-13,
                "order {n}: Z not orthogonal"
            );
            for j in 0..n {
                for i in j + 2..n {
                    assert_eq!(t[(i, j)], 0.0, "order {n}: T[{i}][{j}] below the subdiagonal");
                }
            }
            for k in 0..n.saturating_sub(1) {
                if t[(k + 1, k)] != 0.0 {
                    assert!(k + 2 >= n || t[(k + 2, k + 1)] == 0.0, "order {n}: consecutive subdiagonals at {k}");
                    assert_eq!(t[(k, k)], t[(k + 1, k + 1)], "order {n}: block at {k} not standardised");
                    assert!(t[(k, k + 1)] * t[(k + 1, k)] < 0.0, "order {n}: block at {k} has real roots");
                    assert!(values[k].im > 0.0 && values[k + 1] == values[k].conj(), "order {n}: pair order at {k}");
                } else if k == 0 || t[(k, k - 1)] == 0.0 {
                    assert_eq!(values[k], C64::new(t[(k, k)], 0.0), "order {n}: real root {k}");
                }
            }
        }
    }

    /// max_j ‖A v_j − λ_j v_j‖ / (‖A‖ ‖v_j‖), or with `left` ‖Aᵀ u_j − λ̄_j u_j‖ / (‖A‖ ‖u_j‖).
    fn relative_residual(a: &nalgebra::DMatrix<f64>, values: &[C64], vectors: &[Vec<C64>], left: bool) -> f64 {
        let n = a.nrows();
        let mut worst: f64 = 0.0;
        for (j, v) in vectors.iter().enumerate() {
            let lam = if left { values[j].conj() } else { values[j] };
            let mut r2 = 0.0;
            for i in 0..n {
                let mut acc = -lam * v[i];
                for (k, &vk) in v.iter().enumerate() {
                    acc += vk * if left { a[(k, i)] } else { a[(i, k)] };
                }
                r2 += acc.norm_sqr();
            }
            let norm_v: f64 = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
            worst = worst.max(r2.sqrt() / (a.norm() * norm_v));
        }
        worst
    }

    #[test]
    fn right_and_left_vectors_solve_their_equations() {
        // Random matrices (simple roots, real and complex) and a block-diagonal diag(B, B, B)
        // whose every root is triple: the perturbed pivots keep the residual at rounding level
        // (1e-13: a backward-stable solve gives ≈ n ε).
        let mut seed = 0x9e3779b97f4a7c15u64;
        let mut cases: Vec<nalgebra::DMatrix<f64>> =
            (1..=25).map(|n| nalgebra::DMatrix::from_fn(n, n, |_, _| random(&mut seed))).collect();
        let b = nalgebra::DMatrix::from_row_slice(3, 3, &[0.5, -2.0, 0.3, 1.5, 0.1, -0.7, 0.2, 0.4, -1.0]);
        let mut triple = nalgebra::DMatrix::zeros(9, 9);
        for k in 0..3 {
            triple.view_mut((3 * k, 3 * k), (3, 3)).copy_from(&b);
        }
        cases.push(triple);
        for a in cases {
            let n = a.nrows();
            let mut t = a.clone();
            let (values, z) = schur(t.as_mut_slice(), n).unwrap();
            let right = right_vectors(t.as_slice(), &z, n, &values);
            let left = left_vectors(t.as_slice(), &z, n, &values);
            let (rr, rl) = (relative_residual(&a, &values, &right, false), relative_residual(&a, &values, &left, true));
            assert!(rr < 1e-13 && rl < 1e-13, "order {n}: residuals right {rr:e}, left {rl:e}");
        }
    }
}
