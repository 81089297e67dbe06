//! Range-bearing landmark sensor with distance-dependent ("light-dark") noise (SPEC §1) and
//! the information weight of the paper's Lemma 1 (SPEC §3).
//!
//! For landmark `L_j` with `d_j = ‖p − L_j‖`:
//! `h_j(x) = (d_j, wrap(atan2(L_jy − p_y, L_jx − p_x) − θ))` (`θ = 0` without a heading), and
//! `σ²(x) = σ_0² + κ d_j²` per component, separate constants for range and bearing.
//!
//! Information weight `W = Hᵀ R H` with `R = d²` for a range component and `R = d⁴` for a
//! bearing component: then `√R·H` is affine in the position (Lemma 1), and the rows
//! `g_r = √R_r H_r = (p − L, 0)`, `g_b = √R_b H_b = (L_y − p_y, p_x − L_x, −d²)` give
//! `tr(W S) = g_rᵀ S g_r + g_bᵀ S g_b`. In 2-D `g_r g_rᵀ + g_b g_bᵀ = d² I`: for the point robot
//! the term is `tr(S)·Σ_j ‖x − L_j‖²` — only the spread of the particle cloud matters, not its
//! shape, and several landmarks pull toward their centroid. [`InfoAggregation::Softmin`] is an
//! optional extension (not the paper's, not convex) where the nearest landmark dominates.

use super::{wrap_angle, Sensor};
use nalgebra::DMatrix;

/// Noise standard deviation that grows with distance: `σ² = σ_0² + κ·d²`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NoiseGrowth {
    /// Noise at zero distance, `σ_0` (m for range, rad for bearing).
    pub sigma0: f64,
    /// Growth of the variance with squared distance, `κ` (1/m² · unit²).
    pub kappa: f64,
}

impl NoiseGrowth {
    /// `σ(d) = sqrt(σ_0² + κ d²)`.
    pub fn std_at(&self, d: f64) -> f64 {
        (self.sigma0 * self.sigma0 + self.kappa * d * d).sqrt()
    }
}

/// A landmark position (m).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Landmark {
    /// `(x, y)` in metres.
    pub position: [f64; 2],
}

/// How the information cost combines landmarks.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum InfoAggregation {
    /// The paper's form: the sum over landmarks (convex for the point robot).
    #[default]
    Sum,
    /// Smooth minimum `−τ ln Σ_j exp(−c_j/τ)`: one near landmark suffices. Not convex.
    Softmin {
        /// Temperature `τ` in cost units (smaller is closer to the hard minimum).
        temperature: f64,
    },
}

/// Range and bearing to every landmark; readings are ordered `(d_0, β_0, d_1, β_1, …)`.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeBearing {
    /// Landmarks, in reading order.
    pub landmarks: Vec<Landmark>,
    /// Range noise.
    pub range: NoiseGrowth,
    /// Bearing noise.
    pub bearing: NoiseGrowth,
    /// Landmarks farther than this give nothing (m); `None` is unlimited. The planner's
    /// information cost ignores it (it would make the cost discontinuous).
    pub max_range: Option<f64>,
    /// Index of the heading in the state, if any (bearing is measured relative to it).
    pub heading_index: Option<usize>,
    /// Landmark aggregation of the information cost.
    pub aggregation: InfoAggregation,
}

/// Below this distance (m) to a landmark, bearing and range derivatives are ill-defined;
/// the sensor clamps the distance used in `H` and the noise to it.
const MIN_DISTANCE: f64 = 1e-9;

impl RangeBearing {
    fn offset(&self, x: &[f64], j: usize) -> (f64, f64, f64) {
        let l = self.landmarks[j].position;
        let dx = l[0] - x[0];
        let dy = l[1] - x[1];
        // `sqrt` rather than `hypot` (several times faster, in the planner's innermost loop):
        // positions are bounded by MAX_COORDINATE, far from overflow, and distances below
        // MIN_DISTANCE are clamped where they matter.
        (dx, dy, (dx * dx + dy * dy).sqrt())
    }

    /// Information cost of one landmark `c_j = g_rᵀ S g_r + g_bᵀ S g_b` and its gradient.
    ///
    /// For the shipped sizes (the point robot, `n = 2` without a heading; `n = 3` with the
    /// heading at index 2) the loops are instantiated with the sizes as compile-time
    /// constants, unrolled by the compiler (the same operations in the same order).
    fn landmark_cost(&self, x: &[f64], s: &DMatrix<f64>, j: usize, grad: &mut [f64]) -> f64 {
        match (x.len(), self.heading_index) {
            (2, None) => self.landmark_cost_in::<2, NO_HEADING>(x, s, j, grad),
            (3, Some(2)) => self.landmark_cost_in::<3, 2>(x, s, j, grad),
            _ => self.landmark_cost_in::<0, NO_HEADING>(x, s, j, grad),
        }
    }

    /// [`Self::landmark_cost`] for `n = N` and the heading at `H` ([`NO_HEADING`]: none;
    /// `N = 0`: `n` and the heading at run time).
    #[inline(always)]
    fn landmark_cost_in<const N: usize, const H: usize>(
        &self,
        x: &[f64],
        s: &DMatrix<f64>,
        j: usize,
        grad: &mut [f64],
    ) -> f64 {
        let (n, heading) = sizes::<N, H>(x.len(), self.heading_index);
        let (dx, dy, d) = self.offset(x, j);
        // g_r = (p − L, 0), g_b = (dy, −dx, −d²) with dx = L_x − p_x, dy = L_y − p_y.
        let mut gr = [0.0; 8];
        let mut gb = [0.0; 8];
        gr[0] = -dx;
        gr[1] = -dy;
        gb[0] = dy;
        gb[1] = -dx;
        if let Some(h) = heading {
            gb[h] = -d * d;
        }
        let mut sgr = [0.0; 8];
        let mut sgb = [0.0; 8];
        for r in 0..n {
            for c in 0..n {
                sgr[r] += s[(r, c)] * gr[c];
                sgb[r] += s[(r, c)] * gb[c];
            }
        }
        let cost: f64 = (0..n).map(|i| gr[i] * sgr[i] + gb[i] * sgb[i]).sum();
        // ∇c = 2 (∂g_r/∂x)ᵀ S g_r + 2 (∂g_b/∂x)ᵀ S g_b.
        // ∂g_r/∂p = I; ∂g_b/∂p_x = (0, 1, 2dx), ∂g_b/∂p_y = (−1, 0, 2dy).
        grad[0] += 2.0 * (sgr[0] + sgb[1]);
        grad[1] += 2.0 * (sgr[1] - sgb[0]);
        if let Some(h) = heading {
            grad[0] += 2.0 * 2.0 * dx * sgb[h];
            grad[1] += 2.0 * 2.0 * dy * sgb[h];
        }
        cost
    }

    /// Hessian of one landmark's cost `c_j`, added into `hess` (`n × n` row-major). With
    /// `J_r = ∂g_r/∂x`, `J_b = ∂g_b/∂x` (constant but for `∂g_b,θ/∂p = −∂d²/∂p`) and
    /// `∂²g_b,θ/∂p² = −2I`:
    ///
    /// ```text
    /// ∇²c_j = 2 J_rᵀ S J_r + 2 J_bᵀ S J_b − 4 (S g_b)_θ · I_pos
    /// ```
    ///
    /// `I_pos` is the identity on the position block; `θ` enters no `g`, so its rows and
    /// columns are zero. Instantiated for the shipped sizes as [`Self::landmark_cost`] is.
    fn landmark_hessian(&self, x: &[f64], s: &DMatrix<f64>, j: usize, hess: &mut [f64]) {
        match (x.len(), self.heading_index) {
            (2, None) => self.landmark_hessian_in::<2, NO_HEADING>(x, s, j, hess),
            (3, Some(2)) => self.landmark_hessian_in::<3, 2>(x, s, j, hess),
            _ => self.landmark_hessian_in::<0, NO_HEADING>(x, s, j, hess),
        }
    }

    /// [`Self::landmark_hessian`] for `n = N` and the heading at `H` ([`NO_HEADING`]: none;
    /// `N = 0`: `n` and the heading at run time).
    #[inline(always)]
    fn landmark_hessian_in<const N: usize, const H: usize>(
        &self,
        x: &[f64],
        s: &DMatrix<f64>,
        j: usize,
        hess: &mut [f64],
    ) {
        let (n, heading) = sizes::<N, H>(x.len(), self.heading_index);
        let (dx, dy, d) = self.offset(x, j);
        // Columns 0 and 1 of J_r and J_b (the θ column is zero).
        let mut jr = [[0.0; 8]; 2];
        let mut jb = [[0.0; 8]; 2];
        jr[0][0] = 1.0;
        jr[1][1] = 1.0;
        jb[0][1] = 1.0;
        jb[1][0] = -1.0;
        let mut sgb_h = 0.0;
        if let Some(h) = heading {
            jb[0][h] = 2.0 * dx;
            jb[1][h] = 2.0 * dy;
            // (S g_b)_θ with g_b = (dy, −dx, −d²).
            let mut gb = [0.0; 8];
            gb[0] = dy;
            gb[1] = -dx;
            gb[h] = -d * d;
            sgb_h = (0..n).map(|c| s[(h, c)] * gb[c]).sum();
        }
        for a in 0..2 {
            for b in 0..2 {
                let mut v = 0.0;
                for k in 0..n {
                    for l in 0..n {
                        v += jr[a][k] * s[(k, l)] * jr[b][l] + jb[a][k] * s[(k, l)] * jb[b][l];
                    }
                }
                hess[a * n + b] += 2.0 * v;
            }
            hess[a * n + a] -= 4.0 * sgb_h;
        }
    }
}

/// `H` of the compile-time instances of the landmark kernels for "no heading".
const NO_HEADING: usize = usize::MAX;

/// `n` and the heading index of a landmark kernel's instance `N`, `H` (`N = 0`: as given).
#[inline(always)]
fn sizes<const N: usize, const H: usize>(
    n: usize,
    heading: Option<usize>,
) -> (usize, Option<usize>) {
    if N == 0 {
        (n, heading)
    } else {
        (N, (H != NO_HEADING).then_some(H))
    }
}

impl Sensor for RangeBearing {
    fn name(&self) -> &str {
        "range_bearing"
    }

    /// As for the labelled range-bearing [`super::LandmarkSensor`] with this `max_range`.
    fn reading_discrepancy(
        &self,
        a: &[f64],
        b: &[f64],
        grad_a: Option<&mut [f64]>,
        grad_b: Option<&mut [f64]>,
    ) -> Option<f64> {
        let view = super::landmarks::LandmarkView {
            landmarks: &self.landmarks,
            readings: super::ReadingKind::RangeBearing {
                range: self.range,
                bearing: self.bearing,
            },
            visibility: super::Visibility {
                max_range: self.max_range,
                field_of_view: None,
            },
            heading_index: self.heading_index,
            labelled: true,
        };
        Some(view.discrepancy(a, b, grad_a, grad_b))
    }

    fn landmarks(&self) -> Vec<[f64; 2]> {
        self.landmarks.iter().map(|l| l.position).collect()
    }

    fn as_range_bearing(&self) -> Option<&RangeBearing> {
        Some(self)
    }

    fn dim_z(&self) -> usize {
        2 * self.landmarks.len()
    }

    fn observe(&self, x: &[f64], z: &mut [f64]) {
        let th = self.heading_index.map_or(0.0, |h| x[h]);
        for j in 0..self.landmarks.len() {
            let (dx, dy, d) = self.offset(x, j);
            z[2 * j] = d;
            z[2 * j + 1] = wrap_angle(dy.atan2(dx) - th);
        }
    }

    fn jacobian(&self, x: &[f64], h: &mut DMatrix<f64>) {
        h.fill(0.0);
        for j in 0..self.landmarks.len() {
            let (dx, dy, d) = self.offset(x, j);
            let d = d.max(MIN_DISTANCE);
            h[(2 * j, 0)] = -dx / d;
            h[(2 * j, 1)] = -dy / d;
            h[(2 * j + 1, 0)] = dy / (d * d);
            h[(2 * j + 1, 1)] = -dx / (d * d);
            if let Some(k) = self.heading_index {
                h[(2 * j + 1, k)] = -1.0;
            }
        }
    }

    fn noise_std(&self, x: &[f64], std: &mut [f64]) {
        for j in 0..self.landmarks.len() {
            let (_, _, d) = self.offset(x, j);
            std[2 * j] = self.range.std_at(d);
            std[2 * j + 1] = self.bearing.std_at(d);
        }
    }

    fn visible(&self, x: &[f64], mask: &mut [bool]) {
        for j in 0..self.landmarks.len() {
            let (_, _, d) = self.offset(x, j);
            let v = self.max_range.is_none_or(|r| d <= r);
            mask[2 * j] = v;
            mask[2 * j + 1] = v;
        }
    }

    fn residual(&self, z: &[f64], zhat: &[f64], out: &mut [f64]) {
        for j in 0..self.landmarks.len() {
            out[2 * j] = z[2 * j] - zhat[2 * j];
            out[2 * j + 1] = wrap_angle(z[2 * j + 1] - zhat[2 * j + 1]);
        }
    }

    /// Fused: one distance and one bearing per landmark (the provided method computes the
    /// distance twice), the same operations in the same order otherwise, so the numbers are
    /// the provided method's bit for bit.
    fn likelihood_terms(&self, x: &[f64], z: &[f64], mask: &[bool], _: &mut [f64]) -> (f64, f64) {
        let th = self.heading_index.map_or(0.0, |h| x[h]);
        let (mut chi2, mut log_norm) = (0.0, 0.0);
        for j in 0..self.landmarks.len() {
            let (vr, vb) = (mask[2 * j], mask[2 * j + 1]);
            if !(vr || vb) {
                continue;
            }
            let (dx, dy, d) = self.offset(x, j);
            if vr {
                let std = self.range.std_at(d);
                let e = (z[2 * j] - d) / std;
                chi2 += e * e;
                log_norm += std.ln() + super::HALF_LN_2PI;
            }
            if vb {
                let std = self.bearing.std_at(d);
                let zhat = wrap_angle(dy.atan2(dx) - th);
                let e = wrap_angle(z[2 * j + 1] - zhat) / std;
                chi2 += e * e;
                log_norm += std.ln() + super::HALF_LN_2PI;
            }
        }
        (chi2, log_norm)
    }

    fn info_cost(&self, x: &[f64], s: &DMatrix<f64>, grad: Option<&mut [f64]>) -> f64 {
        let n = x.len();
        let mut g = [0.0; 8];
        match self.aggregation {
            InfoAggregation::Sum => {
                let mut total = 0.0;
                for j in 0..self.landmarks.len() {
                    total += self.landmark_cost(x, s, j, &mut g);
                }
                if let Some(out) = grad {
                    out.iter_mut().zip(&g[..n]).for_each(|(o, v)| *o += v);
                }
                total
            }
            // No landmark, no information to gain: the term is 0, as the sum over none is
            // (the softmin of no costs is +∞, and the planner stopped on the non-finite cost
            // at every step: `walls-s1-002` of the generated suite).
            InfoAggregation::Softmin { .. } if self.landmarks.is_empty() => 0.0,
            InfoAggregation::Softmin { temperature: tau } => {
                // softmin(c) = c_min − τ ln Σ exp(−(c_j − c_min)/τ); ∇ = Σ softmax_j ∇c_j.
                let nl = self.landmarks.len();
                let mut costs = Vec::with_capacity(nl);
                let mut grads = Vec::with_capacity(nl);
                for j in 0..nl {
                    let mut gj = [0.0; 8];
                    costs.push(self.landmark_cost(x, s, j, &mut gj));
                    grads.push(gj);
                }
                let cmin = costs.iter().copied().fold(f64::INFINITY, f64::min);
                let weights: Vec<f64> = costs.iter().map(|c| (-(c - cmin) / tau).exp()).collect();
                let z: f64 = weights.iter().sum();
                if let Some(out) = grad {
                    for (w, gj) in weights.iter().zip(&grads) {
                        for i in 0..n {
                            out[i] += w / z * gj[i];
                        }
                    }
                }
                cmin - tau * z.ln()
            }
        }
    }

    /// With no heading state, `g_r` and `g_b` are affine in the position with constant
    /// Jacobians (`J_r = I`, `J_b = [[0, 1], [−1, 0]]` on the position block), so each
    /// `∇²c_j = 2 J_rᵀ S J_r + 2 J_bᵀ S J_b` is constant, and so is their sum (not the
    /// softmin, whose weights move with `x`).
    fn info_hessian_is_constant(&self, n: usize) -> bool {
        let _ = n;
        self.heading_index.is_none() && matches!(self.aggregation, InfoAggregation::Sum)
    }

    /// Analytic Hessian (see `landmark_hessian`). `Sum`: `Σ_j ∇²c_j`. `Softmin` with
    /// weights `π_j = exp(−c_j/τ)/Σ_k exp(−c_k/τ)` and `∇c = Σ_j π_j ∇c_j`:
    ///
    /// ```text
    /// ∇²c = Σ_j π_j ∇²c_j − (1/τ) (Σ_j π_j ∇c_j ∇c_jᵀ − ∇c ∇cᵀ)
    /// ```
    fn info_hessian(&self, x: &[f64], s: &DMatrix<f64>, hess: &mut [f64]) {
        let n = x.len();
        match self.aggregation {
            InfoAggregation::Sum => {
                for j in 0..self.landmarks.len() {
                    self.landmark_hessian(x, s, j, hess);
                }
            }
            InfoAggregation::Softmin { temperature: tau } => {
                let nl = self.landmarks.len();
                let mut costs = Vec::with_capacity(nl);
                let mut grads = Vec::with_capacity(nl);
                for j in 0..nl {
                    let mut gj = [0.0; 8];
                    costs.push(self.landmark_cost(x, s, j, &mut gj));
                    grads.push(gj);
                }
                let cmin = costs.iter().copied().fold(f64::INFINITY, f64::min);
                let mut pi: Vec<f64> = costs.iter().map(|c| (-(c - cmin) / tau).exp()).collect();
                let z: f64 = pi.iter().sum();
                pi.iter_mut().for_each(|p| *p /= z);
                let mut g = [0.0; 8];
                for (p, gj) in pi.iter().zip(&grads) {
                    for i in 0..n {
                        g[i] += p * gj[i];
                    }
                }
                let mut hj = vec![0.0; n * n];
                for (j, (p, gj)) in pi.iter().zip(&grads).enumerate() {
                    hj.iter_mut().for_each(|v| *v = 0.0);
                    self.landmark_hessian(x, s, j, &mut hj);
                    for a in 0..n {
                        for b in 0..n {
                            hess[a * n + b] += p * (hj[a * n + b] - gj[a] * gj[b] / tau);
                        }
                    }
                }
                for a in 0..n {
                    for b in 0..n {
                        hess[a * n + b] += g[a] * g[b] / tau;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::check::{check_info_gradient, check_info_hessian, check_sensor_jacobian};

    fn sensor(heading: Option<usize>, aggregation: InfoAggregation) -> RangeBearing {
        RangeBearing {
            landmarks: vec![
                Landmark {
                    position: [2.6, 0.2],
                },
                Landmark {
                    position: [1.8, -0.8],
                },
            ],
            range: NoiseGrowth {
                sigma0: 0.01,
                kappa: 0.05,
            },
            bearing: NoiseGrowth {
                sigma0: 0.01,
                kappa: 0.05,
            },
            max_range: None,
            heading_index: heading,
            aggregation,
        }
    }

    #[test]
    fn observation_jacobian_matches_finite_differences() {
        let s = sensor(None, InfoAggregation::Sum);
        assert!(check_sensor_jacobian(&s, &[0.3, 0.4]) < 1e-7);
        let s = sensor(Some(2), InfoAggregation::Sum);
        assert!(check_sensor_jacobian(&s, &[0.3, 0.4, 0.7]) < 1e-7);
    }

    #[test]
    fn point_robot_weight_is_d_squared_identity() {
        // tr(W S) = tr(S) Σ_j d_j² for the point robot (SPEC §3).
        let s = sensor(None, InfoAggregation::Sum);
        let m = DMatrix::from_row_slice(2, 2, &[0.13, -0.07, -0.07, 0.08]);
        let x = [0.4, 0.9];
        let c = s.info_cost(&x, &m, None);
        let d2: f64 = s
            .landmarks
            .iter()
            .map(|l| (x[0] - l.position[0]).powi(2) + (x[1] - l.position[1]).powi(2))
            .sum();
        assert!((c - m.trace() * d2).abs() < 1e-12);
    }

    #[test]
    fn weight_equals_h_transpose_r_h() {
        // The closed form above against W = Hᵀ R H built from the Jacobian.
        let s = sensor(Some(2), InfoAggregation::Sum);
        let x = [0.4, 0.9, -0.3];
        let mut h = DMatrix::zeros(4, 3);
        s.jacobian(&x, &mut h);
        let mut r = DMatrix::zeros(4, 4);
        for j in 0..2 {
            let (_, _, d) = s.offset(&x, j);
            r[(2 * j, 2 * j)] = d * d;
            r[(2 * j + 1, 2 * j + 1)] = d.powi(4);
        }
        let w = h.transpose() * r * &h;
        let m = DMatrix::from_row_slice(
            3,
            3,
            &[0.13, -0.07, 0.01, -0.07, 0.08, 0.02, 0.01, 0.02, 0.05],
        );
        let expected = (w * &m).trace();
        assert!((s.info_cost(&x, &m, None) - expected).abs() < 1e-10 * expected.abs());
    }

    #[test]
    fn info_gradient_matches_finite_differences() {
        let m2 = DMatrix::from_row_slice(2, 2, &[0.13, -0.07, -0.07, 0.08]);
        let m3 = DMatrix::from_row_slice(
            3,
            3,
            &[0.13, -0.07, 0.01, -0.07, 0.08, 0.02, 0.01, 0.02, 0.05],
        );
        for agg in [
            InfoAggregation::Sum,
            InfoAggregation::Softmin { temperature: 0.05 },
        ] {
            assert!(check_info_gradient(&sensor(None, agg), &[0.3, 0.4], &m2) < 1e-6);
            assert!(check_info_gradient(&sensor(Some(2), agg), &[0.3, 0.4, 1.0], &m3) < 1e-6);
        }
    }

    #[test]
    fn info_hessian_matches_finite_differences_of_the_gradient() {
        let m2 = DMatrix::from_row_slice(2, 2, &[0.13, -0.07, -0.07, 0.08]);
        let m3 = DMatrix::from_row_slice(
            3,
            3,
            &[0.13, -0.07, 0.01, -0.07, 0.08, 0.02, 0.01, 0.02, 0.05],
        );
        for agg in [
            InfoAggregation::Sum,
            InfoAggregation::Softmin { temperature: 0.05 },
        ] {
            for x in [[0.3, 0.4, 1.0], [2.1, -0.3, -2.5], [1.7, 0.9, 0.2]] {
                let e2 = check_info_hessian(&sensor(None, agg), &x[..2], &m2);
                let e3 = check_info_hessian(&sensor(Some(2), agg), &x, &m3);
                assert!(e2 < 1e-6 && e3 < 1e-6, "{agg:?} at {x:?}: {e2:e}, {e3:e}");
            }
        }
    }

    /// A sensor that says its information Hessian is constant gives the same bits at every
    /// state (the planner evaluates it once per solve then); the others say no. A heading
    /// state or the softmin makes it move, which the differences below show.
    #[test]
    fn the_information_hessian_is_constant_where_the_sensor_says_so() {
        let m2 = DMatrix::from_row_slice(2, 2, &[0.13, -0.07, -0.07, 0.08]);
        let m3 = DMatrix::from_row_slice(
            3,
            3,
            &[0.13, -0.07, 0.01, -0.07, 0.08, 0.02, 0.01, 0.02, 0.05],
        );
        let states = [[0.3, 0.4, 1.0], [2.1, -0.3, -2.5], [-7.0, 11.0, 0.2]];
        let hessians = |sn: &RangeBearing, m: &DMatrix<f64>, n: usize| -> Vec<Vec<u64>> {
            states
                .iter()
                .map(|x| {
                    let mut h = vec![0.0; n * n];
                    sn.info_hessian(&x[..n], m, &mut h);
                    h.iter().map(|v| v.to_bits()).collect()
                })
                .collect()
        };
        let constant = sensor(None, InfoAggregation::Sum);
        assert!(constant.info_hessian_is_constant(2));
        let h = hessians(&constant, &m2, 2);
        assert!(h.iter().all(|b| *b == h[0]));
        for (sn, m, n) in [
            (sensor(Some(2), InfoAggregation::Sum), &m3, 3),
            (
                sensor(None, InfoAggregation::Softmin { temperature: 0.05 }),
                &m2,
                2,
            ),
        ] {
            assert!(!sn.info_hessian_is_constant(n));
            let h = hessians(&sn, m, n);
            assert!(h.iter().any(|b| *b != h[0]), "{n}");
        }
    }

    /// The provided `likelihood_terms` (no override) of a wrapped sensor.
    struct Unfused(RangeBearing);

    impl Sensor for Unfused {
        fn dim_z(&self) -> usize {
            self.0.dim_z()
        }
        fn observe(&self, x: &[f64], z: &mut [f64]) {
            self.0.observe(x, z)
        }
        fn jacobian(&self, x: &[f64], h: &mut DMatrix<f64>) {
            self.0.jacobian(x, h)
        }
        fn noise_std(&self, x: &[f64], std: &mut [f64]) {
            self.0.noise_std(x, std)
        }
        fn residual(&self, z: &[f64], zhat: &[f64], out: &mut [f64]) {
            self.0.residual(z, zhat, out)
        }
        fn info_cost(&self, x: &[f64], s: &DMatrix<f64>, grad: Option<&mut [f64]>) -> f64 {
            self.0.info_cost(x, s, grad)
        }
    }

    #[test]
    fn fused_likelihood_terms_equal_the_provided_ones_bit_for_bit() {
        assert_eq!(
            crate::model::HALF_LN_2PI,
            0.5 * (2.0 * std::f64::consts::PI).ln()
        );
        let z = [1.3, 3.1, 0.7, -3.0];
        for heading in [None, Some(2)] {
            let fused = sensor(heading, InfoAggregation::Sum);
            let plain = Unfused(fused.clone());
            for mask in [[true; 4], [true, false, false, true], [false; 4]] {
                for x in [[0.3, 0.4, 1.0], [2.6, 0.2, -3.1], [-1.0, 2.0, 3.1]] {
                    let x = &x[..if heading.is_some() { 3 } else { 2 }];
                    let mut scratch = [0.0; 12];
                    let a = fused.likelihood_terms(x, &z, &mask, &mut scratch);
                    let b = plain.likelihood_terms(x, &z, &mask, &mut scratch);
                    assert_eq!(a.0.to_bits(), b.0.to_bits(), "{x:?} {mask:?}");
                    assert_eq!(a.1.to_bits(), b.1.to_bits(), "{x:?} {mask:?}");
                }
            }
        }
    }

    #[test]
    fn point_robot_info_hessian_is_twice_trace_times_landmarks() {
        // tr(S) Σ_j ‖x − L_j‖² has Hessian 2·tr(S)·n_L·I.
        let s = sensor(None, InfoAggregation::Sum);
        let m = DMatrix::from_row_slice(2, 2, &[0.13, -0.07, -0.07, 0.08]);
        let mut h = [0.0; 4];
        s.info_hessian(&[0.4, 0.9], &m, &mut h);
        let d = 2.0 * m.trace() * 2.0;
        assert!((h[0] - d).abs() < 1e-14 && (h[3] - d).abs() < 1e-14);
        assert!(h[1].abs() < 1e-15 && h[2].abs() < 1e-15);
    }

    #[test]
    fn with_no_landmark_the_information_term_is_zero_in_either_aggregation() {
        let m = DMatrix::from_row_slice(2, 2, &[0.1, 0.0, 0.0, 0.1]);
        let x = [2.5, 0.2];
        for aggregation in [
            InfoAggregation::Sum,
            InfoAggregation::Softmin { temperature: 0.5 },
        ] {
            let mut s = sensor(None, aggregation);
            s.landmarks.clear();
            let mut grad = [0.0; 2];
            assert_eq!(s.info_cost(&x, &m, Some(&mut grad)), 0.0, "{aggregation:?}");
            assert_eq!(grad, [0.0; 2], "{aggregation:?}");
            let mut hess = [0.0; 4];
            s.info_hessian(&x, &m, &mut hess);
            assert_eq!(hess, [0.0; 4], "{aggregation:?}");
        }
    }

    #[test]
    fn softmin_approaches_nearest_landmark() {
        let m = DMatrix::from_row_slice(2, 2, &[0.1, 0.0, 0.0, 0.1]);
        let x = [2.5, 0.2];
        let s = sensor(None, InfoAggregation::Softmin { temperature: 1e-4 });
        let near = 0.2 * (0.1f64 * 0.1);
        assert!((s.info_cost(&x, &m, None) - near).abs() < 1e-6);
    }

    #[test]
    fn bearing_residual_wraps() {
        let s = sensor(None, InfoAggregation::Sum);
        let mut r = [0.0; 4];
        s.residual(&[1.0, 3.1, 1.0, -3.1], &[1.0, -3.1, 1.0, 3.1], &mut r);
        assert!((r[1] - (6.2 - 2.0 * std::f64::consts::PI)).abs() < 1e-12);
        assert!((r[3] + (6.2 - 2.0 * std::f64::consts::PI)).abs() < 1e-12);
    }

    #[test]
    fn max_range_hides_far_landmarks() {
        let mut s = sensor(None, InfoAggregation::Sum);
        s.max_range = Some(1.0);
        let mut mask = [false; 4];
        s.visible(&[3.0, 0.5], &mut mask);
        assert_eq!(mask, [true, true, false, false]);
    }
}
