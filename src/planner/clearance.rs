//! The belief clearance: a soft, linearised chance constraint on the body's distance to
//! each barrier ellipse, scaled by the belief's spread along the ellipse's normal
//! (`docs/barrier.md`, "Belief clearance").
//!
//! ```text
//! g(c) = (c − c_e)ᵀ P (c − c_e) − 1,   q = P (c − c_e),   ∇g = 2q
//! δ(c) = g / ‖∇g‖                      (first-order distance to the ellipse, m; inside it,
//!                                       −m_max tanh(−δ/m_max), bounded)
//! n = q / ‖q‖,   σ_n(c) = sqrt(nᵀ S_t n)   (the position spread along the normal)
//! m(c) = softmin_κ(z σ_n, m_max)        (the clearance the belief asks for)
//! cost = w Σ_{t=1}^{K} Σ_balls Σ_e softplus_κ(m − δ)²,   κ = 5 mm
//! ```
//!
//! `δ ≥ z σ_n` is the linearised chance constraint `P(g(c + e) < 0) ≤ Φ(−z)` for a
//! position error `e ~ N(0, S_t)`. It is a penalty, not a constraint: the dense check of
//! every plan stays the paper's (the estimate's body outside the ellipses), so a plan that
//! was feasible without the clearance is feasible with it, and in a passage narrower than
//! the clearance asks for the penalties of both sides keep the path in its middle. The
//! smoothed hinge and cap make the term twice differentiable. The value and gradient are
//! exact ([`clearance`]); the Hessian ([`clearance_hessian`]) is the central difference of
//! the exact gradient (a 2 × 2 block per state: two more gradients), symmetrised.

use super::barrier::BarrierEllipse;
use nalgebra::{Matrix2, Vector2};

/// Constants of the belief clearance (`[planner.clearance]`, `docs/barrier.md`, "Belief
/// clearance"). On by default.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ClearanceSettings {
    /// `z`, the clearance in standard deviations of the spread along the normal; 0 turns it
    /// off (the paper's cost). Default 2.
    pub sigmas: f64,
    /// `w`, the weight of a squared shortfall (cost units per m², per state, ball and
    /// ellipse); 0 turns it off. Default [`CLEARANCE_WEIGHT`].
    pub weight: f64,
    /// `m_max`, the largest clearance asked for (m): a wide or multi-modal belief asks for
    /// this much. Default 0.15 m (the belief margin's `max`).
    pub max: f64,
}

/// Default of [`ClearanceSettings::weight`], measured on BARN and the generated suite
/// (`docs/barrier.md`, "Belief clearance").
pub const CLEARANCE_WEIGHT: f64 = 3000.0;

impl Default for ClearanceSettings {
    fn default() -> Self {
        Self {
            sigmas: 2.0,
            weight: CLEARANCE_WEIGHT,
            max: 0.15,
        }
    }
}

impl ClearanceSettings {
    /// Whether the term is on.
    pub fn is_on(&self) -> bool {
        self.sigmas > 0.0 && self.weight > 0.0 && self.max > 0.0
    }
}

/// The clearance term of one ball centre `c` against `ellipses`, for the position block
/// `s` of `S_t`: its value, with its gradient in `c` added into `grad` when given.
pub(crate) fn clearance<'e, I>(
    c: &Vector2<f64>,
    ellipses: I,
    s: &Matrix2<f64>,
    cs: &ClearanceSettings,
    mut grad: Option<&mut Vector2<f64>>,
) -> f64
where
    I: IntoIterator<Item = &'e BarrierEllipse>,
{
    let mut val = 0.0;
    for be in ellipses {
        val += term(c, be, s, cs, grad.as_deref_mut());
    }
    val
}

/// The Hessian in `c` of [`clearance`]: central differences (step [`HESSIAN_STEP`]) of its
/// exact gradient, symmetrised.
pub(crate) fn clearance_hessian<'e, I>(
    c: &Vector2<f64>,
    ellipses: I,
    s: &Matrix2<f64>,
    cs: &ClearanceSettings,
) -> Matrix2<f64>
where
    I: IntoIterator<Item = &'e BarrierEllipse> + Clone,
{
    let h = HESSIAN_STEP;
    let mut m = Matrix2::zeros();
    for i in 0..2 {
        let (mut a, mut b) = (*c, *c);
        a[i] += h;
        b[i] -= h;
        let (mut ga, mut gb) = (Vector2::zeros(), Vector2::zeros());
        clearance(&a, ellipses.clone(), s, cs, Some(&mut ga));
        clearance(&b, ellipses.clone(), s, cs, Some(&mut gb));
        m.set_column(i, &((ga - gb) / (2.0 * h)));
    }
    (m + m.transpose()) * 0.5
}

/// Step (m) of [`clearance_hessian`]'s differences: 1e-4 and 1e-8 gave the same Newton
/// iterations on `dynamic` (20 seeds).
const HESSIAN_STEP: f64 = 1e-6;

/// The smoothing length `κ` (m) of the shortfall's hinge and of the cap: with them the term
/// is twice differentiable, so the difference Hessian is one (a hinge's Hessian jumps where a
/// shortfall starts).
const SMOOTH: f64 = 0.005;

/// `κ ln(1 + e^{v/κ})` (the smooth `max(0, v)`) and its derivative, the logistic `σ(v/κ)`.
fn softplus(v: f64) -> (f64, f64) {
    let x = v / SMOOTH;
    if x > 30.0 {
        (v, 1.0)
    } else {
        let e = x.exp();
        (SMOOTH * e.ln_1p(), e / (1.0 + e))
    }
}

/// `−κ ln(e^{−a/κ} + e^{−b/κ})` (the smooth `min(a, b)`) and its derivative in `a`.
fn softmin(a: f64, b: f64) -> (f64, f64) {
    let d = (a - b) / SMOOTH;
    let m = a.min(b) - SMOOTH * (-d.abs()).exp().ln_1p();
    (m, 1.0 / (1.0 + d.exp()))
}

/// One ellipse's part of [`clearance`].
fn term(
    c: &Vector2<f64>,
    be: &BarrierEllipse,
    s: &Matrix2<f64>,
    cs: &ClearanceSettings,
    grad: Option<&mut Vector2<f64>>,
) -> f64 {
    let e = &be.ellipse;
    let d = c - e.center;
    let q: Vector2<f64> = e.p * d;
    let qn2 = q.norm_squared();
    if qn2 < 1e-24 {
        return 0.0;
    }
    let qn = qn2.sqrt();
    let g = d.dot(&q) - 1.0;
    let raw = g / (2.0 * qn);
    // Beyond the largest clearance by 20 κ the hinge is below e^{−20} κ: left out.
    if raw >= cs.max + 20.0 * SMOOTH {
        return 0.0;
    }
    // Inside the ellipse the distance saturates at −m_max (−m_max tanh(−δ/m_max)), where the
    // barrier and the dense check take over: δ itself falls as −1/‖q‖ towards the centre,
    // and its gradient as 1/‖q‖².
    let (delta, slope) = if raw < 0.0 {
        let t = (-raw / cs.max).tanh();
        (-cs.max * t, 1.0 - t * t)
    } else {
        (raw, 1.0)
    };
    let sq: Vector2<f64> = s * q;
    let qsq = q.dot(&sq).max(0.0);
    let sigma = (qsq / qn2).sqrt();
    let (m, dm) = softmin(cs.sigmas * sigma, cs.max);
    let (h, dh) = softplus(m - delta);
    if let Some(grad) = grad {
        // ∇δ = q/‖q‖ − g P q / (2‖q‖³)
        let pq: Vector2<f64> = e.p * q;
        let gd = (q / qn - pq * (g / (2.0 * qn2 * qn))) * slope;
        // ∇σ_n² = (2 P S q ‖q‖² − qᵀSq · 2 P q) / ‖q‖⁴,  ∇σ_n = ∇σ_n² / (2σ_n)
        let gm = if sigma <= 0.0 {
            Vector2::zeros()
        } else {
            let psq: Vector2<f64> = e.p * sq;
            let gs2 = (psq * (2.0 * qn2) - pq * (2.0 * qsq)) / (qn2 * qn2);
            gs2 * (dm * cs.sigmas / (2.0 * sigma))
        };
        *grad += (gm - gd) * (2.0 * cs.weight * h * dh);
    }
    cs.weight * h * h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Ellipse;

    fn ellipses() -> Vec<BarrierEllipse> {
        [
            (Matrix2::new(4.0, 0.5, 0.5, 1.0), Vector2::new(0.0, 0.0)),
            (Matrix2::new(25.0, 0.0, 0.0, 9.0), Vector2::new(1.2, 0.4)),
        ]
        .into_iter()
        .map(|(p, c)| BarrierEllipse::new(Ellipse::new(c, p), 4))
        .collect()
    }

    const SETTINGS: ClearanceSettings = ClearanceSettings {
        sigmas: 2.0,
        weight: 50.0,
        max: 0.3,
    };

    fn value(c: &Vector2<f64>, s: &Matrix2<f64>, cs: &ClearanceSettings) -> f64 {
        clearance(c, &ellipses(), s, cs, None)
    }

    fn gradient(c: &Vector2<f64>, s: &Matrix2<f64>, cs: &ClearanceSettings) -> Vector2<f64> {
        let mut g = Vector2::zeros();
        clearance(c, &ellipses(), s, cs, Some(&mut g));
        g
    }

    #[test]
    fn the_gradient_and_hessian_match_finite_differences_with_and_without_the_cap() {
        let s = Matrix2::new(0.01, 0.004, 0.004, 0.02);
        let mut checked = 0;
        for cs in [
            SETTINGS,
            ClearanceSettings {
                max: 0.05,
                ..SETTINGS
            },
        ] {
            for c in [
                Vector2::new(0.62, 0.1),
                Vector2::new(0.1, 1.1),
                Vector2::new(0.9, 0.45),
                Vector2::new(1.2, 0.75),
                Vector2::new(-0.6, -0.3),
                Vector2::new(0.1, 0.2),
                Vector2::new(1.25, 0.42),
            ] {
                let mut g = Vector2::zeros();
                let v = clearance(&c, &ellipses(), &s, &cs, Some(&mut g));
                assert_eq!(
                    v,
                    value(&c, &s, &cs),
                    "the value is the same with a gradient"
                );
                let eps = 1e-7;
                for i in 0..2 {
                    let (mut a, mut b) = (c, c);
                    a[i] += eps;
                    b[i] -= eps;
                    let fd = (value(&a, &s, &cs) - value(&b, &s, &cs)) / (2.0 * eps);
                    assert!(
                        (fd - g[i]).abs() <= 1e-5 * (1.0 + fd.abs()),
                        "at {c:?}, component {i}: analytic {} against {fd}",
                        g[i]
                    );
                }
                // The Hessian against second differences of the value (another route).
                let hm = clearance_hessian(&c, &ellipses(), &s, &cs);
                let e2 = 1e-4;
                for i in 0..2 {
                    for j in 0..2 {
                        let at = |di: f64, dj: f64| {
                            let mut x = c;
                            x[i] += di;
                            x[j] += dj;
                            value(&x, &s, &cs)
                        };
                        let fd = (at(e2, e2) - at(e2, -e2) - at(-e2, e2) + at(-e2, -e2))
                            / (4.0 * e2 * e2);
                        assert!(
                            (fd - hm[(i, j)]).abs() <= 1e-3 * (1.0 + fd.abs()),
                            "at {c:?}, H[{i}][{j}]: {} against {fd}",
                            hm[(i, j)]
                        );
                    }
                }
                assert_eq!(gradient(&c, &s, &cs), g);
                checked += usize::from(v > 0.0);
            }
        }
        assert!(
            checked >= 6,
            "most points lie within the clearance ({checked})"
        );
    }

    #[test]
    fn the_term_vanishes_beyond_the_clearance_and_grows_with_the_spread() {
        let narrow = Matrix2::new(1e-4, 0.0, 0.0, 1e-4);
        let wide = Matrix2::new(0.01, 0.0, 0.0, 0.01);
        // Just outside the first ellipse.
        let c = Vector2::new(0.0, 1.1);
        let far = Vector2::new(-3.0, 3.0);
        assert_eq!(value(&far, &wide, &SETTINGS), 0.0);
        let n = value(&c, &narrow, &SETTINGS);
        let w = value(&c, &wide, &SETTINGS);
        assert!(n < w, "{n} < {w}");
    }
}
