//! Mecanum base (KUKA youBot): `x = (p_x, p_y, θ)`, `u = (ω_FL, ω_FR, ω_RL, ω_RR)` wheel speeds.
//!
//! Body twist (SPEC §1, after Zakharov 2011 / the youBot base driver):
//!
//! ```text
//! v_b = (r/4)·[[ 1, 1, 1, 1],
//!              [−1, 1, 1,−1],
//!              [−k, k,−k, k]]·u,      k = 1/(l_x + l_y)
//! f(x, u) = x + [Rot(θ)·(v_bx, v_by); v_bω]·dt
//! ```
//!
//! Sign convention: a positive wheel speed drives that wheel's contact point forward (+x of
//! the body). With all four wheels positive the base drives forward; `(−,+,+,−)` strafes left
//! (+y); `(−,+,−,+)` turns counter-clockwise. Real drivers flip individual wheels; map them to
//! this convention before use.

use super::{MotionModel, Saturation};
use nalgebra::DMatrix;

/// Geometry of a mecanum base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MecanumGeometry {
    /// Wheel radius `r` (m). youBot: 0.0475.
    pub wheel_radius: f64,
    /// Half wheel-base `l_x` (m), centre to axle. youBot: 0.235.
    pub half_length: f64,
    /// Half track `l_y` (m), centre to wheel. youBot: 0.15.
    pub half_width: f64,
}

impl MecanumGeometry {
    /// The KUKA youBot base (constants of the youBot base driver's configuration).
    pub const YOUBOT: MecanumGeometry = MecanumGeometry {
        wheel_radius: 0.0475,
        half_length: 0.235,
        half_width: 0.15,
    };

    /// The 3×4 matrix `(r/4)·M` mapping wheel speeds to the body twist `(v_x, v_y, ω)`.
    pub fn twist_matrix(&self) -> [[f64; 4]; 3] {
        let q = self.wheel_radius / 4.0;
        let k = 1.0 / (self.half_length + self.half_width);
        [[q, q, q, q], [-q, q, q, -q], [-q * k, q * k, -q * k, q * k]]
    }

    /// Body twist `(v_x, v_y, ω)` for wheel speeds `u`.
    pub fn twist(&self, u: &[f64]) -> [f64; 3] {
        let m = self.twist_matrix();
        let mut v = [0.0; 3];
        for (vi, row) in v.iter_mut().zip(m.iter()) {
            *vi = row.iter().zip(u).map(|(a, b)| a * b).sum();
        }
        v
    }
}

/// Mecanum base with exact (heading-dependent) kinematics; the paper's constant `B` is this
/// model with `θ` frozen, and the planner linearises it as in the paper's eq. (2).
#[derive(Debug, Clone, PartialEq)]
pub struct Mecanum {
    /// Wheel radius and base dimensions.
    pub geometry: MecanumGeometry,
    /// Process noise standard deviation of `(p_x, p_y, θ)` (m/√s, m/√s, rad/√s).
    pub process_noise: [f64; 3],
    /// Wheel speed bound `|ω_j| ≤ ω_max` (rad/s).
    pub omega_max: f64,
}

impl MotionModel for Mecanum {
    fn name(&self) -> &str {
        "mecanum"
    }
    fn state_dim(&self) -> usize {
        3
    }
    fn control_dim(&self) -> usize {
        4
    }
    fn noise_dim(&self) -> usize {
        3
    }
    fn step(&self, x: &[f64], u: &[f64], dt: f64, next: &mut [f64]) {
        let v = self.geometry.twist(u);
        let (s, c) = x[2].sin_cos();
        next[0] = x[0] + (c * v[0] - s * v[1]) * dt;
        next[1] = x[1] + (s * v[0] + c * v[1]) * dt;
        next[2] = super::wrap_angle(x[2] + v[2] * dt);
    }
    fn jacobians(&self, x: &[f64], u: &[f64], dt: f64, a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) {
        let v = self.geometry.twist(u);
        let m = self.geometry.twist_matrix();
        let (s, c) = x[2].sin_cos();
        a.fill_with_identity();
        a[(0, 2)] = (-s * v[0] - c * v[1]) * dt;
        a[(1, 2)] = (c * v[0] - s * v[1]) * dt;
        for j in 0..4 {
            b[(0, j)] = (c * m[0][j] - s * m[1][j]) * dt;
            b[(1, j)] = (s * m[0][j] + c * m[1][j]) * dt;
            b[(2, j)] = m[2][j] * dt;
        }
    }
    /// The heading couples the planar motion and the controls through `Rot(θ)` (`f` is linear
    /// in `u`, so `huu` gets nothing):
    /// `∂²f_{0,1}/∂θ² = −Rot(θ) v_b dt`, `∂²f_{0,1}/∂θ∂u_j = Rot'(θ) M_{·j} dt`.
    fn add_curvature(
        &self,
        x: &[f64],
        u: &[f64],
        dt: f64,
        lam: &[f64],
        hxx: &mut [f64],
        hux: &mut [f64],
        _huu: &mut [f64],
    ) {
        let v = self.geometry.twist(u);
        let m = self.geometry.twist_matrix();
        let (s, c) = x[2].sin_cos();
        hxx[2 * 3 + 2] += (lam[0] * (-c * v[0] + s * v[1]) + lam[1] * (-s * v[0] - c * v[1])) * dt;
        for j in 0..4 {
            hux[j * 3 + 2] +=
                (lam[0] * (-s * m[0][j] - c * m[1][j]) + lam[1] * (c * m[0][j] - s * m[1][j])) * dt;
        }
    }
    fn noise_gain(&self, _x: &[f64], g: &mut DMatrix<f64>) {
        g.fill(0.0);
        for i in 0..3 {
            g[(i, i)] = self.process_noise[i];
        }
    }
    fn saturation(&self) -> Saturation {
        Saturation::Box {
            limit: self.omega_max,
        }
    }
    /// The planar speed is largest at a vertex of the wheel-speed box; the largest over all
    /// vertices is `r·ω_max` (all wheels forward, or the strafe pattern).
    fn max_planar_speed(&self) -> Option<f64> {
        Some(self.geometry.wheel_radius * self.omega_max)
    }
    /// The body velocities under `|ω_j| ≤ ω_max` (not turning) form the square
    /// `|v_x + v_y| ≤ r ω_max`, `|v_x − v_y| ≤ r ω_max` (the twist matrix's first two rows): its
    /// inscribed disc has radius `r ω_max / √2`, the speed along a body diagonal.
    fn sure_planar_speed(&self) -> Option<f64> {
        Some(self.geometry.wheel_radius * self.omega_max / std::f64::consts::SQRT_2)
    }
    fn heading_index(&self) -> Option<usize> {
        Some(2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::check::{check_motion_curvature, check_motion_jacobians};

    fn youbot() -> Mecanum {
        Mecanum {
            geometry: MecanumGeometry::YOUBOT,
            process_noise: [0.01; 3],
            omega_max: 10.0,
        }
    }

    /// The sure speed is reachable along every body direction without turning, and only
    /// just along a diagonal: the wheel speeds of the pure translation at that speed (the
    /// inverse of the twist matrix's first two rows) stay within `ω_max`, reaching it at 45°.
    #[test]
    fn the_sure_speed_is_reachable_in_every_direction_and_tight_on_the_diagonal() {
        let m = youbot();
        let v = m.sure_planar_speed().unwrap();
        let r = m.geometry.wheel_radius;
        assert!(v < m.max_planar_speed().unwrap());
        let mut largest = 0.0f64;
        for i in 0..360 {
            let a = (i as f64).to_radians();
            let (vx, vy) = (v * a.cos(), v * a.sin());
            let u = [(vx - vy) / r, (vx + vy) / r, (vx + vy) / r, (vx - vy) / r];
            let tw = m.geometry.twist(&u);
            assert!(
                (tw[0] - vx).abs() < 1e-12 && (tw[1] - vy).abs() < 1e-12 && tw[2].abs() < 1e-12
            );
            let w = u.iter().fold(0.0f64, |w, x| w.max(x.abs()));
            assert!(w <= m.omega_max * (1.0 + 1e-12), "{w} at {i}°");
            largest = largest.max(w);
        }
        assert!((largest - m.omega_max).abs() < 1e-9, "{largest}");
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let m = youbot();
        for (x, u) in [
            ([0.3, -1.2, 0.4], [1.0, -2.0, 3.0, 0.5]),
            ([0.0, 0.0, -2.9], [5.0, 5.0, -5.0, 2.0]),
            ([1.0, 2.0, 1.6], [-1.0, 0.0, 0.0, 4.0]),
        ] {
            let err = check_motion_jacobians(&m, &x, &u, 0.1);
            assert!(err < 1e-8, "max Jacobian error {err} at {x:?} {u:?}");
        }
    }

    /// The youBot with one curvature entry off by `err`: the check must see it.
    struct OffCurvature(Mecanum, f64);

    impl MotionModel for OffCurvature {
        fn name(&self) -> &str {
            "off"
        }
        fn state_dim(&self) -> usize {
            self.0.state_dim()
        }
        fn control_dim(&self) -> usize {
            self.0.control_dim()
        }
        fn noise_dim(&self) -> usize {
            self.0.noise_dim()
        }
        fn step(&self, x: &[f64], u: &[f64], dt: f64, next: &mut [f64]) {
            self.0.step(x, u, dt, next)
        }
        fn jacobians(
            &self,
            x: &[f64],
            u: &[f64],
            dt: f64,
            a: &mut DMatrix<f64>,
            b: &mut DMatrix<f64>,
        ) {
            self.0.jacobians(x, u, dt, a, b)
        }
        fn noise_gain(&self, x: &[f64], g: &mut DMatrix<f64>) {
            self.0.noise_gain(x, g)
        }
        fn saturation(&self) -> crate::model::Saturation {
            self.0.saturation()
        }
        fn max_planar_speed(&self) -> Option<f64> {
            self.0.max_planar_speed()
        }
        fn sure_planar_speed(&self) -> Option<f64> {
            self.0.sure_planar_speed()
        }
        fn heading_index(&self) -> Option<usize> {
            self.0.heading_index()
        }
        #[allow(clippy::too_many_arguments)]
        fn add_curvature(
            &self,
            x: &[f64],
            u: &[f64],
            dt: f64,
            lam: &[f64],
            hxx: &mut [f64],
            hux: &mut [f64],
            huu: &mut [f64],
        ) {
            self.0.add_curvature(x, u, dt, lam, hxx, hux, huu);
            hux[5] += self.1;
        }
    }

    #[test]
    fn the_curvature_check_sees_a_wrong_entry() {
        let (x, u, lam) = ([0.3, -1.2, 0.4], [1.0, -2.0, 3.0, 0.5], [0.7, -1.3, 0.2]);
        let right = check_motion_curvature(&OffCurvature(youbot(), 0.0), &x, &u, 0.2, &lam);
        let wrong = check_motion_curvature(&OffCurvature(youbot(), 1e-4), &x, &u, 0.2, &lam);
        assert!(right < 1e-8, "{right}");
        assert!(
            wrong > 1e-6,
            "an error of 1e-4 in one entry reads as {wrong}"
        );
    }

    /// The analytic costate-weighted curvature against differences of the Jacobians, and
    /// the trait's provided finite-difference version against the analytic one.
    #[test]
    fn curvature_matches_finite_differences() {
        let m = youbot();
        for (x, u, lam) in [
            ([0.3, -1.2, 0.4], [1.0, -2.0, 3.0, 0.5], [0.7, -1.3, 0.2]),
            ([0.0, 0.0, -2.9], [5.0, 5.0, -5.0, 2.0], [-2.0, 0.4, 1.0]),
        ] {
            let err = check_motion_curvature(&m, &x, &u, 0.2, &lam);
            assert!(err < 1e-8, "curvature error {err} at {x:?} {u:?}");
            let (mut a, mut b, mut c) = ([0.0; 9], [0.0; 12], [0.0; 16]);
            m.add_curvature(&x, &u, 0.2, &lam, &mut a, &mut b, &mut c);
            assert!(
                a.iter().chain(&b).any(|v| v.abs() > 1e-3),
                "no curvature at {x:?}"
            );
            let (mut fa, mut fb, mut fc) = ([0.0; 9], [0.0; 12], [0.0; 16]);
            crate::model::curvature_by_differences(
                &m, &x, &u, 0.2, &lam, &mut fa, &mut fb, &mut fc,
            );
            for (p, q) in a
                .iter()
                .chain(&b)
                .chain(&c)
                .zip(fa.iter().chain(&fb).chain(&fc))
            {
                assert!((p - q).abs() < 1e-7, "{p} vs {q}");
            }
        }
    }

    #[test]
    fn control_toward_is_exact_inverse_kinematics() {
        let m = youbot();
        let x = [0.2, -0.1, 0.7];
        let target = [0.23, -0.08, 0.71];
        let mut u = [0.0; 4];
        m.control_toward(&x, &target, 0.1, &mut u);
        let mut next = [0.0; 3];
        m.step(&x, &u, 0.1, &mut next);
        for i in 0..3 {
            assert!(
                (next[i] - target[i]).abs() < 1e-12,
                "{next:?} vs {target:?}"
            );
        }
    }

    #[test]
    fn sign_convention() {
        let g = MecanumGeometry::YOUBOT;
        let fwd = g.twist(&[1.0; 4]);
        assert!(
            (fwd[0] - g.wheel_radius).abs() < 1e-15 && fwd[1].abs() < 1e-15 && fwd[2].abs() < 1e-15
        );
        let left = g.twist(&[-1.0, 1.0, 1.0, -1.0]);
        assert!(left[0].abs() < 1e-15 && (left[1] - g.wheel_radius).abs() < 1e-15);
        let ccw = g.twist(&[-1.0, 1.0, -1.0, 1.0]);
        assert!(ccw[2] > 0.0 && ccw[0].abs() < 1e-15 && ccw[1].abs() < 1e-15);
    }

    #[test]
    fn max_speed_is_attained_and_not_exceeded_at_box_vertices() {
        let m = youbot();
        let vmax = m.max_planar_speed().unwrap();
        let mut best: f64 = 0.0;
        for bits in 0..16u32 {
            let u: Vec<f64> = (0..4)
                .map(|j| {
                    if bits >> j & 1 == 1 {
                        m.omega_max
                    } else {
                        -m.omega_max
                    }
                })
                .collect();
            let v = m.geometry.twist(&u);
            best = best.max(v[0].hypot(v[1]));
        }
        assert!((best - vmax).abs() < 1e-12, "{best} vs {vmax}");
    }
}
