//! Point robot (`holonomic2d`): `x = (p_x, p_y)`, `u` = velocity, `f = x + u dt`, `G = σ_w I`.

use super::{MotionModel, Saturation};
use nalgebra::DMatrix;

/// Holonomic point robot in the plane with velocity control (SPEC §1).
#[derive(Debug, Clone, PartialEq)]
pub struct Holonomic2d {
    /// Process noise standard deviation per axis, `σ_w` (m/√s).
    pub process_noise: [f64; 2],
    /// Speed bound `‖u‖₂ ≤ u_max` (m/s).
    pub u_max: f64,
}

impl MotionModel for Holonomic2d {
    fn name(&self) -> &str {
        "holonomic2d"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        2
    }
    fn noise_dim(&self) -> usize {
        2
    }
    fn step(&self, x: &[f64], u: &[f64], dt: f64, next: &mut [f64]) {
        next[0] = x[0] + u[0] * dt;
        next[1] = x[1] + u[1] * dt;
    }
    fn jacobians(
        &self,
        _x: &[f64],
        _u: &[f64],
        dt: f64,
        a: &mut DMatrix<f64>,
        b: &mut DMatrix<f64>,
    ) {
        // A = I, B = dt I, written whole (column-major 2 × 2): the generic fill and indexed
        // writes cost as much as the rest of the rollout's step.
        a.as_mut_slice().copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
        b.as_mut_slice().copy_from_slice(&[dt, 0.0, 0.0, dt]);
    }
    fn add_curvature(
        &self,
        _x: &[f64],
        _u: &[f64],
        _dt: f64,
        _lam: &[f64],
        _hxx: &mut [f64],
        _hux: &mut [f64],
        _huu: &mut [f64],
    ) {
    }
    fn is_affine(&self) -> bool {
        true
    }
    fn noise_gain(&self, _x: &[f64], g: &mut DMatrix<f64>) {
        g.fill(0.0);
        g[(0, 0)] = self.process_noise[0];
        g[(1, 1)] = self.process_noise[1];
    }
    fn saturation(&self) -> Saturation {
        Saturation::Ball { radius: self.u_max }
    }
    fn max_planar_speed(&self) -> Option<f64> {
        Some(self.u_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::check::check_motion_jacobians;

    #[test]
    fn jacobians_match_finite_differences() {
        let m = Holonomic2d {
            process_noise: [0.02, 0.02],
            u_max: 1.0,
        };
        let err = check_motion_jacobians(&m, &[0.3, -1.2], &[0.5, -0.7], 0.1);
        assert!(err < 1e-9, "max Jacobian error {err}");
    }

    #[test]
    fn step_is_euler() {
        let m = Holonomic2d {
            process_noise: [0.0, 0.0],
            u_max: 1.0,
        };
        let mut n = [0.0; 2];
        m.step(&[1.0, 2.0], &[0.5, -1.0], 0.2, &mut n);
        assert_eq!(n, [1.1, 1.8]);
    }
}
