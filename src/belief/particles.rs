//! The weighted particle set `{x^i, w^i}` that represents a non-Gaussian belief (SPEC §2).

use crate::model::MotionModel;
use crate::{Error, Result};
use nalgebra::DMatrix;

/// A weighted particle set: `N` states of size `dim`, stored flat row-major
/// (`states[i·dim .. (i+1)·dim]` is particle `i`), with normalised weights `Σ w^i = 1`.
///
/// The weights are kept in log space as well (`ln w^i`, `−∞` for a zero weight), so the
/// filter can multiply in likelihoods without underflow; both views always agree.
///
/// ```
/// use slap::belief::Particles;
/// let p = Particles::new(2, vec![0.0, 0.0, 1.0, 0.0], vec![1.0, 3.0]).unwrap();
/// assert_eq!(p.len(), 2);
/// assert_eq!(p.weights(), &[0.25, 0.75]);
/// assert_eq!(p.state(1), &[1.0, 0.0]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Particles {
    dim: usize,
    states: Vec<f64>,
    weights: Vec<f64>,
    log_weights: Vec<f64>,
}

impl Particles {
    /// Builds a particle set from flat row-major `states` (`N × dim`) and unnormalised
    /// `weights` (`N`), which are normalised to sum to one.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] if `dim = 0`, there are no particles, `states.len()` is not
    /// `weights.len()·dim`, a state or weight is not finite, a weight is negative, or the
    /// weights sum to zero.
    pub fn new(dim: usize, states: Vec<f64>, weights: Vec<f64>) -> Result<Self> {
        if dim == 0 {
            return Err(Error::InvalidInput(
                "particle dimension must be positive".into(),
            ));
        }
        if weights.is_empty() {
            return Err(Error::InvalidInput(
                "a particle set needs at least one particle".into(),
            ));
        }
        if states.len() != weights.len() * dim {
            return Err(Error::InvalidInput(format!(
                "particle states have {} values, expected {} particles × dim {} = {}",
                states.len(),
                weights.len(),
                dim,
                weights.len() * dim
            )));
        }
        if let Some(k) = states.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidInput(format!(
                "particle {} state component {} is not finite ({})",
                k / dim,
                k % dim,
                states[k]
            )));
        }
        if let Some(i) = weights.iter().position(|w| !w.is_finite() || *w < 0.0) {
            return Err(Error::InvalidInput(format!(
                "particle {i} weight must be finite and non-negative, got {}",
                weights[i]
            )));
        }
        let total: f64 = weights.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return Err(Error::InvalidInput(format!(
                "particle weights must have a positive finite sum, got {total}"
            )));
        }
        let weights: Vec<f64> = weights.iter().map(|w| w / total).collect();
        let log_weights = weights.iter().map(|w| w.ln()).collect();
        Ok(Self {
            dim,
            states,
            weights,
            log_weights,
        })
    }

    /// Builds a particle set with equal weights `1/N`.
    ///
    /// # Errors
    /// As [`Particles::new`].
    pub fn uniform_weights(dim: usize, states: Vec<f64>) -> Result<Self> {
        let n = states.len().checked_div(dim).unwrap_or(0);
        Self::new(dim, states, vec![1.0; n])
    }

    /// State size `n_x`.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of particles `N`.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// Always `false`: a particle set holds at least one particle (kept for the
    /// `len`/`is_empty` convention).
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// State of particle `i`.
    ///
    /// # Panics
    /// If `i ≥ N`.
    pub fn state(&self, i: usize) -> &[f64] {
        &self.states[i * self.dim..(i + 1) * self.dim]
    }

    /// Mutable state of particle `i` (weights are not touched).
    ///
    /// # Panics
    /// If `i ≥ N`.
    pub fn state_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.states[i * self.dim..(i + 1) * self.dim]
    }

    /// All states, flat row-major (`N × dim`).
    pub fn states(&self) -> &[f64] {
        &self.states
    }

    /// Normalised weights `w^i` (sum to one up to rounding).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Natural logarithms of the normalised weights (`−∞` for a zero weight).
    pub fn log_weights(&self) -> &[f64] {
        &self.log_weights
    }

    /// Effective sample size `1 / Σ (w^i)²`, between 1 and `N`.
    pub fn ess(&self) -> f64 {
        1.0 / self.weights.iter().map(|w| w * w).sum::<f64>()
    }

    /// Wraps every particle's angle components with [`MotionModel::normalize`] (for
    /// particles drawn from a prior that ignores the heading's range).
    ///
    /// # Panics
    /// If `model.state_dim() ≠ dim`.
    pub fn normalize_states(&mut self, model: &dyn MotionModel) {
        self.assert_model(model);
        for x in self.states.chunks_exact_mut(self.dim) {
            model.normalize(x);
        }
    }

    /// Weighted mean `Σ w^i x^i`; the heading component (if [`MotionModel::heading_index`]
    /// is `Some`) is the circular mean `atan2(Σ w^i sin θ^i, Σ w^i cos θ^i)`.
    ///
    /// # Panics
    /// If `model.state_dim() ≠ dim`.
    pub fn mean(&self, model: &dyn MotionModel) -> Vec<f64> {
        self.assert_model(model);
        let heading = model.heading_index();
        let mut mean = vec![0.0; self.dim];
        let (mut s, mut c) = (0.0, 0.0);
        for (x, w) in self.states.chunks_exact(self.dim).zip(&self.weights) {
            for (m, v) in mean.iter_mut().zip(x) {
                *m += w * v;
            }
            if let Some(h) = heading {
                s += w * x[h].sin();
                c += w * x[h].cos();
            }
        }
        if let Some(h) = heading {
            mean[h] = s.atan2(c);
        }
        mean
    }

    /// Weighted covariance about the weighted mean, `Σ w^i (x^i − x̄)(x^i − x̄)ᵀ`
    /// (the plug-in estimator, no small-sample correction), angles differenced by
    /// [`MotionModel::difference`].
    ///
    /// # Panics
    /// If `model.state_dim() ≠ dim`.
    pub fn covariance(&self, model: &dyn MotionModel) -> DMatrix<f64> {
        self.second_moment_about(&self.mean(model), model)
    }

    /// Second moment about a point, `Σ w^i (x^i − x̂)(x^i − x̂)ᵀ` with `x^i − x̂` from
    /// [`MotionModel::difference`] (SPEC §3 uses it about the MAP estimate).
    ///
    /// # Panics
    /// If `model.state_dim() ≠ dim` or `x_hat.len() ≠ dim`.
    pub fn second_moment_about(&self, x_hat: &[f64], model: &dyn MotionModel) -> DMatrix<f64> {
        self.assert_model(model);
        assert_eq!(x_hat.len(), self.dim, "x_hat has the wrong size");
        let n = self.dim;
        let mut m = DMatrix::zeros(n, n);
        let mut d = vec![0.0; n];
        for (x, w) in self.states.chunks_exact(n).zip(&self.weights) {
            model.difference(x, x_hat, &mut d);
            for r in 0..n {
                let wd = w * d[r];
                for c in r..n {
                    m[(r, c)] += wd * d[c];
                }
            }
        }
        for r in 0..n {
            for c in 0..r {
                m[(r, c)] = m[(c, r)];
            }
        }
        m
    }

    /// Goal probability `P(b, r, x_g) = Σ_i w^i·1[‖p^i − p_g‖ ≤ r]` (SPEC §2), where the
    /// position `p^i` is the first two state components; `radius` in metres. The boundary
    /// counts as inside.
    ///
    /// # Panics
    /// If `dim < 2`.
    pub fn goal_probability(&self, goal_xy: [f64; 2], radius: f64) -> f64 {
        assert!(
            self.dim >= 2,
            "goal probability needs a planar position (dim ≥ 2)"
        );
        let r2 = radius * radius;
        self.states
            .chunks_exact(self.dim)
            .zip(&self.weights)
            .filter(|(x, _)| {
                let (dx, dy) = (x[0] - goal_xy[0], x[1] - goal_xy[1]);
                dx * dx + dy * dy <= r2
            })
            // From +0: an empty `sum()` of f64 is −0, printed "-0.000" in verdicts.
            .fold(0.0, |p, (_, w)| p + w)
    }

    /// Replaces the log-weights by `log_weights`, which must already be normalised
    /// (`ln Σ exp = 0`), and refreshes the linear weights.
    pub(crate) fn set_normalized_log_weights(&mut self, log_weights: &[f64]) {
        debug_assert_eq!(log_weights.len(), self.len());
        self.log_weights.copy_from_slice(log_weights);
        for (w, lw) in self.weights.iter_mut().zip(&self.log_weights) {
            *w = lw.exp();
        }
    }

    /// Replaces all states by `states` (same `N × dim`) and sets equal weights `1/N`.
    pub(crate) fn replace_with_equal_weights(&mut self, states: Vec<f64>) {
        debug_assert_eq!(states.len(), self.states.len());
        self.states = states;
        let n = self.len() as f64;
        self.weights.iter_mut().for_each(|w| *w = 1.0 / n);
        self.log_weights.iter_mut().for_each(|lw| *lw = -n.ln());
    }

    fn assert_model(&self, model: &dyn MotionModel) {
        assert_eq!(
            model.state_dim(),
            self.dim,
            "model `{}` has state dimension {} but the particles have {}",
            model.name(),
            model.state_dim(),
            self.dim
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Holonomic2d, Mecanum, MecanumGeometry};
    use std::f64::consts::PI;

    fn point() -> Holonomic2d {
        Holonomic2d {
            process_noise: [0.0, 0.0],
            u_max: 1.0,
        }
    }

    #[test]
    fn new_normalises_and_validates() {
        let p = Particles::new(1, vec![1.0, 2.0, 3.0], vec![1.0, 1.0, 2.0]).unwrap();
        assert_eq!(p.weights(), &[0.25, 0.25, 0.5]);
        assert!((p.log_weights()[2] - 0.5f64.ln()).abs() < 1e-15);
        assert!((p.ess() - 1.0 / (0.0625 + 0.0625 + 0.25)).abs() < 1e-12);
        for (states, weights) in [
            (vec![1.0, 2.0], vec![1.0]),
            (vec![f64::NAN], vec![1.0]),
            (vec![1.0], vec![-1.0]),
            (vec![1.0], vec![f64::INFINITY]),
            (vec![1.0, 2.0], vec![0.0, 0.0]),
            (vec![], vec![]),
        ] {
            assert!(matches!(
                Particles::new(1, states, weights),
                Err(Error::InvalidInput(_))
            ));
        }
        assert!(Particles::new(0, vec![], vec![1.0]).is_err());
        let msg = Particles::new(2, vec![0.0, 1.0, 2.0, f64::NAN], vec![1.0, 1.0])
            .unwrap_err()
            .to_string();
        assert!(msg.contains("particle 1 state component 1"), "{msg}");
    }

    #[test]
    fn zero_weight_has_minus_infinity_log_weight() {
        let p = Particles::new(1, vec![0.0, 1.0], vec![0.0, 2.0]).unwrap();
        assert_eq!(p.log_weights()[0], f64::NEG_INFINITY);
        assert_eq!(p.weights(), &[0.0, 1.0]);
        assert_eq!(p.ess(), 1.0);
    }

    #[test]
    fn weighted_mean_and_covariance_by_hand() {
        // Two points (0,0) w=1/4 and (4,2) w=3/4: mean (3, 1.5),
        // cov = Σ w d dᵀ with d = (−3,−1.5), (1, 0.5).
        let p = Particles::new(2, vec![0.0, 0.0, 4.0, 2.0], vec![1.0, 3.0]).unwrap();
        let m = p.mean(&point());
        assert_eq!(m, vec![3.0, 1.5]);
        let c = p.covariance(&point());
        let expect = [
            0.25 * 9.0 + 0.75,
            0.25 * 4.5 + 0.75 * 0.5,
            0.25 * 2.25 + 0.75 * 0.25,
        ];
        assert!((c[(0, 0)] - expect[0]).abs() < 1e-12);
        assert!((c[(0, 1)] - expect[1]).abs() < 1e-12);
        assert!((c[(1, 0)] - expect[1]).abs() < 1e-12);
        assert!((c[(1, 1)] - expect[2]).abs() < 1e-12);
        let s = p.second_moment_about(&[0.0, 0.0], &point());
        assert!((s[(0, 0)] - 12.0).abs() < 1e-12 && (s[(0, 1)] - 6.0).abs() < 1e-12);
    }

    #[test]
    fn heading_mean_is_circular() {
        let m = Mecanum {
            geometry: MecanumGeometry::YOUBOT,
            process_noise: [0.0; 3],
            omega_max: 10.0,
        };
        let p =
            Particles::uniform_weights(3, vec![0.0, 0.0, PI - 0.1, 2.0, 0.0, -PI + 0.1]).unwrap();
        let mean = p.mean(&m);
        assert!((mean[0] - 1.0).abs() < 1e-15);
        assert!((mean[2].abs() - PI).abs() < 1e-12, "{}", mean[2]);
        let c = p.covariance(&m);
        assert!((c[(2, 2)] - 0.01).abs() < 1e-12, "{}", c[(2, 2)]);
    }

    #[test]
    fn goal_probability_counts_exactly() {
        // Distances to the goal (1, 1): 0, 5 (on the boundary), 5.000001, 2.
        let states = vec![
            1.0, 1.0, 0.3, 4.0, 5.0, 0.1, 1.0, 6.000001, 0.0, 3.0, 1.0, 0.0,
        ];
        let p = Particles::new(3, states, vec![0.1, 0.2, 0.3, 0.4]).unwrap();
        assert!((p.goal_probability([1.0, 1.0], 5.0) - 0.7).abs() < 1e-15);
        assert!((p.goal_probability([1.0, 1.0], 1.0) - 0.1).abs() < 1e-15);
        assert_eq!(p.goal_probability([100.0, 0.0], 1.0), 0.0);
        // No particle inside: +0, not the −0 of an empty float sum (printed "-0.000").
        assert!(p.goal_probability([100.0, 0.0], 1.0).is_sign_positive());
        assert!((p.goal_probability([1.0, 1.0], 10.0) - 1.0).abs() < 1e-15);
    }
}
