//! Finite-difference conformance checks for models and sensors.
//!
//! Any [`MotionModel`] or [`Sensor`] — shipped or user-defined — can be held against central
//! differences with these functions; each returns the largest absolute entry-wise error,
//! scaled by `max(1, |entry|)`.

use super::{MotionModel, Sensor};
use nalgebra::DMatrix;

const H: f64 = 1e-6;

fn rel_err(analytic: f64, numeric: f64) -> f64 {
    (analytic - numeric).abs() / analytic.abs().max(1.0)
}

/// Largest error of `A = ∂f/∂x` and `B = ∂f/∂u` against central differences at `(x, u)`.
/// Angle components of `f` are compared through [`MotionModel::difference`].
pub fn check_motion_jacobians<M: MotionModel + ?Sized>(
    m: &M,
    x: &[f64],
    u: &[f64],
    dt: f64,
) -> f64 {
    let (nx, nu) = (m.state_dim(), m.control_dim());
    let mut a = DMatrix::zeros(nx, nx);
    let mut b = DMatrix::zeros(nx, nu);
    m.jacobians(x, u, dt, &mut a, &mut b);
    let mut fp = vec![0.0; nx];
    let mut fm = vec![0.0; nx];
    let mut diff = vec![0.0; nx];
    let mut worst: f64 = 0.0;
    for k in 0..nx {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[k] += H;
        xm[k] -= H;
        m.step(&xp, u, dt, &mut fp);
        m.step(&xm, u, dt, &mut fm);
        m.difference(&fp, &fm, &mut diff);
        for i in 0..nx {
            worst = worst.max(rel_err(a[(i, k)], diff[i] / (2.0 * H)));
        }
    }
    for k in 0..nu {
        let (mut up, mut um) = (u.to_vec(), u.to_vec());
        up[k] += H;
        um[k] -= H;
        m.step(x, &up, dt, &mut fp);
        m.step(x, &um, dt, &mut fm);
        m.difference(&fp, &fm, &mut diff);
        for i in 0..nx {
            worst = worst.max(rel_err(b[(i, k)], diff[i] / (2.0 * H)));
        }
    }
    worst
}

/// Largest error of [`MotionModel::add_curvature`] (`Σ_i λ_i ∇²f_i`) against central
/// differences of the Jacobians contracted with `lam`, at `(x, u)`.
pub fn check_motion_curvature<M: MotionModel + ?Sized>(
    m: &M,
    x: &[f64],
    u: &[f64],
    dt: f64,
    lam: &[f64],
) -> f64 {
    let (nx, nu) = (m.state_dim(), m.control_dim());
    let (mut hxx, mut hux, mut huu) = (vec![0.0; nx * nx], vec![0.0; nu * nx], vec![0.0; nu * nu]);
    m.add_curvature(x, u, dt, lam, &mut hxx, &mut hux, &mut huu);
    let (mut ap, mut bp) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
    let (mut am, mut bm) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
    let mut worst: f64 = 0.0;
    for k in 0..nx + nu {
        let (mut xp, mut xm, mut up, mut um) = (x.to_vec(), x.to_vec(), u.to_vec(), u.to_vec());
        if k < nx {
            xp[k] += H;
            xm[k] -= H;
        } else {
            up[k - nx] += H;
            um[k - nx] -= H;
        }
        m.jacobians(&xp, &up, dt, &mut ap, &mut bp);
        m.jacobians(&xm, &um, dt, &mut am, &mut bm);
        let da = |j: usize| {
            (0..nx)
                .map(|i| lam[i] * (ap[(i, j)] - am[(i, j)]))
                .sum::<f64>()
                / (2.0 * H)
        };
        let db = |j: usize| {
            (0..nx)
                .map(|i| lam[i] * (bp[(i, j)] - bm[(i, j)]))
                .sum::<f64>()
                / (2.0 * H)
        };
        if k < nx {
            for j in 0..nx {
                worst = worst.max(rel_err(hxx[j * nx + k], da(j)));
            }
            for j in 0..nu {
                worst = worst.max(rel_err(hux[j * nx + k], db(j)));
            }
        } else {
            for j in 0..nu {
                worst = worst.max(rel_err(huu[j * nu + k - nx], db(j)));
            }
        }
    }
    worst
}

/// Largest error of `H = ∂h/∂x` against central differences at `x` (residuals wrapped).
pub fn check_sensor_jacobian<S: Sensor + ?Sized>(s: &S, x: &[f64]) -> f64 {
    let (nz, nx) = (s.dim_z(), x.len());
    let mut h = DMatrix::zeros(nz, nx);
    s.jacobian(x, &mut h);
    let (mut zp, mut zm, mut r) = (vec![0.0; nz], vec![0.0; nz], vec![0.0; nz]);
    let mut worst: f64 = 0.0;
    for k in 0..nx {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[k] += H;
        xm[k] -= H;
        s.observe(&xp, &mut zp);
        s.observe(&xm, &mut zm);
        s.residual(&zp, &zm, &mut r);
        for i in 0..nz {
            worst = worst.max(rel_err(h[(i, k)], r[i] / (2.0 * H)));
        }
    }
    worst
}

/// Largest error of the information-cost gradient against central differences.
pub fn check_info_gradient<S: Sensor + ?Sized>(s: &S, x: &[f64], m: &DMatrix<f64>) -> f64 {
    let mut g = vec![0.0; x.len()];
    s.info_cost(x, m, Some(&mut g));
    let mut worst: f64 = 0.0;
    for k in 0..x.len() {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[k] += H;
        xm[k] -= H;
        let num = (s.info_cost(&xp, m, None) - s.info_cost(&xm, m, None)) / (2.0 * H);
        worst = worst.max(rel_err(g[k], num));
    }
    worst
}

/// Largest error of [`Sensor::info_hessian`] against central differences of the exact
/// gradient ([`Sensor::info_cost`]), each entry scaled by `max(1, |entry|)`.
pub fn check_info_hessian<S: Sensor + ?Sized>(s: &S, x: &[f64], m: &DMatrix<f64>) -> f64 {
    let n = x.len();
    let mut hess = vec![0.0; n * n];
    s.info_hessian(x, m, &mut hess);
    let mut worst: f64 = 0.0;
    let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
    for k in 0..n {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[k] += H;
        xm[k] -= H;
        gp.iter_mut().for_each(|v| *v = 0.0);
        gm.iter_mut().for_each(|v| *v = 0.0);
        s.info_cost(&xp, m, Some(&mut gp));
        s.info_cost(&xm, m, Some(&mut gm));
        for r in 0..n {
            worst = worst.max(rel_err(hess[r * n + k], (gp[r] - gm[r]) / (2.0 * H)));
        }
    }
    worst
}
