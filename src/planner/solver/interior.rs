//! The saturation set `U` as the interior-point method sees it: per step `t` the constraints
//! `c_j(u_t) ≤ 0` and their slacks `s_j = −c_j(u_t) > 0`,
//!
//! ```text
//! ball  ‖u_t‖ ≤ u_max:   c = (‖u_t‖² − u_max²)/2,            ∇c = u_t,   ∇²c = I
//! box   |u_tj| ≤ ω_max:  c_j = u_tj − ω_max, c_{n_u+j} = −u_tj − ω_max,  ∇c = ±e_j, ∇²c = 0
//! ```
//!
//! Every operation of the method on the set (slacks, `∇c_jᵀd`, the barrier's contribution to
//! the Newton matrix, the fraction-to-the-boundary step, the inward push of a guess, the free
//! coordinates of the terminal polish) is a method here, so the two shapes are told apart in
//! one place.

use crate::model::Saturation;

/// Relative inward push of the initial guess away from the saturation boundary.
const BOUND_PUSH: f64 = 1e-2;

/// The saturation set with its interior-point operations (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct InteriorSet {
    sat: Saturation,
}

impl InteriorSet {
    /// The set of a model's saturation.
    pub(crate) fn new(sat: Saturation) -> Self {
        Self { sat }
    }

    /// Number of constraints per step for `nu` controls: 1 (ball) or `2 n_u` (box).
    pub(crate) fn per_step(&self, nu: usize) -> usize {
        match self.sat {
            Saturation::Ball { .. } => 1,
            Saturation::Box { .. } => 2 * nu,
        }
    }

    /// The bound: `u_max` of the ball, `ω_max` of the box.
    pub(crate) fn bound(&self) -> f64 {
        match self.sat {
            Saturation::Ball { radius } => radius,
            Saturation::Box { limit } => limit,
        }
    }

    /// Moves one control strictly inside the set, to at most `1 − BOUND_PUSH` of the bound.
    pub(crate) fn push_inside(&self, ut: &mut [f64]) {
        match self.sat {
            Saturation::Ball { radius } => {
                let nrm = ut.iter().map(|v| v * v).sum::<f64>().sqrt();
                let lim = radius * (1.0 - BOUND_PUSH);
                if nrm > lim {
                    ut.iter_mut().for_each(|v| *v *= lim / nrm);
                }
            }
            Saturation::Box { limit } => {
                let lim = limit * (1.0 - BOUND_PUSH);
                ut.iter_mut().for_each(|v| *v = v.clamp(-lim, lim));
            }
        }
    }

    /// Slacks `s = −c(u_t)` of one step's constraints into `out` (length [`Self::per_step`]).
    #[inline(always)]
    pub(crate) fn slacks(&self, ut: &[f64], out: &mut [f64]) {
        match self.sat {
            Saturation::Ball { radius } => {
                out[0] = 0.5 * (radius * radius - ut.iter().map(|v| v * v).sum::<f64>());
            }
            Saturation::Box { limit } => {
                let nu = ut.len();
                for j in 0..nu {
                    out[j] = limit - ut[j];
                    out[nu + j] = limit + ut[j];
                }
            }
        }
    }

    /// `∇c_jᵀ d` for constraint `j` of one step.
    #[inline(always)]
    pub(crate) fn grad_dot(&self, ut: &[f64], j: usize, d: &[f64]) -> f64 {
        match self.sat {
            Saturation::Ball { .. } => ut.iter().zip(d).map(|(a, b)| a * b).sum(),
            Saturation::Box { .. } => {
                let nu = ut.len();
                if j < nu {
                    d[j]
                } else {
                    -d[j - nu]
                }
            }
        }
    }

    /// Component `i` of `Σ_j z_j ∇c_j(u_t)` added to `g` (the constraints' part of the dual
    /// residual).
    #[inline(always)]
    pub(crate) fn add_multiplier_gradient(&self, ut: &[f64], z: &[f64], i: usize, g: f64) -> f64 {
        match self.sat {
            Saturation::Ball { .. } => g + z[0] * ut[i],
            Saturation::Box { .. } => g + z[i] - z[ut.len() + i],
        }
    }

    /// Adds `Σ_j (z_j ∇²c_j + (z_j/s_j) ∇c_j ∇c_jᵀ)` into `quu` (row-major `n_u × n_u`) and the
    /// barrier gradient `Σ_j (μ/s_j) ∇c_j` into `g`.
    #[inline(always)]
    pub(crate) fn add_barrier_terms(
        &self,
        ut: &[f64],
        z: &[f64],
        s: &[f64],
        mu: f64,
        quu: Option<&mut [f64]>,
        g: &mut [f64],
    ) {
        let nu = ut.len();
        match self.sat {
            Saturation::Ball { .. } => {
                let ratio = z[0] / s[0];
                for i in 0..nu {
                    g[i] += mu / s[0] * ut[i];
                }
                if let Some(q) = quu {
                    for i in 0..nu {
                        q[i * nu + i] += z[0];
                        for j in 0..nu {
                            q[i * nu + j] += ratio * ut[i] * ut[j];
                        }
                    }
                }
            }
            Saturation::Box { .. } => {
                for i in 0..nu {
                    g[i] += mu / s[i] - mu / s[nu + i];
                }
                if let Some(q) = quu {
                    for i in 0..nu {
                        q[i * nu + i] += z[i] / s[i] + z[nu + i] / s[nu + i];
                    }
                }
            }
        }
    }

    /// Largest step `α ≤ 1` along `d` from `u_t` that keeps every slack of the step at least
    /// `(1 − τ)` times its value `s` (fraction to the boundary). For the ball the slack is
    /// quadratic in `α`, `s(α) = s − α u_tᵀd − α²‖d‖²/2`, and the rule is solved exactly.
    pub(crate) fn max_step(&self, ut: &[f64], d: &[f64], s: &[f64], tau: f64) -> f64 {
        let mut alpha_max = 1.0_f64;
        for (j, &s0) in s.iter().enumerate() {
            let a = match self.sat {
                Saturation::Ball { .. } => {
                    let ud: f64 = ut.iter().zip(d).map(|(a, b)| a * b).sum();
                    let dd: f64 = d.iter().map(|v| v * v).sum::<f64>() / 2.0;
                    if dd > 0.0 {
                        (-ud + (ud * ud + 4.0 * dd * tau * s0).sqrt()) / (2.0 * dd)
                    } else {
                        1.0
                    }
                }
                Saturation::Box { .. } => {
                    let ds = -self.grad_dot(ut, j, d);
                    if ds < 0.0 {
                        -tau * s0 / ds
                    } else {
                        1.0
                    }
                }
            };
            alpha_max = alpha_max.min(a);
        }
        alpha_max
    }

    /// Whether coordinate `i` of the control `ut` is free, i.e. strictly inside its bound
    /// (relative margin 1e-9); the terminal polish moves free coordinates only.
    pub(crate) fn is_free(&self, ut: &[f64], i: usize) -> bool {
        match self.sat {
            Saturation::Ball { radius } => {
                ut.iter().map(|v| v * v).sum::<f64>().sqrt() < radius * (1.0 - 1e-9)
            }
            Saturation::Box { limit } => ut[i].abs() < limit * (1.0 - 1e-9),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sets() -> [InteriorSet; 2] {
        [
            InteriorSet::new(Saturation::Ball { radius: 1.5 }),
            InteriorSet::new(Saturation::Box { limit: 2.0 }),
        ]
    }

    /// `grad_dot` and `add_multiplier_gradient` are the derivative of the slacks
    /// (`∇c = −∇s`), checked by central differences.
    #[test]
    fn constraint_gradients_are_the_slack_derivatives() {
        let ut = [0.4, -0.7];
        let d = [0.3, 0.9];
        for set in sets() {
            let m = set.per_step(2);
            let (mut sp, mut sm) = (vec![0.0; m], vec![0.0; m]);
            let h = 1e-6;
            let up: Vec<f64> = ut.iter().zip(&d).map(|(u, d)| u + h * d).collect();
            let um: Vec<f64> = ut.iter().zip(&d).map(|(u, d)| u - h * d).collect();
            set.slacks(&up, &mut sp);
            set.slacks(&um, &mut sm);
            let z: Vec<f64> = (0..m).map(|j| 0.5 + j as f64).collect();
            for j in 0..m {
                let num = -(sp[j] - sm[j]) / (2.0 * h);
                assert!((set.grad_dot(&ut, j, &d) - num).abs() < 1e-8, "{set:?} {j}");
            }
            for i in 0..2 {
                let mut e = [0.0; 2];
                e[i] = 1.0;
                let want: f64 = (0..m).map(|j| z[j] * set.grad_dot(&ut, j, &e)).sum();
                let got = set.add_multiplier_gradient(&ut, &z, i, 0.0);
                assert!((got - want).abs() < 1e-12, "{set:?} {i}: {got} vs {want}");
            }
        }
    }

    /// The fraction-to-the-boundary step keeps every slack at `(1 − τ)` of its value or more,
    /// and is tight (an active constraint reaches exactly that) when it is below 1.
    #[test]
    fn max_step_keeps_the_fraction_to_the_boundary() {
        let tau = 0.99;
        let ut = [0.4, -0.7];
        for set in sets() {
            let m = set.per_step(2);
            let mut s = vec![0.0; m];
            set.slacks(&ut, &mut s);
            for d in [[3.0, 1.0], [-0.1, 0.05], [0.0, -5.0]] {
                let a = set.max_step(&ut, &d, &s, tau);
                let moved: Vec<f64> = ut.iter().zip(&d).map(|(u, d)| u + a * d).collect();
                let mut s1 = vec![0.0; m];
                set.slacks(&moved, &mut s1);
                let worst = s1
                    .iter()
                    .zip(&s)
                    .map(|(a, b)| a - (1.0 - tau) * b)
                    .fold(f64::INFINITY, f64::min);
                assert!(worst >= -1e-12, "{set:?} {d:?}: {worst}");
                if a < 1.0 {
                    assert!(worst <= 1e-9, "{set:?} {d:?}: not tight, {worst}");
                }
            }
        }
    }

    #[test]
    fn a_pushed_guess_is_strictly_inside() {
        for set in sets() {
            let mut ut = [5.0, -4.0];
            set.push_inside(&mut ut);
            let mut s = vec![0.0; set.per_step(2)];
            set.slacks(&ut, &mut s);
            assert!(s.iter().all(|v| *v > 0.0), "{set:?} {s:?}");
            assert!((0..2).all(|i| set.is_free(&ut, i)));
        }
    }
}
