//! Landmark sensors beyond the paper's labelled range-bearing one: range-only beacons,
//! bearing-only landmarks, unlabelled landmarks (readings that do not say which landmark gave
//! them) and a heading-dependent field of view, each with the information weight of the
//! paper's Lemma 1 (SPEC §3). The derivations are in `docs/belief.md` ("Sensors").
//!
//! For landmark `L_j`, `dx = L_x − p_x`, `dy = L_y − p_y`, `d = ‖p − L_j‖`, a reading has a
//! range `d` and/or a bearing `wrap(atan2(dy, dx) − θ)` (`θ = 0` without a heading), with the
//! light-dark noise `σ² = σ_0² + κ d²` of SPEC §1 per component.
//!
//! **Lemma 1 weights.** `W = Hᵀ R H` with `R = d²` for a range row and `R = d⁴` for a bearing
//! row, so that `√R·H` is affine in the position:
//!
//! ```text
//! range:    √R H_r = d·(−dx, −dy, 0)/d          = (p − L, 0)      =: g_rᵀ
//! bearing:  √R H_b = d²·(dy, −dx, −d²)/d²·(…)   = (dy, −dx, −d²)  =: g_bᵀ
//! cost_info(x) = Σ_j [ g_rᵀ S g_r  (if ranges) + g_bᵀ S g_b  (if bearings) ]
//! ```
//!
//! For the point robot the range-only term is `(p − L)ᵀ S (p − L)`: unlike the
//! range-bearing sum (`d² tr S`) it depends on the *shape* of the cloud — it is smallest when
//! the landmark lies along the cloud's narrow axis. The bearing-only term is
//! `(p − L)ᵀ J S Jᵀ (p − L)`, `J` the quarter turn: smallest when the landmark lies along the
//! wide axis. Their sum is the paper's `d² tr S`. Both are convex quadratics in `p` for the
//! point robot (Lemma 1); with a heading the bearing row's `−d²` makes the term quartic.
//!
//! **Unlabelled readings** ([`Association::Unlabelled`]) carry no landmark id. Each landmark
//! within range and field of view (the set `V(x)`, `v = |V(x)|`) is detected with
//! probability `p_D`; the simulated sensor puts the `n` detected landmarks' readings into the
//! first slots, sorted by their first component. The likelihood marginalises over which
//! landmark gave each reading, with a uniform clutter term of probability `ε` (the filter's
//! `outlier_probability`) over the readable space (`[0, max_range] × field of view`), and
//! counts the detections:
//!
//! ```text
//! ln p(Z | x) = Σ_k ln[ (1 − ε) Σ_{j ∈ V(x)} N(z_k; h_j(x), diag σ_j²(x)) + ε/(r_max w_β) ]
//!             + min(n, v) ln p_D + max(0, v − n) ln(1 − p_D)
//! ```
//!
//! This is the detection model `p_D^n (1 − p_D)^{v−n} Σ_σ Π_k N(z_k; h_σ(k))` (sum over the
//! one-to-one assignments `σ` of readings to visible landmarks) with the one-to-one
//! constraint dropped — the usual approximation, `Σ_σ Π_k ≈ Π_k Σ_j` — plus clutter. The
//! count term is the *negative information*: a particle that should see a landmark where
//! nothing was read loses the factor `1 − p_D`. A symmetric layout keeps one mode per
//! aliased position for as long as the readings (and the missing ones) look alike. The EKF
//! associates each reading with its nearest landmark instead ([`Sensor::associate`]) and
//! uses no negative information. The information weight is the labelled one: Lemma 1 has no
//! notion of association.

use super::{
    gaussian_likelihood_terms, gaussian_simulate, labelled_log_likelihood, ln_add_exp, wrap_angle,
    InfoAggregation, Landmark, LikelihoodTerms, NoiseGrowth, Sensor, Visibility, HALF_LN_2PI,
};
use nalgebra::DMatrix;

/// What one landmark's reading holds, with the noise of each component.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ReadingKind {
    /// Range and bearing `(d, β)` (two slots per landmark).
    RangeBearing {
        /// Range noise.
        range: NoiseGrowth,
        /// Bearing noise.
        bearing: NoiseGrowth,
    },
    /// Range only (one slot per landmark): a beacon.
    Range {
        /// Range noise.
        range: NoiseGrowth,
    },
    /// Bearing only (one slot per landmark): a camera without depth.
    Bearing {
        /// Bearing noise.
        bearing: NoiseGrowth,
    },
}

impl ReadingKind {
    /// Slots per landmark (2 for range-bearing, 1 otherwise).
    pub fn per_landmark(&self) -> usize {
        match self {
            ReadingKind::RangeBearing { .. } => 2,
            _ => 1,
        }
    }

    /// The range noise, if the readings have a range.
    pub fn range(&self) -> Option<NoiseGrowth> {
        match *self {
            ReadingKind::RangeBearing { range, .. } | ReadingKind::Range { range } => Some(range),
            ReadingKind::Bearing { .. } => None,
        }
    }

    /// The bearing noise, if the readings have a bearing.
    pub fn bearing(&self) -> Option<NoiseGrowth> {
        match *self {
            ReadingKind::RangeBearing { bearing, .. } | ReadingKind::Bearing { bearing } => {
                Some(bearing)
            }
            ReadingKind::Range { .. } => None,
        }
    }

    /// Slot of the bearing inside a landmark's group.
    fn bearing_slot(&self) -> usize {
        usize::from(self.range().is_some())
    }
}

/// Whether a reading says which landmark it came from.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Association {
    /// Slot group `j` is landmark `j` (the paper's sensor).
    #[default]
    Labelled,
    /// Each landmark within range and field of view is detected with probability
    /// `detection_probability`; the detected landmarks' readings fill the first slot groups,
    /// sorted by their first component, and the likelihood marginalises over the association
    /// (module docs).
    Unlabelled {
        /// `p_D ∈ (0, 1)`: probability that a visible landmark gives a reading.
        detection_probability: f64,
    },
}

/// A landmark sensor: labelled or unlabelled range-only, bearing-only or range-bearing
/// readings, seen within a range and a field of view. Slot group `j` (of
/// [`ReadingKind::per_landmark`] slots, range first) holds landmark `j`'s reading when the
/// readings are labelled.
///
/// ```
/// use slap::model::{Association, InfoAggregation, Landmark, LandmarkSensor, NoiseGrowth, ReadingKind, Sensor, Visibility};
/// let beacons = LandmarkSensor {
///     landmarks: vec![Landmark { position: [0.0, 0.0] }, Landmark { position: [2.0, 0.0] }],
///     readings: ReadingKind::Range { range: NoiseGrowth { sigma0: 0.05, kappa: 0.0 } },
///     visibility: Visibility::default(),
///     heading_index: None,
///     aggregation: InfoAggregation::Sum,
///     association: Association::Labelled,
/// };
/// let (mut up, mut down) = ([0.0; 2], [0.0; 2]);
/// beacons.observe(&[1.0, 0.5], &mut up);
/// beacons.observe(&[1.0, -0.5], &mut down);
/// assert_eq!(up, down); // two beacons cannot tell a point from its mirror image
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct LandmarkSensor {
    /// Landmarks, in slot order when labelled.
    pub landmarks: Vec<Landmark>,
    /// What a reading holds, with its noise.
    pub readings: ReadingKind,
    /// Range limit and field of view (simulation and filter only; the planner's information
    /// cost ignores both, as for `max_range`).
    pub visibility: Visibility,
    /// Index of the heading in the state, if any (bearings and the field of view are relative
    /// to it).
    pub heading_index: Option<usize>,
    /// Landmark aggregation of the information cost.
    pub aggregation: InfoAggregation,
    /// Labelled or unlabelled readings.
    pub association: Association,
}

/// Below this distance (m) to a landmark the derivatives are clamped, as in
/// [`super::RangeBearing`].
const MIN_DISTANCE: f64 = 1e-9;

/// Largest state dimension the information cost's fixed-size buffers hold (validated for
/// the shipped sensors).
pub const MAX_LANDMARK_SENSOR_STATE: usize = 8;

/// The nearest-neighbour gate of [`Sensor::associate`]: the 0.999 quantile of `χ²` with one
/// and two degrees of freedom (a reading farther than this from every landmark is not used).
const NN_GATE: [f64; 2] = [10.827_566_170_662_733, 13.815_510_557_964_274];

impl LandmarkSensor {
    fn per(&self) -> usize {
        self.readings.per_landmark()
    }

    fn heading(&self, x: &[f64]) -> f64 {
        self.heading_index.map_or(0.0, |h| x[h])
    }

    fn offset(&self, x: &[f64], j: usize) -> (f64, f64, f64) {
        let l = self.landmarks[j].position;
        let dx = l[0] - x[0];
        let dy = l[1] - x[1];
        (dx, dy, (dx * dx + dy * dy).sqrt())
    }

    /// Noiseless reading of landmark `j` into `out[..per]`, and whether it is visible.
    fn reading(&self, x: &[f64], j: usize, out: &mut [f64]) -> bool {
        let (dx, dy, d) = self.offset(x, j);
        let beta = wrap_angle(dy.atan2(dx) - self.heading(x));
        if self.readings.range().is_some() {
            out[0] = d;
        }
        if self.readings.bearing().is_some() {
            out[self.readings.bearing_slot()] = beta;
        }
        self.visibility.sees(d, beta)
    }

    /// Noise of landmark `j`'s reading at `x` into `out[..per]`.
    fn std(&self, x: &[f64], j: usize, out: &mut [f64]) {
        let (_, _, d) = self.offset(x, j);
        if let Some(r) = self.readings.range() {
            out[0] = r.std_at(d);
        }
        if let Some(b) = self.readings.bearing() {
            out[self.readings.bearing_slot()] = b.std_at(d);
        }
    }

    /// `out = a ⊖ b` for one group (the bearing wrapped).
    fn group_residual(&self, a: &[f64], b: &[f64], out: &mut [f64]) {
        for c in 0..self.per() {
            out[c] = a[c] - b[c];
        }
        if self.readings.bearing().is_some() {
            let k = self.readings.bearing_slot();
            out[k] = wrap_angle(a[k] - b[k]);
        }
    }

    /// Landmark `j`'s information cost `c_j` (module docs), its gradient added into `grad`
    /// and, when given, its Hessian added into `hess` (`n × n` row-major):
    ///
    /// ```text
    /// c_r = g_rᵀ S g_r,  ∇c_r = 2 J_rᵀ S g_r,  ∇²c_r = 2 J_rᵀ S J_r          (J_r = ∂g_r/∂x)
    /// c_b = g_bᵀ S g_b,  ∇c_b = 2 J_bᵀ S g_b,  ∇²c_b = 2 J_bᵀ S J_b − 4 (S g_b)_θ I_pos
    /// ```
    ///
    /// `∂g_r/∂p = I`; `∂g_b/∂p_x = (0, 1, 2dx)`, `∂g_b/∂p_y = (−1, 0, 2dy)` (the `θ` entry only
    /// with a heading, whose `−d²` has the Hessian `−2 I_pos`). No `g` depends on `θ`.
    fn landmark_terms(
        &self,
        x: &[f64],
        s: &DMatrix<f64>,
        j: usize,
        grad: &mut [f64],
        hess: Option<&mut [f64]>,
    ) -> f64 {
        let n = x.len();
        let (dx, dy, d) = self.offset(x, j);
        // Rows g and their position derivatives (columns ∂g/∂p_x, ∂g/∂p_y).
        let mut rows: [(
            [f64; MAX_LANDMARK_SENSOR_STATE],
            [[f64; MAX_LANDMARK_SENSOR_STATE]; 2],
        ); 2] = [(
            [0.0; MAX_LANDMARK_SENSOR_STATE],
            [[0.0; MAX_LANDMARK_SENSOR_STATE]; 2],
        ); 2];
        let mut count = 0;
        if self.readings.range().is_some() {
            let (g, jac) = &mut rows[count];
            g[0] = -dx;
            g[1] = -dy;
            jac[0][0] = 1.0;
            jac[1][1] = 1.0;
            count += 1;
        }
        let mut theta_weight = 0.0;
        if self.readings.bearing().is_some() {
            let (g, jac) = &mut rows[count];
            g[0] = dy;
            g[1] = -dx;
            jac[0][1] = 1.0;
            jac[1][0] = -1.0;
            if let Some(h) = self.heading_index {
                g[h] = -d * d;
                jac[0][h] = 2.0 * dx;
                jac[1][h] = 2.0 * dy;
                theta_weight = (0..n).map(|c| s[(h, c)] * g[c]).sum();
            }
            count += 1;
        }
        let mut cost = 0.0;
        for (g, jac) in &rows[..count] {
            let mut sg = [0.0; MAX_LANDMARK_SENSOR_STATE];
            for r in 0..n {
                sg[r] = (0..n).map(|c| s[(r, c)] * g[c]).sum();
            }
            cost += (0..n).map(|i| g[i] * sg[i]).sum::<f64>();
            for a in 0..2 {
                grad[a] += 2.0 * (0..n).map(|k| jac[a][k] * sg[k]).sum::<f64>();
            }
        }
        if let Some(hess) = hess {
            for (_, jac) in &rows[..count] {
                for a in 0..2 {
                    for b in 0..2 {
                        let mut v = 0.0;
                        for k in 0..n {
                            for l in 0..n {
                                v += jac[a][k] * s[(k, l)] * jac[b][l];
                            }
                        }
                        hess[a * n + b] += 2.0 * v;
                    }
                }
            }
            hess[0] -= 4.0 * theta_weight;
            hess[n + 1] -= 4.0 * theta_weight;
        }
        cost
    }

    /// Per-landmark costs, gradients and (optionally) Hessians, combined by the aggregation.
    fn aggregate(
        &self,
        x: &[f64],
        s: &DMatrix<f64>,
        grad: Option<&mut [f64]>,
        hess: Option<&mut [f64]>,
    ) -> f64 {
        let n = x.len();
        let nl = self.landmarks.len();
        match self.aggregation {
            InfoAggregation::Sum => {
                let mut g = [0.0; MAX_LANDMARK_SENSOR_STATE];
                let mut total = 0.0;
                let mut hess = hess;
                for j in 0..nl {
                    total += self.landmark_terms(x, s, j, &mut g, hess.as_deref_mut());
                }
                if let Some(out) = grad {
                    out.iter_mut().zip(&g[..n]).for_each(|(o, v)| *o += v);
                }
                total
            }
            // No landmark, no information to gain: 0, as the sum over none (the softmin of
            // no costs is +∞; see `RangeBearing::info_cost`).
            InfoAggregation::Softmin { .. } if nl == 0 => 0.0,
            InfoAggregation::Softmin { temperature: tau } => {
                // softmin(c) = c_min − τ ln Σ exp(−(c_j − c_min)/τ), weights π_j ∝ exp(−c_j/τ):
                // ∇ = Σ π_j ∇c_j, ∇² = Σ π_j (∇²c_j − ∇c_j ∇c_jᵀ/τ) + ∇ ∇ᵀ/τ.
                let mut costs = Vec::with_capacity(nl);
                let mut grads = Vec::with_capacity(nl);
                let mut hessians = Vec::with_capacity(if hess.is_some() { nl } else { 0 });
                for j in 0..nl {
                    let mut gj = [0.0; MAX_LANDMARK_SENSOR_STATE];
                    if hess.is_some() {
                        let mut hj = vec![0.0; n * n];
                        costs.push(self.landmark_terms(x, s, j, &mut gj, Some(&mut hj)));
                        hessians.push(hj);
                    } else {
                        costs.push(self.landmark_terms(x, s, j, &mut gj, None));
                    }
                    grads.push(gj);
                }
                let cmin = costs.iter().copied().fold(f64::INFINITY, f64::min);
                let mut pi: Vec<f64> = costs.iter().map(|c| (-(c - cmin) / tau).exp()).collect();
                let z: f64 = pi.iter().sum();
                pi.iter_mut().for_each(|p| *p /= z);
                let mut g = [0.0; MAX_LANDMARK_SENSOR_STATE];
                for (p, gj) in pi.iter().zip(&grads) {
                    for i in 0..n {
                        g[i] += p * gj[i];
                    }
                }
                if let Some(hess) = hess {
                    for ((p, gj), hj) in pi.iter().zip(&grads).zip(&hessians) {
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
                if let Some(out) = grad {
                    out.iter_mut().zip(&g[..n]).for_each(|(o, v)| *o += v);
                }
                cmin - tau * z.ln()
            }
        }
    }

    /// `ln` of the clutter density over one reading's visible components: uniform over
    /// `[0, max_range]` (range) and the field of view (bearing).
    fn ln_clutter(&self, range: bool, bearing: bool) -> f64 {
        let mut v = 0.0;
        if range {
            v -= self.visibility.max_range.unwrap_or(f64::INFINITY).ln();
        }
        if bearing {
            v -= self.visibility.bearing_width().ln();
        }
        v
    }

    /// The unlabelled likelihood (module docs): per visible reading, the mixture over the
    /// landmarks visible from `x` plus clutter.
    fn unlabelled_log_likelihood(
        &self,
        x: &[f64],
        z: &[f64],
        mask: &[bool],
        eps: f64,
        p_detect: f64,
        scratch: &mut [f64],
    ) -> LikelihoodTerms {
        let per = self.per();
        let nl = self.landmarks.len();
        let m = per * nl;
        let (zhat, rest) = scratch.split_at_mut(m);
        let (std, rest) = rest.split_at_mut(m);
        let seen = &mut rest[..nl];
        let mut visible = 0usize;
        for j in 0..nl {
            let v = self.reading(x, j, &mut zhat[j * per..(j + 1) * per]);
            self.std(x, j, &mut std[j * per..(j + 1) * per]);
            seen[j] = if v { 1.0 } else { 0.0 };
            visible += usize::from(v);
        }
        let (ln_in, ln_out) = ((1.0 - eps).ln(), eps.ln());
        let mut res = [0.0; 2];
        let (mut ll, mut chi2, mut inliers, mut readings) = (0.0, 0.0, 0, 0usize);
        for k in 0..nl {
            let group = k * per..(k + 1) * per;
            if !mask[group.clone()].iter().all(|&v| v) {
                continue;
            }
            readings += 1;
            let zk = &z[group];
            // Online log-sum-exp over the visible landmarks; best χ² over all (visible first).
            let (mut lse_max, mut lse_sum) = (f64::NEG_INFINITY, 0.0);
            let (mut best_visible, mut best_any) = (f64::INFINITY, f64::INFINITY);
            for j in 0..nl {
                self.group_residual(zk, &zhat[j * per..(j + 1) * per], &mut res);
                let (mut c2, mut log_norm) = (0.0, 0.0);
                for c in 0..per {
                    let sd = std[j * per + c];
                    let e = res[c] / sd;
                    c2 += e * e;
                    log_norm += sd.ln() + HALF_LN_2PI;
                }
                best_any = best_any.min(c2);
                if seen[j] == 0.0 {
                    continue;
                }
                best_visible = best_visible.min(c2);
                let a = -0.5 * c2 - log_norm;
                if a > lse_max {
                    lse_sum = lse_sum * (lse_max - a).exp() + 1.0;
                    lse_max = a;
                } else {
                    lse_sum += (a - lse_max).exp();
                }
            }
            let ln_mix = if visible == 0 {
                f64::NEG_INFINITY
            } else {
                lse_max + lse_sum.ln()
            };
            chi2 += if visible == 0 { best_any } else { best_visible };
            if eps == 0.0 {
                ll += ln_mix;
            } else {
                let inlier = ln_in + ln_mix;
                let clutter = ln_out
                    + self.ln_clutter(
                        self.readings.range().is_some(),
                        self.readings.bearing().is_some(),
                    );
                if inlier > clutter {
                    inliers += 1;
                }
                ll += ln_add_exp(inlier, clutter);
            }
        }
        // Detections and misses: min(n, v) ln p_D + max(0, v − n) ln(1 − p_D).
        let detected = readings.min(visible);
        if detected > 0 {
            ll += detected as f64 * p_detect.ln();
        }
        if visible > readings {
            ll += (visible - readings) as f64 * (1.0 - p_detect).ln();
        }
        LikelihoodTerms {
            log_likelihood: ll,
            chi2,
            inliers,
        }
    }
}

/// The parts of a landmark sensor [`LandmarkView::discrepancy`] reads (shared by
/// [`LandmarkSensor`] and [`super::RangeBearing`]).
pub(crate) struct LandmarkView<'a> {
    pub landmarks: &'a [Landmark],
    pub readings: ReadingKind,
    pub visibility: Visibility,
    pub heading_index: Option<usize>,
    pub labelled: bool,
}

/// Width of the logistic edge of the smooth visibility, as a fraction of `max_range`.
const VISIBILITY_EDGE_RANGE: f64 = 0.1;
/// Width of the logistic edge of the smooth field of view (rad).
const VISIBILITY_EDGE_ANGLE: f64 = 0.1;

/// One landmark's predicted reading at a state, with derivatives: `h` (its components),
/// `dh[c][k] = ∂h_c/∂x_k`, the smooth visibility `v ∈ (0, 1]` and `∇v`.
struct Predicted {
    h: [f64; 2],
    dh: [[f64; MAX_LANDMARK_SENSOR_STATE]; 2],
    v: f64,
    dv: [f64; MAX_LANDMARK_SENSOR_STATE],
}

fn logistic(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

impl LandmarkView<'_> {
    fn predict(&self, x: &[f64], j: usize) -> Predicted {
        let n = x.len();
        let l = self.landmarks[j].position;
        let (dx, dy) = (l[0] - x[0], l[1] - x[1]);
        let d = (dx * dx + dy * dy).sqrt().max(MIN_DISTANCE);
        let th = self.heading_index.map_or(0.0, |h| x[h]);
        let beta = wrap_angle(dy.atan2(dx) - th);
        let mut dd = [0.0; MAX_LANDMARK_SENSOR_STATE];
        let mut db = [0.0; MAX_LANDMARK_SENSOR_STATE];
        dd[0] = -dx / d;
        dd[1] = -dy / d;
        db[0] = dy / (d * d);
        db[1] = -dx / (d * d);
        if let Some(h) = self.heading_index {
            db[h] = -1.0;
        }
        let mut p = Predicted {
            h: [0.0; 2],
            dh: [[0.0; MAX_LANDMARK_SENSOR_STATE]; 2],
            v: 1.0,
            dv: [0.0; MAX_LANDMARK_SENSOR_STATE],
        };
        let mut c = 0;
        if self.readings.range().is_some() {
            p.h[c] = d;
            p.dh[c] = dd;
            c += 1;
        }
        if self.readings.bearing().is_some() {
            p.h[c] = beta;
            p.dh[c] = db;
        }
        // v = s((r − d)/w_r) · s((f/2 − |β|)/w_β), s the logistic function.
        let (mut vr, mut dvr) = (1.0, [0.0; MAX_LANDMARK_SENSOR_STATE]);
        if let Some(r) = self.visibility.max_range {
            let w = VISIBILITY_EDGE_RANGE * r;
            vr = logistic((r - d) / w);
            for k in 0..n {
                dvr[k] = vr * (1.0 - vr) * (-dd[k] / w);
            }
        }
        let (mut vf, mut dvf) = (1.0, [0.0; MAX_LANDMARK_SENSOR_STATE]);
        if let Some(f) = self.visibility.field_of_view {
            let w = VISIBILITY_EDGE_ANGLE;
            vf = logistic((0.5 * f - beta.abs()) / w);
            for k in 0..n {
                dvf[k] = vf * (1.0 - vf) * (-beta.signum() * db[k] / w);
            }
        }
        p.v = vr * vf;
        for k in 0..n {
            p.dv[k] = dvr[k] * vf + vr * dvf[k];
        }
        p
    }

    /// Kernel widths `ℓ_c = 2 σ_c(d_ref)`, `d_ref = max_range / 2` (1 m without a limit).
    fn widths(&self) -> [f64; 2] {
        let d_ref = self.visibility.max_range.map_or(1.0, |r| 0.5 * r);
        let mut w = [1.0; 2];
        let mut c = 0;
        if let Some(r) = self.readings.range() {
            w[c] = 2.0 * r.std_at(d_ref);
            c += 1;
        }
        if let Some(b) = self.readings.bearing() {
            w[c] = 2.0 * b.std_at(d_ref);
        }
        w
    }

    /// `k(p, q) = exp(−½ Σ_c ((p_c ⊖ q_c)/ℓ_c)²)` and `∂k/∂p_c` (`∂k/∂q_c = −∂k/∂p_c`).
    fn kernel(&self, p: &[f64; 2], q: &[f64; 2], w: &[f64; 2]) -> (f64, [f64; 2]) {
        let per = self.readings.per_landmark();
        let bearing_slot = self
            .readings
            .bearing()
            .map(|_| self.readings.bearing_slot());
        let mut e = [0.0; 2];
        let mut q2 = 0.0;
        for c in 0..per {
            let diff = if Some(c) == bearing_slot {
                wrap_angle(p[c] - q[c])
            } else {
                p[c] - q[c]
            };
            e[c] = diff / (w[c] * w[c]);
            q2 += diff * diff / (w[c] * w[c]);
        }
        let k = (-0.5 * q2).exp();
        (k, [-k * e[0], -k * e[1]])
    }

    /// `Δ(a, b) = ½ MMD²` of the predicted reading sets (docs/belief.md):
    ///
    /// ```text
    /// unlabelled:  MMD² = Σ_{j,l} [ v_j^a v_l^a k(h_j^a, h_l^a) + v_j^b v_l^b k(h_j^b, h_l^b)
    ///                              − 2 v_j^a v_l^b k(h_j^a, h_l^b) ]
    /// labelled:    MMD² = Σ_j ω_j (2 − 2 k(h_j^a, h_j^b)),   ω_j = ½ (v_j^a + v_j^b)
    /// ```
    ///
    /// with the smooth visibility `v` and the Gaussian kernel `k` of width `2σ(d_ref)`. For
    /// readings that differ by `δ` standard deviations (`δ` small) `Δ ≈ δ²/8`, the
    /// Bhattacharyya distance of two equal-variance Gaussian readings; a landmark seen from
    /// one state only, or read completely differently, adds up to 1. The gradients are
    /// exact and added into `grad_a`, `grad_b`.
    pub(crate) fn discrepancy(
        &self,
        a: &[f64],
        b: &[f64],
        grad_a: Option<&mut [f64]>,
        grad_b: Option<&mut [f64]>,
    ) -> f64 {
        let n = a.len();
        let nl = self.landmarks.len();
        let per = self.readings.per_landmark();
        let w = self.widths();
        let pa: Vec<Predicted> = (0..nl).map(|j| self.predict(a, j)).collect();
        let pb: Vec<Predicted> = (0..nl).map(|j| self.predict(b, j)).collect();
        let mut ga = [0.0; MAX_LANDMARK_SENSOR_STATE];
        let mut gb = [0.0; MAX_LANDMARK_SENSOR_STATE];
        let mut mmd = 0.0;
        // One kernel term c·v_p v_q k(h_p, h_q) with its gradient into gp (state of p) and
        // gq (state of q); p and q may be the same state (then both go into one gradient).
        let mut term = |c: f64, p: &Predicted, q: &Predicted, gp: &mut [f64], gq: &mut [f64]| {
            let (k, dk) = self.kernel(&p.h, &q.h, &w);
            mmd += c * p.v * q.v * k;
            for i in 0..n {
                let dhp: f64 = (0..per).map(|cc| dk[cc] * p.dh[cc][i]).sum();
                let dhq: f64 = (0..per).map(|cc| -dk[cc] * q.dh[cc][i]).sum();
                gp[i] += c * (p.dv[i] * q.v * k + p.v * q.v * dhp);
                gq[i] += c * (p.v * q.dv[i] * k + p.v * q.v * dhq);
            }
        };
        if self.labelled {
            for j in 0..nl {
                let (p, q) = (&pa[j], &pb[j]);
                let (k, dk) = self.kernel(&p.h, &q.h, &w);
                let omega = 0.5 * (p.v + q.v);
                mmd += omega * (2.0 - 2.0 * k);
                for i in 0..n {
                    let dhp: f64 = (0..per).map(|cc| dk[cc] * p.dh[cc][i]).sum();
                    let dhq: f64 = (0..per).map(|cc| -dk[cc] * q.dh[cc][i]).sum();
                    ga[i] += 0.5 * p.dv[i] * (2.0 - 2.0 * k) - 2.0 * omega * dhp;
                    gb[i] += 0.5 * q.dv[i] * (2.0 - 2.0 * k) - 2.0 * omega * dhq;
                }
            }
        } else {
            for j in 0..nl {
                for l in 0..nl {
                    let (mut g1, mut g2) = (
                        [0.0; MAX_LANDMARK_SENSOR_STATE],
                        [0.0; MAX_LANDMARK_SENSOR_STATE],
                    );
                    term(1.0, &pa[j], &pa[l], &mut g1, &mut g2);
                    for i in 0..n {
                        ga[i] += g1[i] + g2[i];
                    }
                    let (mut g1, mut g2) = (
                        [0.0; MAX_LANDMARK_SENSOR_STATE],
                        [0.0; MAX_LANDMARK_SENSOR_STATE],
                    );
                    term(1.0, &pb[j], &pb[l], &mut g1, &mut g2);
                    for i in 0..n {
                        gb[i] += g1[i] + g2[i];
                    }
                    let (mut g1, mut g2) = (
                        [0.0; MAX_LANDMARK_SENSOR_STATE],
                        [0.0; MAX_LANDMARK_SENSOR_STATE],
                    );
                    term(-2.0, &pa[j], &pb[l], &mut g1, &mut g2);
                    for i in 0..n {
                        ga[i] += g1[i];
                        gb[i] += g2[i];
                    }
                }
            }
        }
        if let Some(g) = grad_a {
            g.iter_mut().zip(&ga[..n]).for_each(|(o, v)| *o += 0.5 * v);
        }
        if let Some(g) = grad_b {
            g.iter_mut().zip(&gb[..n]).for_each(|(o, v)| *o += 0.5 * v);
        }
        0.5 * mmd
    }
}

impl Sensor for LandmarkSensor {
    fn name(&self) -> &str {
        match (self.association, self.readings) {
            (Association::Unlabelled { .. }, _) => "unlabelled",
            (_, ReadingKind::RangeBearing { .. }) => "range_bearing",
            (_, ReadingKind::Range { .. }) => "range_only",
            (_, ReadingKind::Bearing { .. }) => "bearing_only",
        }
    }

    fn landmarks(&self) -> Vec<[f64; 2]> {
        self.landmarks.iter().map(|l| l.position).collect()
    }

    fn dim_z(&self) -> usize {
        self.per() * self.landmarks.len()
    }

    /// The labelled readings `h_j(x)` in landmark order (also for unlabelled sensors: it is
    /// the model the likelihood mixes over and the EKF linearises after association).
    fn observe(&self, x: &[f64], z: &mut [f64]) {
        let per = self.per();
        for j in 0..self.landmarks.len() {
            self.reading(x, j, &mut z[j * per..(j + 1) * per]);
        }
    }

    /// Range row `−(dx, dy)/d`, bearing row `(dy, −dx)/d²` and `−1` for the heading.
    fn jacobian(&self, x: &[f64], h: &mut DMatrix<f64>) {
        h.fill(0.0);
        let per = self.per();
        for j in 0..self.landmarks.len() {
            let (dx, dy, d) = self.offset(x, j);
            let d = d.max(MIN_DISTANCE);
            if self.readings.range().is_some() {
                h[(j * per, 0)] = -dx / d;
                h[(j * per, 1)] = -dy / d;
            }
            if self.readings.bearing().is_some() {
                let r = j * per + self.readings.bearing_slot();
                h[(r, 0)] = dy / (d * d);
                h[(r, 1)] = -dx / (d * d);
                if let Some(k) = self.heading_index {
                    h[(r, k)] = -1.0;
                }
            }
        }
    }

    fn noise_std(&self, x: &[f64], std: &mut [f64]) {
        let per = self.per();
        for j in 0..self.landmarks.len() {
            self.std(x, j, &mut std[j * per..(j + 1) * per]);
        }
    }

    /// Labelled: landmark `j`'s slots when it is within range and field of view. Unlabelled:
    /// the first `|V(x)|` slot groups (where [`Sensor::simulate`] puts the readings).
    fn visible(&self, x: &[f64], mask: &mut [bool]) {
        let per = self.per();
        let mut buf = [0.0; 2];
        let seen: Vec<bool> = (0..self.landmarks.len())
            .map(|j| self.reading(x, j, &mut buf))
            .collect();
        match self.association {
            Association::Labelled => {
                for (j, v) in seen.iter().enumerate() {
                    mask[j * per..(j + 1) * per].fill(*v);
                }
            }
            Association::Unlabelled { .. } => {
                let count = seen.iter().filter(|v| **v).count();
                mask.fill(false);
                mask[..count * per].fill(true);
            }
        }
    }

    fn residual(&self, z: &[f64], zhat: &[f64], out: &mut [f64]) {
        let per = self.per();
        for j in 0..self.landmarks.len() {
            let g = j * per..(j + 1) * per;
            self.group_residual(&z[g.clone()], &zhat[g.clone()], &mut out[g]);
        }
    }

    /// Labelled: the provided Gaussian terms. Unlabelled: the terms under the best
    /// association (each visible reading with the landmark of smallest `χ²`, visible ones
    /// first), which is what the depletion test reads.
    fn likelihood_terms(
        &self,
        x: &[f64],
        z: &[f64],
        mask: &[bool],
        scratch: &mut [f64],
    ) -> (f64, f64) {
        if self.association == Association::Labelled {
            return gaussian_likelihood_terms(self, x, z, mask, scratch);
        }
        let per = self.per();
        let nl = self.landmarks.len();
        let (mut buf, mut sd, mut res) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        let seen: Vec<bool> = (0..nl).map(|j| self.reading(x, j, &mut buf)).collect();
        let any = seen.iter().any(|v| *v);
        let (mut chi2, mut log_norm) = (0.0, 0.0);
        for k in 0..nl {
            let group = k * per..(k + 1) * per;
            if !mask[group.clone()].iter().all(|&v| v) {
                continue;
            }
            let mut best = (f64::INFINITY, 0.0);
            for j in (0..nl).filter(|&j| seen[j] || !any) {
                self.reading(x, j, &mut buf);
                self.std(x, j, &mut sd);
                self.group_residual(&z[group.clone()], &buf, &mut res);
                let c2: f64 = (0..per).map(|c| (res[c] / sd[c]).powi(2)).sum();
                if c2 < best.0 {
                    best = (c2, (0..per).map(|c| sd[c].ln() + HALF_LN_2PI).sum());
                }
            }
            chi2 += best.0;
            log_norm += best.1;
        }
        (chi2, log_norm)
    }

    fn log_likelihood(
        &self,
        x: &[f64],
        z: &[f64],
        mask: &[bool],
        outlier_probability: f64,
        scratch: &mut [f64],
    ) -> LikelihoodTerms {
        match self.association {
            Association::Labelled => {
                labelled_log_likelihood(self, x, z, mask, outlier_probability, scratch)
            }
            Association::Unlabelled {
                detection_probability,
            } => self.unlabelled_log_likelihood(
                x,
                z,
                mask,
                outlier_probability,
                detection_probability,
                scratch,
            ),
        }
    }

    /// Labelled: the provided Gaussian simulation. Unlabelled: the same draws (one per slot,
    /// in landmark order), then one uniform per landmark (visible or not, in landmark order)
    /// for its detection with probability `p_D`; the detected visible landmarks' readings go
    /// to the first slot groups, sorted by their first component (range, or bearing for
    /// bearing-only), so the slot says nothing about the landmark.
    fn simulate(&self, x: &[f64], rng: &mut dyn rand::Rng, z: &mut [f64], mask: &mut [bool]) {
        let Association::Unlabelled {
            detection_probability,
        } = self.association
        else {
            return gaussian_simulate(self, x, rng, z, mask);
        };
        let per = self.per();
        let nl = self.landmarks.len();
        let labelled = LandmarkSensor {
            association: Association::Labelled,
            ..self.clone()
        };
        let mut zl = vec![0.0; z.len()];
        let mut ml = vec![false; mask.len()];
        gaussian_simulate(&labelled, x, rng, &mut zl, &mut ml);
        let detected: Vec<bool> = (0..nl)
            .map(|j| {
                let u: f64 = rand::RngExt::random(&mut *rng);
                ml[j * per] && u < detection_probability
            })
            .collect();
        let mut groups: Vec<&[f64]> = (0..nl)
            .filter(|&j| detected[j])
            .map(|j| &zl[j * per..(j + 1) * per])
            .collect();
        groups.sort_by(|a, b| a[0].total_cmp(&b[0]));
        z.fill(0.0);
        mask.fill(false);
        for (k, g) in groups.iter().enumerate() {
            z[k * per..(k + 1) * per].copy_from_slice(g);
            mask[k * per..(k + 1) * per].fill(true);
        }
    }

    /// Unlabelled: greedy nearest-neighbour association at the EKF's mean `x` and covariance
    /// `cov`. For each visible reading `k` and landmark `j`, the innovation
    /// `y = z_k ⊖ h_j(x)`, `S = H_j P H_jᵀ + diag σ_j²(x)` and `d² = yᵀ S⁻¹ y`; pairs are
    /// taken in increasing `d²`, each reading and each landmark at most once, and only within
    /// the gate `d² ≤ χ²_{per, 0.999}`. The output is labelled (landmark order); readings left
    /// over are dropped. Labelled: `None`.
    fn associate(
        &self,
        x: &[f64],
        cov: &DMatrix<f64>,
        z: &[f64],
        mask: &[bool],
    ) -> Option<(Vec<f64>, Vec<bool>)> {
        if self.association == Association::Labelled {
            return None;
        }
        let per = self.per();
        let nl = self.landmarks.len();
        let n = x.len();
        let mut zhat = vec![0.0; per * nl];
        let mut std = vec![0.0; per * nl];
        self.observe(x, &mut zhat);
        self.noise_std(x, &mut std);
        let mut h = DMatrix::zeros(per * nl, n);
        self.jacobian(x, &mut h);
        // S_j⁻¹ per landmark (1×1 or 2×2).
        let inverses: Vec<Option<DMatrix<f64>>> = (0..nl)
            .map(|j| {
                let hj = h.rows(j * per, per);
                let mut s = hj * cov * hj.transpose();
                for c in 0..per {
                    s[(c, c)] += std[j * per + c] * std[j * per + c];
                }
                s.try_inverse()
            })
            .collect();
        let mut pairs = Vec::new();
        let mut res = [0.0; 2];
        for k in 0..nl {
            let group = k * per..(k + 1) * per;
            if !mask[group.clone()].iter().all(|&v| v) {
                continue;
            }
            for (j, inv) in inverses.iter().enumerate() {
                let Some(inv) = inv else { continue };
                self.group_residual(&z[group.clone()], &zhat[j * per..(j + 1) * per], &mut res);
                let mut d2 = 0.0;
                for a in 0..per {
                    for b in 0..per {
                        d2 += res[a] * inv[(a, b)] * res[b];
                    }
                }
                if d2.is_finite() && d2 <= NN_GATE[per - 1] {
                    pairs.push((d2, k, j));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut used_k, mut used_j) = (vec![false; nl], vec![false; nl]);
        let mut out = vec![0.0; per * nl];
        let mut out_mask = vec![false; per * nl];
        for (_, k, j) in pairs {
            if used_k[k] || used_j[j] {
                continue;
            }
            used_k[k] = true;
            used_j[j] = true;
            out[j * per..(j + 1) * per].copy_from_slice(&z[k * per..(k + 1) * per]);
            out_mask[j * per..(j + 1) * per].fill(true);
        }
        Some((out, out_mask))
    }

    fn reading_discrepancy(
        &self,
        a: &[f64],
        b: &[f64],
        grad_a: Option<&mut [f64]>,
        grad_b: Option<&mut [f64]>,
    ) -> Option<f64> {
        let view = LandmarkView {
            landmarks: &self.landmarks,
            readings: self.readings,
            visibility: self.visibility,
            heading_index: self.heading_index,
            labelled: self.association == Association::Labelled,
        };
        Some(view.discrepancy(a, b, grad_a, grad_b))
    }

    fn info_cost(&self, x: &[f64], s: &DMatrix<f64>, grad: Option<&mut [f64]>) -> f64 {
        self.aggregate(x, s, grad, None)
    }

    /// Analytic (see `landmark_terms`), aggregated like the cost.
    fn info_hessian(&self, x: &[f64], s: &DMatrix<f64>, hess: &mut [f64]) {
        self.aggregate(x, s, None, Some(hess));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::check::{check_info_gradient, check_info_hessian, check_sensor_jacobian};
    use crate::model::RangeBearing;
    use rand::SeedableRng;

    const UNLABELLED: Association = Association::Unlabelled {
        detection_probability: 0.9,
    };

    const NOISE: NoiseGrowth = NoiseGrowth {
        sigma0: 0.02,
        kappa: 0.01,
    };

    fn landmarks() -> Vec<Landmark> {
        [[2.6, 0.2], [1.8, -0.8], [-0.5, 1.1]]
            .into_iter()
            .map(|position| Landmark { position })
            .collect()
    }

    fn sensor(
        readings: ReadingKind,
        heading: Option<usize>,
        association: Association,
    ) -> LandmarkSensor {
        LandmarkSensor {
            landmarks: landmarks(),
            readings,
            visibility: Visibility::default(),
            heading_index: heading,
            aggregation: InfoAggregation::Sum,
            association,
        }
    }

    fn all_readings() -> [ReadingKind; 3] {
        [
            ReadingKind::RangeBearing {
                range: NOISE,
                bearing: NOISE,
            },
            ReadingKind::Range { range: NOISE },
            ReadingKind::Bearing { bearing: NOISE },
        ]
    }

    fn moment(n: usize) -> DMatrix<f64> {
        let full = [0.13, -0.07, 0.01, -0.07, 0.08, 0.02, 0.01, 0.02, 0.05];
        DMatrix::from_fn(n, n, |r, c| full[r * 3 + c])
    }

    #[test]
    fn with_no_landmark_the_information_term_is_zero_in_either_aggregation() {
        for agg in [
            InfoAggregation::Sum,
            InfoAggregation::Softmin { temperature: 0.05 },
        ] {
            let mut s = sensor(all_readings()[0], None, Association::Labelled);
            s.aggregation = agg;
            s.landmarks.clear();
            let (x, m) = ([0.3, 0.4], moment(2));
            let mut grad = [0.0; 2];
            assert_eq!(s.info_cost(&x, &m, Some(&mut grad)), 0.0, "{agg:?}");
            assert_eq!(grad, [0.0; 2], "{agg:?}");
            let mut hess = [0.0; 4];
            s.info_hessian(&x, &m, &mut hess);
            assert_eq!(hess, [0.0; 4], "{agg:?}");
        }
    }

    #[test]
    fn jacobians_information_gradients_and_hessians_match_finite_differences() {
        for readings in all_readings() {
            for association in [Association::Labelled, UNLABELLED] {
                for agg in [
                    InfoAggregation::Sum,
                    InfoAggregation::Softmin { temperature: 0.05 },
                ] {
                    for (heading, x) in [
                        (None, vec![0.3, 0.4]),
                        (None, vec![2.1, -0.3]),
                        (Some(2), vec![0.3, 0.4, 1.0]),
                        (Some(2), vec![1.7, 0.9, -2.5]),
                    ] {
                        let mut s = sensor(readings, heading, association);
                        s.aggregation = agg;
                        let m = moment(x.len());
                        let what = format!("{readings:?} {association:?} {agg:?} at {x:?}");
                        assert!(check_sensor_jacobian(&s, &x) < 1e-7, "H: {what}");
                        assert!(check_info_gradient(&s, &x, &m) < 1e-6, "∇: {what}");
                        assert!(check_info_hessian(&s, &x, &m) < 1e-6, "∇²: {what}");
                    }
                }
            }
        }
    }

    #[test]
    fn weight_is_h_transpose_r_h_with_the_lemma_1_design() {
        // tr(W S) with W = Hᵀ R H, R = d² (range rows), d⁴ (bearing rows), from the Jacobian.
        for readings in all_readings() {
            let s = sensor(readings, Some(2), Association::Labelled);
            let x = [0.4, 0.9, -0.3];
            let nz = s.dim_z();
            let mut h = DMatrix::zeros(nz, 3);
            s.jacobian(&x, &mut h);
            let mut r = DMatrix::zeros(nz, nz);
            let per = readings.per_landmark();
            for j in 0..3 {
                let (_, _, d) = s.offset(&x, j);
                if readings.range().is_some() {
                    r[(j * per, j * per)] = d * d;
                }
                if readings.bearing().is_some() {
                    let k = j * per + readings.bearing_slot();
                    r[(k, k)] = d.powi(4);
                }
            }
            let m = moment(3);
            let expected = (h.transpose() * r * &h * &m).trace();
            let got = s.info_cost(&x, &m, None);
            assert!(
                (got - expected).abs() < 1e-10 * expected.abs(),
                "{readings:?}"
            );
        }
    }

    #[test]
    fn range_and_bearing_weights_add_up_to_the_papers_range_bearing_cost() {
        let rb = RangeBearing {
            landmarks: landmarks(),
            range: NOISE,
            bearing: NOISE,
            max_range: None,
            heading_index: Some(2),
            aggregation: InfoAggregation::Sum,
        };
        let x = [0.4, -0.2, 0.7];
        let m = moment(3);
        let [both, range, bearing] =
            all_readings().map(|r| sensor(r, Some(2), Association::Labelled));
        let (mut g_rb, mut g_both) = ([0.0; 3], [0.0; 3]);
        let c_rb = rb.info_cost(&x, &m, Some(&mut g_rb));
        let c_both = both.info_cost(&x, &m, Some(&mut g_both));
        assert!((c_rb - c_both).abs() < 1e-12 * c_rb);
        assert!(
            (c_rb - range.info_cost(&x, &m, None) - bearing.info_cost(&x, &m, None)).abs()
                < 1e-12 * c_rb
        );
        let (mut h_rb, mut h_both) = ([0.0; 9], [0.0; 9]);
        rb.info_hessian(&x, &m, &mut h_rb);
        both.info_hessian(&x, &m, &mut h_both);
        for i in 0..3 {
            assert!((g_rb[i] - g_both[i]).abs() < 1e-12 * c_rb);
        }
        for i in 0..9 {
            assert!((h_rb[i] - h_both[i]).abs() < 1e-12 * c_rb, "{i}");
        }
        // Point robot, range only: (p − L)ᵀ S (p − L) summed over landmarks.
        let s = sensor(
            ReadingKind::Range { range: NOISE },
            None,
            Association::Labelled,
        );
        let m2 = moment(2);
        let p = [0.4, -0.2];
        let expected: f64 = landmarks()
            .iter()
            .map(|l| {
                let v = [p[0] - l.position[0], p[1] - l.position[1]];
                v[0] * (m2[(0, 0)] * v[0] + m2[(0, 1)] * v[1])
                    + v[1] * (m2[(1, 0)] * v[0] + m2[(1, 1)] * v[1])
            })
            .sum();
        assert!((s.info_cost(&p, &m2, None) - expected).abs() < 1e-12);
    }

    #[test]
    fn labelled_range_bearing_reads_like_the_papers_sensor() {
        // The same readings, noise, likelihood and simulated draws as RangeBearing.
        let rb = RangeBearing {
            landmarks: landmarks(),
            range: NOISE,
            bearing: NOISE,
            max_range: Some(2.0),
            heading_index: Some(2),
            aggregation: InfoAggregation::Sum,
        };
        let mut ls = sensor(all_readings()[0], Some(2), Association::Labelled);
        ls.visibility.max_range = Some(2.0);
        let x = [0.9, 0.1, 0.4];
        let (mut a, mut b) = (vec![0.0; 6], vec![0.0; 6]);
        let (mut ma, mut mb) = (vec![false; 6], vec![false; 6]);
        rb.simulate(
            &x,
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(3),
            &mut a,
            &mut ma,
        );
        ls.simulate(
            &x,
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(3),
            &mut b,
            &mut mb,
        );
        assert_eq!(a, b);
        assert_eq!(ma, mb);
        let mut scratch = [0.0; 18];
        for eps in [0.0, 0.1] {
            let p = [1.0, 0.0, 0.3];
            let ta = rb.log_likelihood(&p, &a, &ma, eps, &mut scratch);
            let tb = ls.log_likelihood(&p, &a, &ma, eps, &mut scratch);
            assert!(
                (ta.log_likelihood - tb.log_likelihood).abs() < 1e-12 && ta.inliers == tb.inliers
            );
        }
    }

    #[test]
    fn field_of_view_follows_the_heading() {
        let mut s = sensor(all_readings()[0], Some(2), Association::Labelled);
        s.visibility.field_of_view = Some(std::f64::consts::FRAC_PI_2);
        let mut mask = [false; 6];
        // Facing +x from the origin: (2.6, 0.2) and (1.8, −0.8) are within ±45°, (−0.5, 1.1) is not.
        s.visible(&[0.0, 0.0, 0.0], &mut mask);
        assert_eq!(mask, [true, true, true, true, false, false]);
        // Facing +y: only (−0.5, 1.1) (bearing 24° from the heading).
        s.visible(&[0.0, 0.0, std::f64::consts::FRAC_PI_2], &mut mask);
        assert_eq!(mask, [false, false, false, false, true, true]);
    }

    #[test]
    fn unlabelled_readings_are_sorted_and_carry_no_slot_identity() {
        // Every visible landmark detected (p_D = 1) for this check of the slots.
        let certain = Association::Unlabelled {
            detection_probability: 1.0,
        };
        let mut s = sensor(all_readings()[0], None, certain);
        s.visibility.max_range = Some(1.7);
        let x = [1.0, 0.0];
        let (mut z, mut mask) = (vec![9.0; 6], vec![true; 6]);
        s.simulate(
            &x,
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(1),
            &mut z,
            &mut mask,
        );
        // Within 1.7 m of (1, 0): (2.6, 0.2) at 1.61 m and (1.8, −0.8) at 1.13 m; nearer first.
        assert_eq!(mask, [true, true, true, true, false, false]);
        assert!(
            (z[0] - 1.131).abs() < 0.1 && (z[2] - 1.612).abs() < 0.1,
            "{z:?}"
        );
        assert_eq!(&z[4..], &[0.0, 0.0]);
        let mut vis = [false; 6];
        s.visible(&x, &mut vis);
        assert_eq!(vis.to_vec(), mask);
    }

    /// A row of identical-looking beacons 1 m apart, unlabelled, seen within 0.6 m.
    fn aliased_row() -> LandmarkSensor {
        LandmarkSensor {
            landmarks: (0..4)
                .map(|i| Landmark {
                    position: [i as f64, 0.0],
                })
                .collect(),
            readings: ReadingKind::RangeBearing {
                range: NoiseGrowth {
                    sigma0: 0.02,
                    kappa: 0.0,
                },
                bearing: NoiseGrowth {
                    sigma0: 0.02,
                    kappa: 0.0,
                },
            },
            visibility: Visibility {
                max_range: Some(0.6),
                field_of_view: None,
            },
            heading_index: None,
            aggregation: InfoAggregation::Sum,
            association: UNLABELLED,
        }
    }

    #[test]
    fn unlabelled_likelihood_is_the_mixture_over_visible_landmarks() {
        let s = aliased_row();
        // A reading 0.3 m below some beacon: positions 0.3 m below each beacon explain it
        // equally well; the unlabelled likelihood is the same at all four.
        let z = [
            0.3,
            std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        let mask = [true, true, false, false, false, false, false, false];
        let mut scratch = vec![0.0; 24];
        let at = |x: [f64; 2], eps: f64, scratch: &mut [f64]| {
            s.log_likelihood(&x, &z, &mask, eps, scratch)
        };
        let l0 = at([0.0, -0.3], 0.0, &mut scratch);
        for i in 1..4 {
            let li = at([i as f64, -0.3], 0.0, &mut scratch);
            assert!((li.log_likelihood - l0.log_likelihood).abs() < 1e-12, "{i}");
        }
        // The value: one visible landmark, the Gaussian density of the reading, detected.
        let sd: f64 = 0.02;
        let expected = -2.0 * (sd.ln() + HALF_LN_2PI) + 0.9f64.ln();
        assert!((l0.log_likelihood - expected).abs() < 1e-9 && l0.chi2 < 1e-20);
        // Between two beacons: nothing visible, zero likelihood without clutter; with clutter
        // ε the uniform density over [0, 0.6] × (−π, π].
        assert_eq!(
            at([0.5, -0.5], 0.0, &mut scratch).log_likelihood,
            f64::NEG_INFINITY
        );
        let c = at([0.5, -0.5], 0.1, &mut scratch);
        let clutter = (0.1 / (0.6 * std::f64::consts::TAU)).ln();
        assert!((c.log_likelihood - clutter).abs() < 1e-12 && c.inliers == 0);
        // At a point that sees two beacons: the sum of their densities, one detection and
        // one miss.
        let mut wide = aliased_row();
        wide.visibility.max_range = Some(1.5);
        let x = [0.5, -0.3];
        let l = wide
            .log_likelihood(&x, &z, &mask, 0.0, &mut scratch)
            .log_likelihood;
        let mut zhat = [0.0; 8];
        let mut std = [0.0; 8];
        wide.observe(&x, &mut zhat);
        wide.noise_std(&x, &mut std);
        let ln_density = |j: usize| {
            let mut r = [0.0; 2];
            wide.group_residual(&z[..2], &zhat[2 * j..2 * j + 2], &mut r);
            (0..2)
                .map(|c| {
                    let sd = std[2 * j + c];
                    -0.5 * (r[c] / sd).powi(2) - sd.ln() - HALF_LN_2PI
                })
                .sum::<f64>()
        };
        // From (0.5, −0.3) the beacons at x = 0 and 1 are within 1.5 m, x = 2 is 1.53 m away:
        // ln(p_0 + p_1) + ln p_D + ln(1 − p_D).
        let expected = ln_add_exp(ln_density(0), ln_density(1)) + 0.9f64.ln() + 0.1f64.ln();
        assert!((l - expected).abs() < 1e-9, "{l} vs {expected}");
    }

    #[test]
    fn a_missing_reading_is_negative_information() {
        // Nothing read: a particle that should see a beacon loses the factor 1 − p_D against
        // one that sees none (no clutter, no readings).
        let s = aliased_row();
        let (z, mask) = ([0.0; 8], [false; 8]);
        let mut scratch = vec![0.0; 24];
        let near = s.log_likelihood(&[0.0, -0.3], &z, &mask, 0.0, &mut scratch);
        let dark = s.log_likelihood(&[0.5, -0.5], &z, &mask, 0.0, &mut scratch);
        assert_eq!(dark.log_likelihood, 0.0);
        assert!((near.log_likelihood - 0.1f64.ln()).abs() < 1e-15);
        // The simulated sensor detects a visible beacon with probability p_D.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let (mut zs, mut ms) = ([0.0; 8], [false; 8]);
        let n = 4000;
        let hits = (0..n)
            .filter(|_| {
                s.simulate(&[0.0, -0.3], &mut rng, &mut zs, &mut ms);
                ms[0]
            })
            .count();
        let p = hits as f64 / n as f64;
        assert!((p - 0.9).abs() < 5.0 * (0.09f64 / n as f64).sqrt(), "{p}");
    }

    #[test]
    fn nearest_neighbour_association_picks_the_landmark_the_mean_predicts() {
        let s = aliased_row();
        // The EKF believes it is 0.3 m below beacon 2; a reading 0.3 m straight up.
        let z = [
            0.3,
            std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        let mask = [true, true, false, false, false, false, false, false];
        let cov = DMatrix::from_diagonal_element(2, 2, 0.01);
        let (out, out_mask) = s.associate(&[2.05, -0.3], &cov, &z, &mask).unwrap();
        assert_eq!(
            out_mask,
            vec![false, false, false, false, true, true, false, false]
        );
        assert_eq!(&out[4..6], &z[..2]);
        // Far from every landmark's prediction (a confident belief 0.5 m off): gated out.
        let cov = DMatrix::from_diagonal_element(2, 2, 1e-6);
        let (_, out_mask) = s.associate(&[2.5, -0.3], &cov, &z, &mask).unwrap();
        assert!(out_mask.iter().all(|m| !m));
        assert!(sensor(all_readings()[0], None, Association::Labelled)
            .associate(&[0.0, 0.0], &cov, &[0.0; 6], &[true; 6])
            .is_none());
    }

    /// Central differences of `reading_discrepancy` in `a` and `b` against its gradients.
    fn discrepancy_gradient_error(s: &dyn Sensor, a: &[f64], b: &[f64]) -> f64 {
        let n = a.len();
        let (mut ga, mut gb) = (vec![0.0; n], vec![0.0; n]);
        s.reading_discrepancy(a, b, Some(&mut ga), Some(&mut gb))
            .unwrap();
        let h = 1e-6;
        let f = |a: &[f64], b: &[f64]| s.reading_discrepancy(a, b, None, None).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..n {
            let (mut ap, mut am, mut bp, mut bm) = (a.to_vec(), a.to_vec(), b.to_vec(), b.to_vec());
            ap[k] += h;
            am[k] -= h;
            bp[k] += h;
            bm[k] -= h;
            let na = (f(&ap, b) - f(&am, b)) / (2.0 * h);
            let nb = (f(a, &bp) - f(a, &bm)) / (2.0 * h);
            worst = worst.max((na - ga[k]).abs()).max((nb - gb[k]).abs());
        }
        worst
    }

    #[test]
    fn reading_discrepancy_gradients_match_finite_differences() {
        for readings in all_readings() {
            for association in [Association::Labelled, UNLABELLED] {
                for (heading, fov, a, b) in [
                    (None, None, vec![0.3, 0.4], vec![1.1, -0.2]),
                    (None, None, vec![2.0, 0.1], vec![2.3, -0.6]),
                    (
                        Some(2),
                        Some(2.0),
                        vec![0.3, 0.4, 0.2],
                        vec![1.1, -0.2, -0.4],
                    ),
                    (
                        Some(2),
                        Some(1.5),
                        vec![1.7, 0.9, 2.5],
                        vec![1.2, 0.3, -2.9],
                    ),
                ] {
                    let mut s = sensor(readings, heading, association);
                    s.visibility = Visibility {
                        max_range: Some(1.6),
                        field_of_view: fov,
                    };
                    let e = discrepancy_gradient_error(&s, &a, &b);
                    assert!(e < 1e-6, "{readings:?} {association:?} {a:?} {b:?}: {e:e}");
                }
            }
        }
        let rb = RangeBearing {
            landmarks: landmarks(),
            range: NOISE,
            bearing: NOISE,
            max_range: Some(1.6),
            heading_index: None,
            aggregation: InfoAggregation::Sum,
        };
        assert!(discrepancy_gradient_error(&rb, &[0.3, 0.4], &[1.1, -0.2]) < 1e-6);
    }

    #[test]
    fn reading_discrepancy_sees_what_tells_modes_apart() {
        // Range-only beacons on the x-axis: a point and its mirror image read alike.
        let beacons = LandmarkSensor {
            landmarks: vec![
                Landmark {
                    position: [0.0, 0.0],
                },
                Landmark {
                    position: [2.0, 0.0],
                },
            ],
            readings: ReadingKind::Range { range: NOISE },
            visibility: Visibility::default(),
            heading_index: None,
            aggregation: InfoAggregation::Sum,
            association: Association::Labelled,
        };
        let d = |a: [f64; 2], b: [f64; 2]| beacons.reading_discrepancy(&a, &b, None, None).unwrap();
        assert!(d([0.7, 0.5], [0.7, -0.5]) < 1e-12);
        // Moved together off the mirror line (the same displacement): told apart.
        assert!(d([0.7, 1.0], [0.7, -0.0]) > 0.5);
        // Small differences: the Bhattacharyya distance δ²/8 of two readings δ = 0.2
        // standard deviations apart (σ at the reference distance 1 m without a range limit).
        let one = LandmarkSensor {
            landmarks: vec![Landmark {
                position: [0.0, 0.0],
            }],
            ..beacons.clone()
        };
        let sigma = NOISE.std_at(1.0);
        let v = one
            .reading_discrepancy(&[1.0, 0.0], &[1.0 + 0.2 * sigma, 0.0], None, None)
            .unwrap();
        assert!((v - 0.04 / 8.0).abs() < 0.01 * 0.005, "{v}");
        let s = aliased_row();
        let dd = |a: [f64; 2], b: [f64; 2]| s.reading_discrepancy(&a, &b, None, None).unwrap();
        // Aliased positions (one beacon apart, each seeing one beacon): the same readings, but
        // for the logistic tails of the beacons beyond the range limit.
        assert!(dd([0.0, -0.3], [1.0, -0.3]) < 2e-3);
        // One sees a beacon, the other nothing: about ½ (one landmark, visibility 1 vs 0).
        let v = dd([0.0, -0.3], [0.5, -0.55]);
        assert!((0.35..0.55).contains(&v), "{v}");
        // Identical states: zero.
        assert!(dd([0.3, -0.2], [0.3, -0.2]).abs() < 1e-12);
    }

    #[test]
    fn names() {
        let [a, b, c] =
            all_readings().map(|r| sensor(r, None, Association::Labelled).name().to_string());
        assert_eq!(
            [a.as_str(), b.as_str(), c.as_str()],
            ["range_bearing", "range_only", "bearing_only"]
        );
        assert_eq!(
            sensor(all_readings()[1], None, UNLABELLED).name(),
            "unlabelled"
        );
    }
}
