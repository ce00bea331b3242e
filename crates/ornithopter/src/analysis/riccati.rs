//! Algebraic Riccati equations, continuous and discrete, for LQR design.
//!
//! Written here rather than taken from a crate because the Rust control crates either
//! pull another nalgebra major version or wrap LAPACK, and the problems are tiny (four or
//! five states, one input):
//!
//! - continuous (`A'X + XA - XBR^-1B'X + Q = 0`): the matrix sign function of the
//!   Hamiltonian by Newton's iteration with determinant scaling (Roberts 1971, Byers
//!   1987), which needs no stabilising initial guess, followed by Newton-Kleinman steps
//!   (each a Lyapunov equation, solved through its Kronecker form) to polish the
//!   residual to rounding level;
//! - discrete (`A'XA - X - A'XB(R + B'XB)^-1 B'XA + Q = 0`): the structure-preserving
//!   doubling algorithm (Chu, Fan and Lin 2005), quadratically convergent.
//!
//! Both check that the solution is stabilising and return the residual so callers (and
//! tests) can see how well the equation is met.

use nalgebra::DMatrix;
use thiserror::Error;

/// Errors of the Riccati solvers.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RiccatiError {
    /// Matrix sizes do not fit together.
    #[error("Riccati equation: {0}")]
    Dimension(String),
    /// A matrix that must be inverted is singular (e.g. R not positive definite, or the
    /// pair not stabilisable).
    #[error("Riccati equation: {0} is singular")]
    Singular(&'static str),
    /// The iteration did not converge.
    #[error("Riccati iteration did not converge in {iterations} iterations (is (A, B) stabilisable and (A, Q) detectable?)")]
    NoConvergence {
        /// Iterations run.
        iterations: usize,
    },
    /// The solution does not stabilise the closed loop.
    #[error("Riccati solution is not stabilising: closed-loop eigenvalue {detail}")]
    NotStabilizing {
        /// The offending eigenvalue.
        detail: String,
    },
}

/// A Riccati solution and the optimal state feedback `u = -K x`.
#[derive(Debug, Clone, PartialEq)]
pub struct RiccatiSolution {
    /// The stabilising solution X (symmetric, positive semi-definite).
    pub x: DMatrix<f64>,
    /// The optimal gain K (inputs x states).
    pub k: DMatrix<f64>,
    /// Largest absolute entry of the equation's residual at X.
    pub residual: f64,
    /// Closed-loop eigenvalues `(re, im)` of `A - BK`.
    pub closed_loop: Vec<(f64, f64)>,
}

fn check(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(), RiccatiError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (m, m) {
        return Err(RiccatiError::Dimension(format!(
            "A {:?}, B {:?}, Q {:?}, R {:?} do not fit (A n x n, B n x m, Q n x n, R m x m)",
            a.shape(),
            b.shape(),
            q.shape(),
            r.shape()
        )));
    }
    let all = [a, b, q, r];
    if all.iter().any(|mat| mat.iter().any(|v| !v.is_finite())) {
        return Err(RiccatiError::Dimension(
            "a matrix holds NaN or infinity".into(),
        ));
    }
    Ok(())
}

fn sym(x: &DMatrix<f64>) -> DMatrix<f64> {
    (x + x.transpose()) * 0.5
}

fn inv(x: &DMatrix<f64>, what: &'static str) -> Result<DMatrix<f64>, RiccatiError> {
    x.clone()
        .try_inverse()
        .filter(|i| i.iter().all(|v| v.is_finite()))
        .ok_or(RiccatiError::Singular(what))
}

fn eigenvalues(m: &DMatrix<f64>) -> Vec<(f64, f64)> {
    m.complex_eigenvalues()
        .iter()
        .map(|l| (l.re, l.im))
        .collect()
}

/// Residual `A'X + XA - XBR^-1B'X + Q` of the continuous equation.
pub fn care_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    x: &DMatrix<f64>,
) -> DMatrix<f64> {
    let ri = r.clone().try_inverse().unwrap_or_else(|| r * f64::NAN);
    a.transpose() * x + x * a - x * b * ri * b.transpose() * x + q
}

/// Residual `A'XA - X - A'XB(R + B'XB)^-1 B'XA + Q` of the discrete equation.
pub fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    x: &DMatrix<f64>,
) -> DMatrix<f64> {
    let s = r + b.transpose() * x * b;
    let si = s.clone().try_inverse().unwrap_or_else(|| s * f64::NAN);
    a.transpose() * x * a - x - a.transpose() * x * b * si * b.transpose() * x * a + q
}

/// Solves `A'X + X A + C = 0` for X through the Kronecker form (n^2 unknowns; fine for
/// the handful of states here).
pub fn lyapunov(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let n = a.nrows();
    let id = DMatrix::<f64>::identity(n, n);
    let at = a.transpose();
    // Column-major vec: vec(A'X) = (I kron A') vec X, vec(X A) = (A' kron I) vec X.
    let big = id.kronecker(&at) + at.kronecker(&id);
    let rhs = DMatrix::from_iterator(n * n, 1, c.iter().map(|v| -v));
    let sol = big
        .lu()
        .solve(&rhs)
        .ok_or(RiccatiError::Singular("the Lyapunov operator"))?;
    Ok(sym(&DMatrix::from_iterator(n, n, sol.iter().copied())))
}

/// The stabilising solution of the continuous algebraic Riccati equation
/// `A'X + XA - XBR^-1B'X + Q = 0` and the LQR gain `K = R^-1 B'X`.
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    check(a, b, q, r)?;
    let n = a.nrows();
    let ri = inv(r, "R")?;
    let g = b * &ri * b.transpose();
    let mut h = DMatrix::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    // Matrix sign function of the Hamiltonian.
    let mut z = h;
    let max_iter = 100;
    let mut converged = false;
    for _ in 0..max_iter {
        let zi = inv(&z, "the Hamiltonian (an eigenvalue on the imaginary axis)")?;
        let det = z.determinant().abs();
        let c = if det.is_finite() && det > 0.0 {
            det.powf(-1.0 / (2 * n) as f64)
        } else {
            1.0
        };
        let next = (&z * c + zi / c) * 0.5;
        let delta = (&next - &z).abs().max();
        let scale = next.abs().max().max(1.0);
        z = next;
        if delta <= 1e-13 * scale {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(RiccatiError::NoConvergence {
            iterations: max_iter,
        });
    }
    let id = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(z.view((n, n), (n, n)) + &id));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(z.view((0, 0), (n, n)) + &id)));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-z.view((n, 0), (n, n))));
    let x = lhs
        .svd(true, true)
        .solve(&rhs, 1e-14)
        .map_err(|_| RiccatiError::Singular("the sign-function subspace"))?;
    let mut x = sym(&x);
    // Newton-Kleinman polishing: each step is exact Newton on the Riccati equation.
    for _ in 0..3 {
        let k = &ri * b.transpose() * &x;
        let ak = a - b * &k;
        let c = q + k.transpose() * r * &k;
        match lyapunov(&ak, &c) {
            Ok(next) if next.iter().all(|v| v.is_finite()) => {
                let better = care_residual(a, b, q, r, &next).abs().max()
                    <= care_residual(a, b, q, r, &x).abs().max();
                if better {
                    x = next;
                } else {
                    break;
                }
            }
            _ => break,
        }
    }
    let k = &ri * b.transpose() * &x;
    let closed_loop = eigenvalues(&(a - b * &k));
    if let Some(l) = closed_loop.iter().find(|l| l.0 >= 0.0) {
        return Err(RiccatiError::NotStabilizing {
            detail: format!("{:+.4e} {:+.4e}i has a non-negative real part", l.0, l.1),
        });
    }
    let residual = care_residual(a, b, q, r, &x).abs().max();
    Ok(RiccatiSolution {
        x,
        k,
        residual,
        closed_loop,
    })
}

/// The stabilising solution of the discrete algebraic Riccati equation
/// `A'XA - X - A'XB(R + B'XB)^-1 B'XA + Q = 0` and the gain
/// `K = (R + B'XB)^-1 B'XA`.
pub fn solve_dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    check(a, b, q, r)?;
    let n = a.nrows();
    let id = DMatrix::<f64>::identity(n, n);
    let ri = inv(r, "R")?;
    let mut ak = a.clone();
    let mut gk = b * &ri * b.transpose();
    let mut hk = q.clone();
    let max_iter = 80;
    let mut converged = false;
    for _ in 0..max_iter {
        let w = inv(&(&id + &gk * &hk), "I + G H (doubling step)")?;
        let aw = &ak * &w;
        let a_next = &aw * &ak;
        let g_next = &gk + &aw * &gk * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &w * &ak;
        let delta = (&h_next - &hk).abs().max();
        let scale = h_next.abs().max().max(1e-300);
        ak = a_next;
        gk = sym(&g_next);
        hk = sym(&h_next);
        if hk.iter().any(|v| !v.is_finite()) {
            return Err(RiccatiError::NoConvergence {
                iterations: max_iter,
            });
        }
        if delta <= 1e-14 * scale {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(RiccatiError::NoConvergence {
            iterations: max_iter,
        });
    }
    let x = hk;
    let s = r + b.transpose() * &x * b;
    let k = inv(&s, "R + B'XB")? * b.transpose() * &x * a;
    let closed_loop = eigenvalues(&(a - b * &k));
    if let Some(l) = closed_loop.iter().find(|l| l.0.hypot(l.1) >= 1.0) {
        return Err(RiccatiError::NotStabilizing {
            detail: format!(
                "{:+.4e} {:+.4e}i lies on or outside the unit circle",
                l.0, l.1
            ),
        });
    }
    let residual = dare_residual(a, b, q, r, &x).abs().max();
    Ok(RiccatiSolution {
        x,
        k,
        residual,
        closed_loop,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(r, c, v)
    }

    #[test]
    fn val_scalar_care_matches_the_closed_form() {
        // 2 a x - (b^2 / r) x^2 + q = 0  =>  x = r (a + sqrt(a^2 + b^2 q / r)) / b^2.
        for (a, b, q, r) in [
            (1.0, 1.0, 1.0, 1.0),
            (-2.0, 0.5, 3.0, 0.2),
            (0.3, 2.0, 0.1, 5.0),
        ] {
            let s = solve_care(
                &m(1, 1, &[a]),
                &m(1, 1, &[b]),
                &m(1, 1, &[q]),
                &m(1, 1, &[r]),
            )
            .unwrap();
            let want = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
            assert!(
                (s.x[(0, 0)] - want).abs() < 1e-12 * want.max(1.0),
                "{a} {b} {q} {r}"
            );
            assert!(s.residual < 1e-12);
        }
    }

    #[test]
    fn val_scalar_dare_matches_the_closed_form() {
        // b^2 x^2 + (r - a^2 r - q b^2) x - q r = 0, positive root.
        for (a, b, q, r) in [
            (1.2, 1.0, 1.0, 1.0),
            (0.5, 0.3, 2.0, 0.1),
            (-1.5, 2.0, 0.4, 3.0),
        ] {
            let s = solve_dare(
                &m(1, 1, &[a]),
                &m(1, 1, &[b]),
                &m(1, 1, &[q]),
                &m(1, 1, &[r]),
            )
            .unwrap();
            let p = r - a * a * r - q * b * b;
            let want = (-p + (p * p + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b);
            assert!(
                (s.x[(0, 0)] - want).abs() < 1e-12 * want.max(1.0),
                "{a} {b} {q} {r}"
            );
            assert!(s.residual < 1e-12);
        }
    }

    #[test]
    fn val_double_integrator_care_closed_form() {
        // A = [[0, 1], [0, 0]], B = [0; 1], Q = I, R = 1: X = [[sqrt 3, 1], [1, sqrt 3]].
        let s = solve_care(
            &m(2, 2, &[0.0, 1.0, 0.0, 0.0]),
            &m(2, 1, &[0.0, 1.0]),
            &DMatrix::identity(2, 2),
            &m(1, 1, &[1.0]),
        )
        .unwrap();
        let r3 = 3f64.sqrt();
        let want = m(2, 2, &[r3, 1.0, 1.0, r3]);
        assert!((&s.x - want).abs().max() < 1e-12);
        assert!((s.k[(0, 0)] - 1.0).abs() < 1e-12 && (s.k[(0, 1)] - r3).abs() < 1e-12);
    }

    #[test]
    fn val_residuals_vanish_on_an_unstable_coupled_system() {
        let a = m(3, 3, &[0.2, 1.0, 0.0, -0.5, 0.1, 2.0, 0.3, 0.0, -1.0]);
        let b = m(3, 1, &[0.0, 1.0, 0.5]);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 2.0, 0.5]));
        let r = m(1, 1, &[0.3]);
        let c = solve_care(&a, &b, &q, &r).unwrap();
        assert!(c.residual < 1e-10, "CARE residual {}", c.residual);
        assert!(c.closed_loop.iter().all(|l| l.0 < 0.0));
        let (ad, bd) = crate::analysis::linear::discretize(&a, &b, 0.05);
        let d = solve_dare(&ad, &bd, &q, &r).unwrap();
        assert!(d.residual < 1e-10, "DARE residual {}", d.residual);
        assert!(d.closed_loop.iter().all(|l| l.0.hypot(l.1) < 1.0));
    }

    #[test]
    fn regress_unstabilisable_pair_is_an_error_not_a_gain() {
        // An unstable mode the input cannot reach.
        let a = m(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        assert!(solve_care(&a, &b, &q, &r).is_err());
        assert!(solve_dare(&(a * 0.5 + DMatrix::identity(2, 2)), &b, &q, &r).is_err());
        assert!(matches!(
            solve_care(&m(1, 1, &[1.0]), &m(2, 1, &[1.0, 0.0]), &q, &r),
            Err(RiccatiError::Dimension(_))
        ));
    }
}
