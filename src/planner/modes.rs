//! Mode-aware information (issue 14): the paper's information term split by the modes of the
//! particle belief, and a disambiguation term that rewards plans along which the modes'
//! predicted readings differ. The derivations and the measurements are in
//! `docs/deviations.md` ("Mode-aware information") and `docs/results/discussion.md`.
//!
//! The paper's cost uses one second moment `S_t` about the MAP. For a belief with modes `m`
//! of mass `π_m`, mean `μ_m` and own second moment `S_m`,
//!
//! ```text
//! S_0 = Σ_m π_m [ S_m + (μ_m − x̂)(μ_m − x̂)ᵀ ],
//! ```
//!
//! so the modes' separation enters as spread: with the Lemma 1 weights `W = d² I` the term is
//! `tr(S)·Σ_j ‖x̂ − L_j‖²`, a pull toward the landmarks' centroid whose strength grows with
//! the square of the distance between the modes, and which cannot tell a place where the
//! modes read alike from one where they read differently. The mode-aware term keeps the two
//! parts apart:
//!
//! ```text
//! cost_info(x̂_t) = Σ_m π_m tr(W(x̂_t + δ_m) S̄_t) + (λ_D/λ_I) Σ_{m<n} √(π_m π_n) exp(−Δ(x̂_t + δ_m, x̂_t + δ_n))
//! ```
//!
//! * `δ_m = μ_m ⊖ x̂`: each mode moves with the plan's displacements (the paper's ensemble of
//!   deviations with `Ã = I`, exact for the point robot; for the mecanum base the offsets are
//!   not rotated with the heading);
//! * `S̄_t`: the within-mode second moment `Σ_m π_m S_m`, propagated along the nominal as the
//!   paper's `S_t` (the planner does it: the request's `s0` is `S̄`); each mode's information
//!   weight is evaluated where that mode would be;
//! * `Δ(a, b)` ([`Sensor::reading_discrepancy`]): how differently a robot at `a` and one at
//!   `b` would read — half the squared maximum mean discrepancy of the predicted reading sets
//!   (Gretton et al., "A kernel two-sample test", JMLR 2012), with smooth visibility; for small
//!   differences it is the Bhattacharyya distance `δ²/8` of two equal-variance readings, so
//!   `√(π_m π_n) e^{−Δ}` is the Bhattacharyya bound on the probability of mistaking one mode
//!   for the other from one reading (Kailath 1967). Summed over the horizon it is the
//!   expected number of confused steps, an upper bound (times `K`) of the bound after the
//!   whole plan, `√(π_m π_n) Π_t e^{−Δ_t}`.
//!
//! With one mode the controller keeps the paper's cost unchanged. The term is a smooth
//! function of `x̂_t` alone, so it enters the planner through the information-cost hook of
//! the [`Sensor`] trait ([`ModeAware`] wraps the scenario's sensor); its gradient is exact,
//! its Hessian the exact per-mode information Hessians plus central differences of the exact
//! disambiguation gradient (the trait's provided scheme). Because the visibility is smooth
//! only near the range limit, the term has no gradient far from the landmarks that tell the
//! modes apart: [`disambiguation_waypoints`] proposes initial paths through them, optimised
//! as extra candidates next to the homotopy classes.

use crate::belief::Particles;
use crate::model::{LikelihoodTerms, MotionModel, Sensor, INFO_HESSIAN_STEP};
use nalgebra::DMatrix;
use std::sync::Arc;

/// One mode of a particle belief.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// Its mass `π_m` (the modes' masses sum to 1).
    pub weight: f64,
    /// Its weighted mean `μ_m`.
    pub mean: Vec<f64>,
}

/// The modes of a particle belief and their pooled within-mode second moment.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// Modes, heaviest first.
    pub modes: Vec<Mode>,
    /// `S̄ = Σ_m π_m S_m`, `S_m` the second moment of mode `m`'s particles about `μ_m`.
    pub within: DMatrix<f64>,
}

/// Modes lighter than this share of the mass are dropped (and the rest renormalised).
pub const MIN_MODE_WEIGHT: f64 = 0.02;
/// At most this many modes are kept (the heaviest).
pub const MAX_MODES: usize = 6;

/// The modes of `particles` by weighted leader clustering on the position: particles in
/// order of decreasing weight (ties by index) join the first leader within `radius` (m), or
/// lead a cluster of their own; clusters whose means lie within `radius` of a heavier one
/// are merged into it; clusters below [`MIN_MODE_WEIGHT`] are dropped and at most
/// [`MAX_MODES`] kept. Deterministic, O(N·M). Means and second moments use
/// [`MotionModel::difference`] (headings wrapped) about the leader.
///
/// ```
/// use slap::belief::Particles;
/// use slap::model::Holonomic2d;
/// use slap::planner::find_modes;
/// let model = Holonomic2d { process_noise: [0.0; 2], u_max: 1.0 };
/// let states = vec![0.0, 0.0, 0.1, 0.0, 5.0, 0.0, 5.1, 0.0, 5.0, 0.1];
/// let p = Particles::uniform_weights(2, states)?;
/// let m = find_modes(&p, &model, 1.0);
/// assert_eq!(m.modes.len(), 2);
/// assert!((m.modes[0].weight - 0.6).abs() < 1e-12 && m.modes[0].mean[0] > 5.0);
/// # Ok::<(), slap::Error>(())
/// ```
pub fn find_modes(particles: &Particles, model: &dyn MotionModel, radius: f64) -> Modes {
    let n = particles.dim();
    let w = particles.weights();
    let mut order: Vec<usize> = (0..particles.len()).collect();
    order.sort_by(|&a, &b| w[b].total_cmp(&w[a]).then(a.cmp(&b)));
    let r2 = radius * radius;
    let near = |p: &[f64], q: &[f64]| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) <= r2;
    let mut leaders: Vec<usize> = Vec::new();
    let mut member = vec![0usize; particles.len()];
    for &i in &order {
        let x = particles.state(i);
        match leaders.iter().position(|&l| near(particles.state(l), x)) {
            Some(c) => member[i] = c,
            None => {
                member[i] = leaders.len();
                leaders.push(i);
            }
        }
    }
    // Weighted means about each leader.
    let mut mass = vec![0.0; leaders.len()];
    let mut sum = vec![vec![0.0; n]; leaders.len()];
    let mut d = vec![0.0; n];
    for i in 0..particles.len() {
        let c = member[i];
        model.difference(particles.state(i), particles.state(leaders[c]), &mut d);
        mass[c] += w[i];
        for k in 0..n {
            sum[c][k] += w[i] * d[k];
        }
    }
    let mut means: Vec<Vec<f64>> = leaders
        .iter()
        .enumerate()
        .map(|(c, &l)| {
            let mut m: Vec<f64> = particles.state(l).to_vec();
            if mass[c] > 0.0 {
                for k in 0..n {
                    m[k] += sum[c][k] / mass[c];
                }
            }
            model.normalize(&mut m);
            m
        })
        .collect();
    // Merge clusters whose means are within `radius` of a heavier one.
    let mut by_mass: Vec<usize> = (0..leaders.len()).collect();
    by_mass.sort_by(|&a, &b| mass[b].total_cmp(&mass[a]).then(a.cmp(&b)));
    let mut target: Vec<usize> = (0..leaders.len()).collect();
    let mut kept: Vec<usize> = Vec::new();
    for &c in &by_mass {
        match kept.iter().find(|&&k| near(&means[k], &means[c])) {
            Some(&k) => target[c] = k,
            None => kept.push(c),
        }
    }
    // Recompute the merged clusters' masses and means about their kept leader.
    let mut mass2 = vec![0.0; leaders.len()];
    let mut sum2 = vec![vec![0.0; n]; leaders.len()];
    for i in 0..particles.len() {
        let c = target[member[i]];
        model.difference(particles.state(i), &means[c], &mut d);
        mass2[c] += w[i];
        for k in 0..n {
            sum2[c][k] += w[i] * d[k];
        }
    }
    for &c in &kept {
        if mass2[c] > 0.0 {
            for k in 0..n {
                means[c][k] += sum2[c][k] / mass2[c];
            }
            model.normalize(&mut means[c]);
        }
    }
    let total: f64 = mass2.iter().sum();
    let mut chosen: Vec<usize> = kept
        .into_iter()
        .filter(|&c| total > 0.0 && mass2[c] / total >= MIN_MODE_WEIGHT)
        .collect();
    chosen.sort_by(|&a, &b| mass2[b].total_cmp(&mass2[a]).then(a.cmp(&b)));
    chosen.truncate(MAX_MODES);
    let kept_mass: f64 = chosen.iter().map(|&c| mass2[c]).sum();
    // Pooled within-mode second moment over the kept modes' particles.
    let mut within = DMatrix::zeros(n, n);
    if kept_mass > 0.0 {
        for i in 0..particles.len() {
            let c = target[member[i]];
            if !chosen.contains(&c) {
                continue;
            }
            model.difference(particles.state(i), &means[c], &mut d);
            for r in 0..n {
                for s in 0..n {
                    within[(r, s)] += w[i] / kept_mass * d[r] * d[s];
                }
            }
        }
    }
    Modes {
        modes: chosen
            .iter()
            .map(|&c| Mode {
                weight: mass2[c] / kept_mass,
                mean: means[c].clone(),
            })
            .collect(),
        within,
    }
}

/// The scenario's sensor with the mode-aware information cost (module docs) in place of the
/// paper's: everything but [`Sensor::info_cost`] and [`Sensor::info_hessian`] is the wrapped
/// sensor's.
pub struct ModeAware {
    inner: Arc<dyn Sensor>,
    /// `(π_m, δ_m)` per mode.
    offsets: Vec<(f64, Vec<f64>)>,
    /// `λ_D / λ_I` (the planner multiplies the whole information cost by `λ_I`).
    weight: f64,
}

impl ModeAware {
    /// The mode-aware information of `modes` seen from the MAP `x_hat`, with disambiguation
    /// weight `weight = λ_D/λ_I` (0 switches the disambiguation term off).
    pub fn new(
        inner: Arc<dyn Sensor>,
        modes: &Modes,
        x_hat: &[f64],
        model: &dyn MotionModel,
        weight: f64,
    ) -> Self {
        let offsets = modes
            .modes
            .iter()
            .map(|m| {
                let mut d = vec![0.0; x_hat.len()];
                model.difference(&m.mean, x_hat, &mut d);
                (m.weight, d)
            })
            .collect();
        Self {
            inner,
            offsets,
            weight,
        }
    }

    /// `D(x) = Σ_{m<n} √(π_m π_n) exp(−Δ(x + δ_m, x + δ_n))` and its exact gradient (added
    /// into `grad`): `∇D = −Σ_{m<n} √(π_m π_n) e^{−Δ} (∇_a Δ + ∇_b Δ)`.
    pub fn disambiguation(&self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let n = x.len();
        let mut total = 0.0;
        let mut g = vec![0.0; n];
        let (mut ga, mut gb) = (vec![0.0; n], vec![0.0; n]);
        let shifted = |d: &[f64]| -> Vec<f64> { x.iter().zip(d).map(|(a, b)| a + b).collect() };
        for (i, (pm, dm)) in self.offsets.iter().enumerate() {
            let a = shifted(dm);
            for (pn, dn) in &self.offsets[i + 1..] {
                let b = shifted(dn);
                ga.iter_mut().for_each(|v| *v = 0.0);
                gb.iter_mut().for_each(|v| *v = 0.0);
                let Some(delta) =
                    self.inner
                        .reading_discrepancy(&a, &b, Some(&mut ga), Some(&mut gb))
                else {
                    return 0.0;
                };
                let c = (pm * pn).sqrt() * (-delta).exp();
                total += c;
                for k in 0..n {
                    g[k] -= c * (ga[k] + gb[k]);
                }
            }
        }
        if let Some(out) = grad {
            out.iter_mut().zip(&g).for_each(|(o, v)| *o += v);
        }
        total
    }
}

impl Sensor for ModeAware {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn landmarks(&self) -> Vec<[f64; 2]> {
        self.inner.landmarks()
    }
    fn dim_z(&self) -> usize {
        self.inner.dim_z()
    }
    fn observe(&self, x: &[f64], z: &mut [f64]) {
        self.inner.observe(x, z)
    }
    fn jacobian(&self, x: &[f64], h: &mut DMatrix<f64>) {
        self.inner.jacobian(x, h)
    }
    fn noise_std(&self, x: &[f64], std: &mut [f64]) {
        self.inner.noise_std(x, std)
    }
    fn visible(&self, x: &[f64], mask: &mut [bool]) {
        self.inner.visible(x, mask)
    }
    fn residual(&self, z: &[f64], zhat: &[f64], out: &mut [f64]) {
        self.inner.residual(z, zhat, out)
    }
    fn log_likelihood(
        &self,
        x: &[f64],
        z: &[f64],
        mask: &[bool],
        outlier_probability: f64,
        scratch: &mut [f64],
    ) -> LikelihoodTerms {
        self.inner
            .log_likelihood(x, z, mask, outlier_probability, scratch)
    }
    fn reading_discrepancy(
        &self,
        a: &[f64],
        b: &[f64],
        grad_a: Option<&mut [f64]>,
        grad_b: Option<&mut [f64]>,
    ) -> Option<f64> {
        self.inner.reading_discrepancy(a, b, grad_a, grad_b)
    }

    /// `Σ_m π_m tr(W(x + δ_m) S) + (λ_D/λ_I) D(x)` (module docs), `S` the within-mode moment.
    fn info_cost(&self, x: &[f64], s: &DMatrix<f64>, grad: Option<&mut [f64]>) -> f64 {
        let n = x.len();
        let mut g = vec![0.0; n];
        let mut total = 0.0;
        let mut gm = vec![0.0; n];
        for (pm, dm) in &self.offsets {
            let xm: Vec<f64> = x.iter().zip(dm).map(|(a, b)| a + b).collect();
            gm.iter_mut().for_each(|v| *v = 0.0);
            total += pm * self.inner.info_cost(&xm, s, Some(&mut gm));
            for k in 0..n {
                g[k] += pm * gm[k];
            }
        }
        if self.weight > 0.0 {
            let mut gd = vec![0.0; n];
            total += self.weight * self.disambiguation(x, Some(&mut gd));
            for k in 0..n {
                g[k] += self.weight * gd[k];
            }
        }
        if let Some(out) = grad {
            out.iter_mut().zip(&g).for_each(|(o, v)| *o += v);
        }
        total
    }

    /// The wrapped sensor's Hessians at each mode's position, plus central differences of
    /// the exact disambiguation gradient (relative step [`INFO_HESSIAN_STEP`], symmetrised).
    fn info_hessian(&self, x: &[f64], s: &DMatrix<f64>, hess: &mut [f64]) {
        let n = x.len();
        let mut hm = vec![0.0; n * n];
        for (pm, dm) in &self.offsets {
            let xm: Vec<f64> = x.iter().zip(dm).map(|(a, b)| a + b).collect();
            hm.iter_mut().for_each(|v| *v = 0.0);
            self.inner.info_hessian(&xm, s, &mut hm);
            hess.iter_mut().zip(&hm).for_each(|(h, v)| *h += pm * v);
        }
        if self.weight > 0.0 {
            let mut xp = x.to_vec();
            let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
            for i in 0..n {
                let step = INFO_HESSIAN_STEP * x[i].abs().max(1.0);
                gp.iter_mut().for_each(|v| *v = 0.0);
                gm.iter_mut().for_each(|v| *v = 0.0);
                xp[i] = x[i] + step;
                self.disambiguation(&xp, Some(&mut gp));
                xp[i] = x[i] - step;
                self.disambiguation(&xp, Some(&mut gm));
                xp[i] = x[i];
                for r in 0..n {
                    let d = 0.5 * self.weight * (gp[r] - gm[r]) / (2.0 * step);
                    hess[r * n + i] += d;
                    hess[i * n + r] += d;
                }
            }
        }
    }
}

/// Up to `max` waypoints through which the plan could tell the modes apart: for each landmark
/// `L_j` the point `w_j` at `standoff` (m) from it toward the MAP, kept when the MAP there
/// would lower the confusion `D` of the MAP's own position by at least a fifth and the
/// detour `‖x̂ − w‖ + ‖w − goal‖` is at most `max_length` (m); the shortest detours first.
/// Empty when the sensor has no [`Sensor::reading_discrepancy`].
pub fn disambiguation_waypoints(
    term: &ModeAware,
    x_hat: &[f64],
    goal_xy: [f64; 2],
    standoff: f64,
    max_length: f64,
    max: usize,
) -> Vec<[f64; 2]> {
    let here = term.disambiguation(x_hat, None);
    let mut found: Vec<(f64, f64, [f64; 2])> = term
        .landmarks()
        .iter()
        .filter_map(|l| {
            let (dx, dy) = (x_hat[0] - l[0], x_hat[1] - l[1]);
            let d = dx.hypot(dy).max(1e-9);
            let w = [l[0] + standoff * dx / d, l[1] + standoff * dy / d];
            let mut at = x_hat.to_vec();
            at[0] = w[0];
            at[1] = w[1];
            let confusion = term.disambiguation(&at, None);
            let length = (w[0] - x_hat[0]).hypot(w[1] - x_hat[1])
                + (goal_xy[0] - w[0]).hypot(goal_xy[1] - w[1]);
            (confusion < 0.8 * here && length <= max_length).then_some((confusion, length, w))
        })
        .collect();
    found.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.total_cmp(&b.0)));
    found.into_iter().take(max).map(|(_, _, w)| w).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::check::{check_info_gradient, check_info_hessian};
    use crate::model::{
        Association, Holonomic2d, InfoAggregation, Landmark, LandmarkSensor, Mecanum,
        MecanumGeometry, NoiseGrowth, ReadingKind, Visibility,
    };

    fn corridor_sensor() -> Arc<dyn Sensor> {
        let noise = NoiseGrowth {
            sigma0: 0.02,
            kappa: 0.01,
        };
        Arc::new(LandmarkSensor {
            landmarks: [[1.0, 0.8], [1.8, -0.8], [9.0, 0.8], [9.8, -0.8], [5.0, 0.4]]
                .into_iter()
                .map(|position| Landmark { position })
                .collect(),
            readings: ReadingKind::RangeBearing {
                range: noise,
                bearing: noise,
            },
            visibility: Visibility {
                max_range: Some(1.5),
                field_of_view: None,
            },
            heading_index: None,
            aggregation: InfoAggregation::Sum,
            association: Association::Unlabelled {
                detection_probability: 0.9,
            },
        })
    }

    fn two_modes() -> Modes {
        Modes {
            modes: vec![
                Mode {
                    weight: 0.6,
                    mean: vec![1.4, 0.0],
                },
                Mode {
                    weight: 0.4,
                    mean: vec![9.4, 0.05],
                },
            ],
            within: DMatrix::from_row_slice(2, 2, &[0.02, 0.003, 0.003, 0.015]),
        }
    }

    #[test]
    fn mode_aware_cost_gradient_and_hessian_match_finite_differences() {
        let model = Holonomic2d {
            process_noise: [0.0; 2],
            u_max: 1.0,
        };
        let x_hat = [1.35, 0.02];
        let term = ModeAware::new(corridor_sensor(), &two_modes(), &x_hat, &model, 7.0);
        let s = two_modes().within;
        // Near the middle landmark (where the disambiguation term has a gradient) and away.
        for x in [[4.3, 0.1], [4.9, -0.5], [1.3, 0.2], [5.6, 0.9]] {
            let eg = check_info_gradient(&term, &x, &s);
            let eh = check_info_hessian(&term, &x, &s);
            assert!(eg < 1e-6 && eh < 1e-5, "{x:?}: {eg:e} {eh:e}");
        }
    }

    #[test]
    fn mode_aware_cost_is_the_per_mode_information_without_disambiguation() {
        let model = Holonomic2d {
            process_noise: [0.0; 2],
            u_max: 1.0,
        };
        let sensor = corridor_sensor();
        let modes = two_modes();
        let x_hat = [1.4, 0.0];
        let term = ModeAware::new(sensor.clone(), &modes, &x_hat, &model, 0.0);
        let x = [2.0, 0.3];
        let expected = 0.6 * sensor.info_cost(&[2.0, 0.3], &modes.within, None)
            + 0.4 * sensor.info_cost(&[10.0, 0.35], &modes.within, None);
        assert!((term.info_cost(&x, &modes.within, None) - expected).abs() < 1e-12);
    }

    #[test]
    fn confusion_is_lowest_where_the_modes_read_differently() {
        let model = Holonomic2d {
            process_noise: [0.0; 2],
            u_max: 1.0,
        };
        let x_hat = [1.4, 0.0];
        let term = ModeAware::new(corridor_sensor(), &two_modes(), &x_hat, &model, 1.0);
        let bound = (0.6f64 * 0.4).sqrt();
        // At the aliased end both modes read the same: the full Bhattacharyya bound.
        let at_end = term.disambiguation(&x_hat, None);
        assert!(at_end > 0.9 * bound && at_end <= bound, "{at_end}");
        // At the middle landmark the MAP's mode sees it, the other mode (8 m on) nothing.
        let at_sign = term.disambiguation(&[5.0, 0.0], None);
        assert!(at_sign < 0.7 * bound, "{at_sign}");
        // The waypoint proposed is the one next to the middle landmark.
        let w = disambiguation_waypoints(&term, &x_hat, [0.4, 0.0], 0.3, 20.0, 2);
        assert!(!w.is_empty() && (w[0][0] - 5.0).abs() < 0.4, "{w:?}");
        // Nothing within reach: no waypoint.
        assert!(disambiguation_waypoints(&term, &x_hat, [0.4, 0.0], 0.3, 5.0, 2).is_empty());
    }

    #[test]
    fn modes_of_a_bimodal_cloud_with_headings() {
        let model = Mecanum {
            process_noise: [0.0; 3],
            geometry: MecanumGeometry {
                wheel_radius: 0.05,
                half_length: 0.2,
                half_width: 0.15,
            },
            omega_max: 10.0,
        };
        // Two clusters, the heavier one straddling θ = ±π.
        let mut states = Vec::new();
        let mut weights = Vec::new();
        for i in 0..30 {
            let e = (i as f64 - 15.0) * 0.01;
            states.extend([3.0 + e, 1.0 - e, if i % 2 == 0 { 3.1 } else { -3.1 }]);
            weights.push(2.0);
            states.extend([-2.0 + e, 0.5, 0.2 + e]);
            weights.push(1.0);
        }
        let p = Particles::new(3, states, weights).unwrap();
        let m = find_modes(&p, &model, 0.5);
        assert_eq!(m.modes.len(), 2);
        assert!((m.modes[0].weight - 2.0 / 3.0).abs() < 1e-12);
        assert!(
            (m.modes[0].mean[0] - 2.995).abs() < 1e-9,
            "{:?}",
            m.modes[0].mean
        );
        // The circular mean of ±3.1 is π, not 0.
        assert!(m.modes[0].mean[2].abs() > 3.1, "{:?}", m.modes[0].mean);
        // Within-mode spread: the heading spread of the first mode is 0.0416² (about π).
        assert!(m.within[(0, 0)] < 0.01 && m.within[(2, 2)] < 0.01);
    }
}
