//! A single-Gaussian belief updated by an extended Kalman filter: the belief that LQG-style
//! belief planners assume, used by the `gaussian` baseline (`docs/evaluation.md`) to test the
//! paper's "non-Gaussian" claim.
//!
//! The belief is `b_t = N(μ_t, P_t)`. With the models' exact Jacobians (SPEC §1):
//!
//! ```text
//! predict:  μ⁻ = f(μ, u),  A = ∂f/∂x(μ, u),  P⁻ = A P Aᵀ + G(μ) G(μ)ᵀ dt
//! update:   H = ∂h/∂x(μ⁻) (visible rows),  R = diag σ²(μ⁻),  y = z ⊖ h(μ⁻)  (bearings wrapped)
//!           S = H P⁻ Hᵀ + R,  K = P⁻ Hᵀ S⁻¹,  μ = μ⁻ ⊕ K y,
//!           P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ                      (Joseph form)
//! ```
//!
//! The light-dark noise `σ(x)` is evaluated at the predicted mean. The initial belief is the
//! moment match of the (possibly multi-modal) prior, [`GaussianBelief::moment_match`]; the goal
//! probability `P(‖p − p_g‖ ≤ r)` under `N(μ_pos, P_pos)` is integrated numerically
//! ([`GaussianBelief::goal_probability`]).

use super::{ComponentKind, InitialBelief};
use crate::model::{MotionModel, Sensor};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector, Matrix2, SymmetricEigen};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Directions of the angular quadrature in [`GaussianBelief::goal_probability`].
const GOAL_DIRECTIONS: usize = 2048;

/// A Gaussian belief `N(mean, cov)` in state units (m, rad).
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianBelief {
    /// Mean `μ` (the belief's MAP and mean estimate).
    pub mean: Vec<f64>,
    /// Covariance `P` (`n_x × n_x`, symmetric positive semi-definite).
    pub cov: DMatrix<f64>,
}

/// Diagnostics of one [`GaussianBelief::update`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfReport {
    /// Readings that entered the update (`mask` entries that were `true`).
    pub visible: usize,
    /// Normalised innovation squared `yᵀ S⁻¹ y` (χ² with `visible` degrees of freedom when
    /// the filter is consistent); 0 without visible readings.
    pub nis: f64,
}

fn non_finite(quantity: &str, value: f64) -> Error {
    Error::NonFinite {
        quantity: quantity.into(),
        step: 0,
        value,
    }
}

impl GaussianBelief {
    /// The Gaussian with the prior's mean and covariance (moment matching):
    ///
    /// ```text
    /// μ = Σ_k π_k μ_k,   P = Σ_k π_k (P_k + (μ_k − μ)(μ_k − μ)ᵀ)
    /// ```
    ///
    /// with `μ_k, P_k = diag(std²)` for a Gaussian component and `μ_k = (low + high)/2`,
    /// `P_k = diag((high − low)²/12)` for a uniform box; weights are normalised by their sum.
    /// Headings are treated as ordinary coordinates (the shipped priors keep them within a
    /// few degrees of each other).
    ///
    /// ```
    /// use slap::belief::{Component, ComponentKind, GaussianBelief, InitialBelief};
    /// let g = |m: f64| Component { weight: 0.5, kind: ComponentKind::Gaussian { mean: vec![m], std: vec![0.1] } };
    /// let b = GaussianBelief::moment_match(&InitialBelief { components: vec![g(-1.0), g(1.0)] })?;
    /// assert!(b.mean[0].abs() < 1e-15 && (b.cov[(0, 0)] - 1.01).abs() < 1e-12);
    /// # Ok::<(), slap::Error>(())
    /// ```
    ///
    /// # Errors
    /// As [`InitialBelief::validate`].
    pub fn moment_match(prior: &InitialBelief) -> Result<Self> {
        let n = prior.dim();
        prior.validate(n)?;
        let total: f64 = prior.components.iter().map(|c| c.weight).sum();
        let moments: Vec<(f64, DVector<f64>, DVector<f64>)> = prior
            .components
            .iter()
            .map(|c| {
                let (m, v): (Vec<f64>, Vec<f64>) = match &c.kind {
                    ComponentKind::Gaussian { mean, std } => {
                        (mean.clone(), std.iter().map(|s| s * s).collect())
                    }
                    ComponentKind::Uniform { low, high } => (
                        low.iter().zip(high).map(|(l, h)| 0.5 * (l + h)).collect(),
                        low.iter()
                            .zip(high)
                            .map(|(l, h)| (h - l) * (h - l) / 12.0)
                            .collect(),
                    ),
                };
                (c.weight / total, DVector::from_vec(m), DVector::from_vec(v))
            })
            .collect();
        let mut mean = DVector::zeros(n);
        for (w, m, _) in &moments {
            mean += m * *w;
        }
        let mut cov = DMatrix::zeros(n, n);
        for (w, m, v) in &moments {
            let d = m - &mean;
            cov += (DMatrix::from_diagonal(v) + &d * d.transpose()) * *w;
        }
        Ok(Self {
            mean: mean.as_slice().to_vec(),
            cov,
        })
    }

    fn check(&self, n: usize, what: &str) -> Result<()> {
        if self.mean.len() != n || self.cov.shape() != (n, n) {
            return Err(Error::InvalidInput(format!(
                "Gaussian belief of dimension {} (covariance {}×{}) does not fit {what} of state dimension {n}",
                self.mean.len(),
                self.cov.nrows(),
                self.cov.ncols()
            )));
        }
        Ok(())
    }

    /// EKF prediction with control `u` over `dt` seconds (module docs).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] if the sizes do not fit the model or `u`, `dt` are not finite;
    /// [`Error::NonFinite`] (step 0: the filter does not know the loop step) if the predicted
    /// moments are not finite. The belief is unchanged on error.
    pub fn predict(&mut self, model: &dyn MotionModel, u: &[f64], dt: f64) -> Result<()> {
        let (n, nu, nw) = (model.state_dim(), model.control_dim(), model.noise_dim());
        self.check(n, model.name())?;
        if u.len() != nu || u.iter().any(|v| !v.is_finite()) || !(dt.is_finite() && dt >= 0.0) {
            return Err(Error::InvalidInput(format!(
                "EKF predict: control {u:?} (expected {nu} finite components) and dt = {dt} (finite, ≥ 0)"
            )));
        }
        let mut next = vec![0.0; n];
        model.step(&self.mean, u, dt, &mut next);
        model.normalize(&mut next);
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, nu);
        model.jacobians(&self.mean, u, dt, &mut a, &mut b);
        let mut g = DMatrix::zeros(n, nw);
        model.noise_gain(&self.mean, &mut g);
        let p = &a * &self.cov * a.transpose() + &g * g.transpose() * dt;
        let p = symmetrize(p);
        if let Some(v) = next.iter().chain(p.iter()).find(|v| !v.is_finite()) {
            return Err(non_finite("EKF predicted moments", *v));
        }
        self.mean = next;
        self.cov = p;
        Ok(())
    }

    /// EKF measurement update with the readings `z` whose `mask` entry is `true` (module
    /// docs). Without visible readings the belief is unchanged. Readings without landmark
    /// labels are first assigned to landmarks by [`Sensor::associate`] (nearest neighbour);
    /// the readings it leaves unassigned (outside its gate) are not used.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] if `z`/`mask` do not have `sensor.dim_z()` entries, a visible
    /// reading is not finite, or the sizes do not fit the model; [`Error::NonFinite`] (step 0)
    /// if the innovation covariance is not positive definite or the result is not finite.
    /// The belief is unchanged on error.
    pub fn update(
        &mut self,
        model: &dyn MotionModel,
        sensor: &dyn Sensor,
        z: &[f64],
        mask: &[bool],
    ) -> Result<EkfReport> {
        let (n, m) = (model.state_dim(), sensor.dim_z());
        self.check(n, model.name())?;
        if z.len() != m || mask.len() != m {
            return Err(Error::InvalidInput(format!(
                "EKF update: {} readings and {} mask entries, sensor has {m}",
                z.len(),
                mask.len()
            )));
        }
        if let Some(k) = (0..m).find(|&k| mask[k] && !z[k].is_finite()) {
            return Err(Error::InvalidInput(format!(
                "EKF update: visible reading {k} is not finite ({})",
                z[k]
            )));
        }
        // Unlabelled readings: assigned to landmarks first (nearest neighbour).
        let associated = sensor.associate(&self.mean, &self.cov, z, mask);
        let (z, mask) = match &associated {
            Some((z, mask)) => (z.as_slice(), mask.as_slice()),
            None => (z, mask),
        };
        let rows: Vec<usize> = (0..m).filter(|&k| mask[k]).collect();
        if rows.is_empty() {
            return Ok(EkfReport {
                visible: 0,
                nis: 0.0,
            });
        }
        let mut zhat = vec![0.0; m];
        sensor.observe(&self.mean, &mut zhat);
        let mut res = vec![0.0; m];
        sensor.residual(z, &zhat, &mut res);
        let mut std = vec![0.0; m];
        sensor.noise_std(&self.mean, &mut std);
        let mut h_full = DMatrix::zeros(m, n);
        sensor.jacobian(&self.mean, &mut h_full);
        let k = rows.len();
        let h = DMatrix::from_fn(k, n, |r, c| h_full[(rows[r], c)]);
        let y = DVector::from_fn(k, |r, _| res[rows[r]]);
        let r_mat = DMatrix::from_fn(k, k, |a, b| {
            if a == b {
                std[rows[a]] * std[rows[a]]
            } else {
                0.0
            }
        });
        let ph_t = &self.cov * h.transpose();
        let s = symmetrize(&h * &ph_t + &r_mat);
        let chol = s.clone().cholesky().ok_or_else(|| {
            non_finite(
                "EKF innovation covariance (not positive definite)",
                s.determinant(),
            )
        })?;
        // K = P Hᵀ S⁻¹, i.e. S Kᵀ = H P.
        let gain = chol.solve(&ph_t.transpose()).transpose();
        let nis = y.dot(&chol.solve(&y));
        let dx = &gain * &y;
        let mut mean: Vec<f64> = self
            .mean
            .iter()
            .zip(dx.iter())
            .map(|(a, b)| a + b)
            .collect();
        model.normalize(&mut mean);
        let i_kh = DMatrix::identity(n, n) - &gain * &h;
        let p = symmetrize(&i_kh * &self.cov * i_kh.transpose() + &gain * r_mat * gain.transpose());
        if let Some(v) = mean.iter().chain(p.iter()).find(|v| !v.is_finite()) {
            return Err(non_finite("EKF updated moments", *v));
        }
        self.mean = mean;
        self.cov = p;
        Ok(EkfReport { visible: k, nis })
    }

    /// Goal probability `P(b, r, x_g) = P(‖p − p_g‖ ≤ r)` for `p ~ N(μ_pos, P_pos)`, the
    /// position block (`radius` in m).
    ///
    /// With `P_pos = L Lᵀ` (`L = V Λ^½` from the eigen-decomposition, so a singular covariance
    /// is fine) and `p = μ + ρ L d(φ)`, `ρ ≥ 0` Rayleigh-distributed: along each direction
    /// `d(φ)` the disc is an interval `[ρ₁, ρ₂]` of the ray (a quadratic in `ρ`), whose
    /// probability is `exp(−ρ₁²/2) − exp(−ρ₂²/2)` exactly; the average over `φ` uses the
    /// midpoint rule with 2048 directions (error below 1e-5 in the tests, against the closed
    /// form `1 − exp(−r²/2σ²)` of a centred isotropic Gaussian and against sampling).
    ///
    /// # Panics
    /// If the state has fewer than two components.
    pub fn goal_probability(&self, goal_xy: [f64; 2], radius: f64) -> f64 {
        assert!(
            self.mean.len() >= 2,
            "goal probability needs a planar position"
        );
        let pos = Matrix2::new(
            self.cov[(0, 0)],
            self.cov[(0, 1)],
            self.cov[(1, 0)],
            self.cov[(1, 1)],
        );
        if pos.iter().chain(&self.mean[..2]).any(|v| !v.is_finite()) {
            return f64::NAN;
        }
        let eig = SymmetricEigen::new(pos);
        let l =
            eig.eigenvectors * Matrix2::from_diagonal(&eig.eigenvalues.map(|v| v.max(0.0).sqrt()));
        let e = [self.mean[0] - goal_xy[0], self.mean[1] - goal_xy[1]];
        let c = e[0] * e[0] + e[1] * e[1] - radius * radius;
        let mut total = 0.0;
        for j in 0..GOAL_DIRECTIONS {
            let phi = (j as f64 + 0.5) * std::f64::consts::TAU / GOAL_DIRECTIONS as f64;
            let (s, co) = phi.sin_cos();
            let v = [
                l[(0, 0)] * co + l[(0, 1)] * s,
                l[(1, 0)] * co + l[(1, 1)] * s,
            ];
            let a = v[0] * v[0] + v[1] * v[1];
            let b = v[0] * e[0] + v[1] * e[1];
            if a <= f64::MIN_POSITIVE {
                total += if c <= 0.0 { 1.0 } else { 0.0 };
                continue;
            }
            let disc = b * b - a * c;
            if disc < 0.0 {
                continue;
            }
            let root = disc.sqrt();
            let lo = ((-b - root) / a).max(0.0);
            let hi = ((-b + root) / a).max(0.0);
            total += (-0.5 * lo * lo).exp() - (-0.5 * hi * hi).exp();
        }
        (total / GOAL_DIRECTIONS as f64).clamp(0.0, 1.0)
    }

    /// Trace of the position block of `P` (m²).
    pub fn position_variance(&self) -> f64 {
        self.cov[(0, 0)] + self.cov[(1, 1)]
    }

    /// `n` draws `μ + L ξ`, `ξ ~ N(0, I)`, `P = L Lᵀ` (eigen-decomposition), angles wrapped;
    /// for pictures of the belief, not for its computations.
    pub fn sample<R: Rng + ?Sized>(
        &self,
        model: &dyn MotionModel,
        n: usize,
        rng: &mut R,
    ) -> Vec<Vec<f64>> {
        let d = self.mean.len();
        let eig = SymmetricEigen::new(self.cov.clone());
        let l =
            &eig.eigenvectors * DMatrix::from_diagonal(&eig.eigenvalues.map(|v| v.max(0.0).sqrt()));
        (0..n)
            .map(|_| {
                let xi = DVector::from_fn(d, |_, _| StandardNormal.sample(rng));
                let dx = &l * xi;
                let mut x: Vec<f64> = self
                    .mean
                    .iter()
                    .zip(dx.iter())
                    .map(|(a, b)| a + b)
                    .collect();
                model.normalize(&mut x);
                x
            })
            .collect()
    }
}

fn symmetrize(m: DMatrix<f64>) -> DMatrix<f64> {
    (&m + m.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::Component;
    use rand::SeedableRng;

    fn iso(mean: [f64; 2], var: f64) -> GaussianBelief {
        GaussianBelief {
            mean: mean.to_vec(),
            cov: DMatrix::from_diagonal_element(2, 2, var),
        }
    }

    #[test]
    fn goal_probability_matches_the_closed_form_of_a_centred_isotropic_gaussian() {
        for (sigma, r) in [(0.1, 0.15), (1.0, 0.15), (0.01, 0.15), (0.3, 1.0)] {
            let p = iso([2.0, -1.0], sigma * sigma).goal_probability([2.0, -1.0], r);
            let exact = 1.0 - (-r * r / (2.0 * sigma * sigma)).exp();
            assert!((p - exact).abs() < 1e-9, "σ={sigma} r={r}: {p} vs {exact}");
        }
    }

    #[test]
    fn goal_probability_matches_sampling_off_centre_and_correlated() {
        let b = GaussianBelief {
            mean: vec![0.3, -0.1, 0.2],
            cov: DMatrix::from_row_slice(
                3,
                3,
                &[0.04, 0.015, 0.0, 0.015, 0.02, 0.0, 0.0, 0.0, 0.01],
            ),
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let n = 200_000;
        let eig = SymmetricEigen::new(b.cov.clone());
        let l = &eig.eigenvectors * DMatrix::from_diagonal(&eig.eigenvalues.map(f64::sqrt));
        let mut inside = 0usize;
        for _ in 0..n {
            let xi = DVector::from_fn(3, |_, _| StandardNormal.sample(&mut rng));
            let x = DVector::from_column_slice(&b.mean) + &l * xi;
            if (x[0] - 0.1).hypot(x[1] - 0.05) <= 0.2 {
                inside += 1;
            }
        }
        let mc = inside as f64 / n as f64;
        let p = b.goal_probability([0.1, 0.05], 0.2);
        // 5 standard errors of the sampled proportion.
        let se = (mc * (1.0 - mc) / n as f64).sqrt();
        assert!((p - mc).abs() < 5.0 * se, "{p} vs sampled {mc} ± {se}");
        // A singular covariance (a point) is inside or outside.
        let point = iso([1.0, 1.0], 0.0);
        assert_eq!(point.goal_probability([1.0, 1.1], 0.15), 1.0);
        assert_eq!(point.goal_probability([1.0, 1.2], 0.15), 0.0);
    }

    #[test]
    fn moment_match_of_a_mixture_and_a_box() {
        let prior = InitialBelief {
            components: vec![
                Component {
                    weight: 0.25,
                    kind: ComponentKind::Gaussian {
                        mean: vec![0.0, 0.0],
                        std: vec![0.1, 0.2],
                    },
                },
                Component {
                    weight: 0.75,
                    kind: ComponentKind::Uniform {
                        low: vec![1.0, -1.0],
                        high: vec![3.0, 1.0],
                    },
                },
            ],
        };
        let b = GaussianBelief::moment_match(&prior).unwrap();
        // Means 0 and 2 in x: μ = 1.5; P_xx = 0.25·(0.01 + 2.25) + 0.75·(4/12 + 0.25).
        assert!((b.mean[0] - 1.5).abs() < 1e-15 && b.mean[1].abs() < 1e-15);
        let pxx = 0.25 * (0.01 + 2.25) + 0.75 * (4.0 / 12.0 + 0.25);
        let pyy = 0.25 * 0.04 + 0.75 * (4.0 / 12.0);
        assert!((b.cov[(0, 0)] - pxx).abs() < 1e-14);
        assert!((b.cov[(1, 1)] - pyy).abs() < 1e-14);
        assert!(b.cov[(0, 1)].abs() < 1e-15);
        // It agrees with the moments of a large sample of the prior.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let p = prior.sample(100_000, &mut rng).unwrap();
        let model = crate::model::Holonomic2d {
            process_noise: [0.0; 2],
            u_max: 1.0,
        };
        let c = p.covariance(&model);
        assert!(
            (c[(0, 0)] - pxx).abs() < 0.02 * pxx,
            "{} vs {pxx}",
            c[(0, 0)]
        );
        assert!(GaussianBelief::moment_match(&InitialBelief { components: vec![] }).is_err());
    }

    #[test]
    fn size_errors_leave_the_belief_unchanged() {
        let model = crate::model::Holonomic2d {
            process_noise: [0.1; 2],
            u_max: 1.0,
        };
        let mut b = iso([0.0, 0.0], 1.0);
        let before = b.clone();
        assert!(b.predict(&model, &[1.0], 0.1).is_err());
        assert!(b.predict(&model, &[f64::NAN, 0.0], 0.1).is_err());
        assert_eq!(b, before);
    }
}
