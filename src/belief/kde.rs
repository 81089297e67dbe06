//! MAP estimate `x̂ = argmax b(x)` as the particle of highest weighted kernel density
//! estimate (SPEC §2): Gaussian kernel, Silverman's bandwidth (Silverman 1986, eq. 4.14),
//! evaluated exactly (O(N²)) or on a grid (linear binning and separable convolution,
//! O(N·2^{n_x} + G)), whichever a cost model predicts is faster for the cloud at hand.

use super::Particles;
use crate::model::MotionModel;

/// Cells per bandwidth of the binned grid along each axis (grid spacing `δ = h/3`) unless
/// the cell budget forces a coarser grid.
const CELLS_PER_BANDWIDTH: f64 = 3.0;
/// Largest number of grid cells `G` (2¹⁷ ≈ 362² in 2-D, 50³ in 3-D; 1 MiB of f64).
const GRID_CELL_BUDGET: usize = 1 << 17;
/// Largest number of multiply-adds of the grid convolution, `G·Σ_k (2·taps_k + 1)`
/// (≈ 3 ms at the cost model's rate; a 3-D cloud of 10⁵ particles fits it unchanged).
const GRID_WORK_BUDGET: usize = 4_000_000;
/// The kernel is truncated at this many bandwidths (its tail beyond is `< e^{−8}`).
const KERNEL_CUTOFF: f64 = 4.0;
/// Exact evaluation skips pairs whose kernel value `exp(−q/2)` is below `e^{−40}`.
const EXACT_SKIP_Q: f64 = 80.0;

/// Cost model of [`KdeEvaluation::Auto`], in nanoseconds on the machine it was calibrated
/// on (`examples/kde_scan.rs`, `docs/performance.md`; only the ratios matter): one pair of
/// the exact evaluation per state component (difference, quadratic form, `exp`, two
/// updates: ≈ 20 ns in 2-D, 30–38 ns in 3-D) ...
const COST_PAIR_NS_PER_DIM: f64 = 10.0;
/// ... one particle of the binned evaluation (its difference from the mean, locating it,
/// binning and interpolating over its `2^{n_a}` corners) ...
const COST_POINT_NS: f64 = 200.0;
/// ... and one multiply-add of the grid convolution (`G` cells times the kernel's
/// `2·taps + 1` coefficients, per axis).
const COST_TAP_NS: f64 = 0.8;

/// How [`kde_map_index`] evaluates the density at the particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KdeEvaluation {
    /// Every pair of particles, O(N²): the reference.
    Exact,
    /// Linear binning on a grid, separable Gaussian convolution, multilinear interpolation
    /// back to the particles: O(N·2^{n_x} + G·taps). Grid spacing `δ ≤ h/3` (coarser only
    /// when the 2¹⁷-cell budget binds); the grid kernel is narrowed by the binning smear
    /// (`δ²/3` of variance), so densities agree with the exact ones to about 1%.
    Binned,
    /// Whichever of [`Exact`](Self::Exact) and [`Binned`](Self::Binned) a cost model
    /// predicts is faster for this cloud: exact when
    /// `c_pair·n_x·N(N−1)/2 ≤ c_point·N + c_tap·G·Σ_k (2·taps_k + 1)`, with the
    /// grid `G` and kernel widths `taps_k` the binned evaluation would use. Both sides grow
    /// with `N`, so the time of the cheaper one does too (the MAP estimate's time is
    /// monotone in `N`, where a fixed switch on `N` made it jump down). What
    /// [`map_estimate`] uses.
    Auto,
}

impl KdeEvaluation {
    /// The evaluation [`kde_map_index`] runs for `self` on `particles`: `self` unless it is
    /// [`Auto`](Self::Auto), which becomes [`Exact`](Self::Exact) or
    /// [`Binned`](Self::Binned) by the cost model (an `O(N)` set-up of the grid).
    ///
    /// # Panics
    /// If `model.state_dim() ≠ particles.dim()`.
    pub fn resolve(self, particles: &Particles, model: &dyn MotionModel) -> Self {
        match self {
            Self::Auto => {
                let mean = particles.mean(model);
                let h = bandwidth_about(particles, model, &mean);
                Binned::new(particles, model, &h, &mean).choose(particles)
            }
            other => other,
        }
    }
}

/// Silverman's rule-of-thumb bandwidth per state component,
/// `h_d = σ_d·(4/((n_x + 2)·N_eff))^{1/(n_x+4)}` with `σ_d` the weighted standard deviation
/// (angles about their circular mean) and `N_eff` the effective sample size. In state units.
///
/// # Panics
/// If `model.state_dim() ≠ particles.dim()`.
pub fn silverman_bandwidth(particles: &Particles, model: &dyn MotionModel) -> Vec<f64> {
    bandwidth_about(particles, model, &particles.mean(model))
}

/// Silverman bandwidths with the spread measured about `mean` (the weighted mean).
fn bandwidth_about(particles: &Particles, model: &dyn MotionModel, mean: &[f64]) -> Vec<f64> {
    let cov = particles.second_moment_about(mean, model);
    let n = particles.dim() as f64;
    let factor = (4.0 / ((n + 2.0) * particles.ess())).powf(1.0 / (n + 4.0));
    (0..particles.dim())
        .map(|d| cov[(d, d)].max(0.0).sqrt() * factor)
        .collect()
}

/// The MAP estimate: the state of the particle of highest weighted KDE, evaluated by
/// [`KdeEvaluation::Auto`].
///
/// # Panics
/// If `model.state_dim() ≠ particles.dim()`.
pub fn map_estimate(particles: &Particles, model: &dyn MotionModel) -> Vec<f64> {
    let i = kde_map_index(particles, model, KdeEvaluation::Auto);
    particles.state(i).to_vec()
}

/// Index of the positive-weight particle with the highest weighted kernel density
/// `b̂(x^j) ∝ Σ_i w^i exp(−½ Σ_d ((x^j − x^i)_d / h_d)²)` (Silverman bandwidths, differences
/// by [`MotionModel::difference`]); the first one on ties. A component without spread
/// (`h_d = 0`) is left out of the kernel.
///
/// # Panics
/// If `model.state_dim() ≠ particles.dim()`.
pub fn kde_map_index(
    particles: &Particles,
    model: &dyn MotionModel,
    evaluation: KdeEvaluation,
) -> usize {
    let mean = particles.mean(model);
    let h = bandwidth_about(particles, model, &mean);
    let density = match evaluation {
        KdeEvaluation::Exact => exact_densities(particles, model, &h),
        KdeEvaluation::Binned => Binned::new(particles, model, &h, &mean).densities(particles),
        KdeEvaluation::Auto => {
            let binned = Binned::new(particles, model, &h, &mean);
            match binned.choose(particles) {
                KdeEvaluation::Binned => binned.densities(particles),
                _ => exact_densities(particles, model, &h),
            }
        }
    };
    let mut best = None::<(usize, f64)>;
    for (i, (&d, &w)) in density.iter().zip(particles.weights()).enumerate() {
        if w > 0.0 && best.is_none_or(|(_, b)| d > b) {
            best = Some((i, d));
        }
    }
    best.map_or(0, |(i, _)| i)
}

/// Predicted time of [`exact_densities`] on `n` particles of `dim` components (the cost
/// model of [`KdeEvaluation::Auto`]).
fn exact_cost_ns(n: usize, dim: usize) -> f64 {
    let n = n as f64;
    COST_PAIR_NS_PER_DIM * dim as f64 * n * (n - 1.0) / 2.0
}

/// Unnormalised density at every particle, all pairs (each pair visited once).
fn exact_densities(particles: &Particles, model: &dyn MotionModel, h: &[f64]) -> Vec<f64> {
    let n = particles.len();
    let inv_h: Vec<f64> = h
        .iter()
        .map(|&v| if v > 0.0 { 1.0 / v } else { 0.0 })
        .collect();
    let w = particles.weights();
    let mut density = w.to_vec();
    let mut d = vec![0.0; particles.dim()];
    for j in 0..n {
        let xj = particles.state(j);
        let mut own = 0.0;
        for i in j + 1..n {
            model.difference(xj, particles.state(i), &mut d);
            let q: f64 = d.iter().zip(&inv_h).map(|(a, b)| (a * b) * (a * b)).sum();
            if q < EXACT_SKIP_Q {
                let k = (-0.5 * q).exp();
                own += w[i] * k;
                density[i] += w[j] * k;
            }
        }
        density[j] += own;
    }
    density
}

/// A regular grid over the particle cloud in bandwidth units, row-major.
struct Grid {
    /// State components with a positive bandwidth.
    axes: Vec<usize>,
    /// Lower edge per axis (bandwidth units, relative to the mean).
    low: Vec<f64>,
    /// Spacing per axis (bandwidth units).
    spacing: Vec<f64>,
    /// `1/spacing`.
    inv_spacing: Vec<f64>,
    /// Cells per axis (≥ 2).
    size: Vec<usize>,
    /// Row-major strides.
    stride: Vec<usize>,
}

impl Grid {
    fn new(axes: Vec<usize>, low: Vec<f64>, high: &[f64]) -> Self {
        let na = axes.len();
        let mut size: Vec<usize> = low
            .iter()
            .zip(high)
            .map(|(l, h)| ((h - l) * CELLS_PER_BANDWIDTH).ceil() as usize + 1)
            .map(|g| g.max(2))
            .collect();
        let total: f64 = size.iter().map(|&g| g as f64).product();
        if total > GRID_CELL_BUDGET as f64 {
            let shrink = (GRID_CELL_BUDGET as f64 / total).powf(1.0 / na as f64);
            size.iter_mut()
                .for_each(|g| *g = ((*g as f64 * shrink).floor() as usize).max(2));
        }
        let mut grid = Self::with_size(axes, low, high, size);
        // Cap the convolution's work too: it scales as `size^{n_a+1}` (cells times taps),
        // so shrinking every axis by `f` cuts it by about `f^{n_a+1}`. Under the cell
        // budget alone a cloud of fewer particles cost more than a larger one: its wider
        // bandwidth makes the same cells finer in bandwidth units, so the kernel spans more
        // of them.
        for _ in 0..8 {
            let work = grid.convolution_work();
            if work <= GRID_WORK_BUDGET as f64 || grid.size.iter().all(|&g| g <= 2) {
                break;
            }
            let shrink = (GRID_WORK_BUDGET as f64 / work).powf(1.0 / (na + 1) as f64);
            let size = grid
                .size
                .iter()
                .map(|&g| ((g as f64 * shrink).floor() as usize).clamp(2, g))
                .collect();
            grid = Self::with_size(grid.axes, grid.low, high, size);
        }
        grid
    }

    fn with_size(axes: Vec<usize>, low: Vec<f64>, high: &[f64], size: Vec<usize>) -> Self {
        let na = axes.len();
        let spacing: Vec<f64> = low
            .iter()
            .zip(high)
            .zip(&size)
            .map(|((l, h), &g)| (h - l) / (g - 1) as f64)
            .collect();
        let inv_spacing = spacing.iter().map(|d| 1.0 / d).collect();
        let mut stride = vec![1; na];
        for k in (0..na.saturating_sub(1)).rev() {
            stride[k] = stride[k + 1] * size[k + 1];
        }
        Self {
            spacing,
            inv_spacing,
            axes,
            low,
            size,
            stride,
        }
    }

    /// Multiply-adds of [`Grid::smooth`]: `G·Σ_k (2·taps_k + 1)`.
    fn convolution_work(&self) -> f64 {
        let taps: usize = (0..self.axes.len())
            .map(|k| 2 * self.kernel_width(k).1 + 1)
            .sum();
        self.cells() as f64 * taps as f64
    }

    fn cells(&self) -> usize {
        self.size.iter().product()
    }

    /// Lower corner cell (flat index) of the point `s` and its fractional offsets.
    fn locate(&self, s: &[f64], frac: &mut [f64]) -> usize {
        let mut base = 0;
        for k in 0..self.axes.len() {
            // t ≥ 0, so the cast truncates to ⌊t⌋ (and saturates far outside the grid).
            let t = ((s[k] - self.low[k]) * self.inv_spacing[k]).max(0.0);
            let i0 = (t as usize).min(self.size[k] - 2);
            frac[k] = (t - i0 as f64).min(1.0);
            base += i0 * self.stride[k];
        }
        base
    }

    /// Calls `f(flat index, multilinear weight)` for the `2^{n_a}` corners around a point.
    fn for_corners(&self, base: usize, frac: &[f64], mut f: impl FnMut(usize, f64)) {
        for c in 0..1usize << self.axes.len() {
            let (mut idx, mut wgt) = (base, 1.0);
            for (k, fk) in frac.iter().enumerate() {
                if c >> k & 1 == 1 {
                    idx += self.stride[k];
                    wgt *= fk;
                } else {
                    wgt *= 1.0 - fk;
                }
            }
            f(idx, wgt);
        }
    }

    /// Variance (bandwidth units²) and half-width in cells of the grid kernel along axis
    /// `k`. Linear binning and multilinear interpolation each smear a point over a
    /// triangle of variance δ²/6; the grid kernel's variance is reduced by the sum (down
    /// to a floor of ¼) so the overall kernel keeps variance ≈ h² = 1.
    fn kernel_width(&self, k: usize) -> (f64, usize) {
        let delta = self.spacing[k];
        let var = (1.0 - delta * delta / 3.0).max(0.25);
        let taps = ((KERNEL_CUTOFF * var.sqrt() / delta).ceil() as usize).min(self.size[k] - 1);
        (var, taps)
    }

    /// Convolves `values` along every axis with the Gaussian kernel (unit bandwidth, less
    /// the binning smear), truncated at [`KERNEL_CUTOFF`] of its standard deviation. Along the last axis each non-empty cell is scattered
    /// into its neighbours; along the others whole contiguous rows are scaled and added, so
    /// every inner loop is a unit-stride axpy the compiler vectorises.
    fn smooth(&self, values: &mut [f64]) {
        let mut scratch = Vec::new();
        for k in 0..self.axes.len() {
            let (g, stride, delta) = (self.size[k], self.stride[k], self.spacing[k]);
            let (var, taps) = self.kernel_width(k);
            // Symmetric kernel on offsets −taps..=taps, scaled by 1/√var so its mass stays
            // that of the unit kernel exp(−x²/2).
            let scale = 1.0 / var.sqrt();
            let kernel: Vec<f64> = (0..=2 * taps)
                .map(|m| scale * (-0.5 * ((m as f64 - taps as f64) * delta).powi(2) / var).exp())
                .collect();
            scratch.clear();
            scratch.resize(g * stride, 0.0);
            for chunk in values.chunks_exact_mut(g * stride) {
                scratch.fill(0.0);
                for m in 0..g {
                    let (lo, hi) = (m.saturating_sub(taps), (m + taps).min(g - 1));
                    if stride == 1 {
                        let v = chunk[m];
                        if v != 0.0 {
                            axpy(
                                &mut scratch[lo..=hi],
                                &kernel[taps + lo - m..=taps + hi - m],
                                v,
                            );
                        }
                    } else {
                        let src = &chunk[m * stride..(m + 1) * stride];
                        for t in lo..=hi {
                            let dst = &mut scratch[t * stride..(t + 1) * stride];
                            axpy(dst, src, kernel[taps + t - m]);
                        }
                    }
                }
                chunk.copy_from_slice(&scratch);
            }
        }
    }
}

/// `dst += a·src`.
fn axpy(dst: &mut [f64], src: &[f64], a: f64) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d += a * s;
    }
}

/// The binned evaluation, set up: the grid over the cloud and every particle located in
/// it (what both the cost model and the evaluation need).
struct Binned {
    /// `None` when no component has spread (every density is then equal).
    grid: Option<Grid>,
    /// Lower corner cell (flat index) of every particle.
    bases: Vec<usize>,
    /// Fractional offsets of every particle in its cell, `n_a` per particle.
    frac: Vec<f64>,
}

impl Binned {
    fn new(particles: &Particles, model: &dyn MotionModel, h: &[f64], mean: &[f64]) -> Self {
        let n = particles.len();
        let axes: Vec<usize> = (0..h.len()).filter(|&d| h[d] > 0.0).collect();
        let na = axes.len();
        if na == 0 {
            return Self {
                grid: None,
                bases: Vec::new(),
                frac: Vec::new(),
            };
        }
        // Coordinates relative to the (circular) mean in bandwidth units: angles unwrap
        // around the mean, so a heading cloud that straddles ±π stays contiguous.
        let mut d = vec![0.0; particles.dim()];
        let mut coords = Vec::with_capacity(n * na);
        for i in 0..n {
            model.difference(particles.state(i), mean, &mut d);
            coords.extend(axes.iter().map(|&a| d[a] / h[a]));
        }
        let mut low = vec![f64::INFINITY; na];
        let mut high = vec![f64::NEG_INFINITY; na];
        for s in coords.chunks_exact(na) {
            for k in 0..na {
                low[k] = low[k].min(s[k]);
                high[k] = high[k].max(s[k]);
            }
        }
        for (l, h) in low.iter().zip(high.iter_mut()) {
            *h = h.max(*l + 1.0 / CELLS_PER_BANDWIDTH);
        }
        let grid = Grid::new(axes, low, &high);
        // Locate every particle once: lower corner cells, then fractional offsets (reusing
        // `coords`), shared by binning and interpolation.
        let mut frac = vec![0.0; na];
        let mut bases = Vec::with_capacity(n);
        for s in coords.chunks_exact_mut(na) {
            bases.push(grid.locate(s, &mut frac));
            s.copy_from_slice(&frac);
        }
        Self {
            grid: Some(grid),
            bases,
            frac: coords,
        }
    }

    /// [`KdeEvaluation::Exact`] or [`KdeEvaluation::Binned`], whichever the cost model
    /// predicts is faster (exact on ties).
    fn choose(&self, particles: &Particles) -> KdeEvaluation {
        if exact_cost_ns(particles.len(), particles.dim()) <= self.cost_ns() {
            KdeEvaluation::Exact
        } else {
            KdeEvaluation::Binned
        }
    }

    /// Predicted time of [`Binned::densities`] (the cost model of [`KdeEvaluation::Auto`]).
    fn cost_ns(&self) -> f64 {
        let Some(grid) = &self.grid else {
            return 0.0;
        };
        COST_POINT_NS * self.bases.len() as f64 + COST_TAP_NS * grid.convolution_work()
    }

    /// Unnormalised density at every particle from the binned estimate.
    fn densities(self, particles: &Particles) -> Vec<f64> {
        let Some(grid) = self.grid else {
            return vec![1.0; particles.len()];
        };
        let na = grid.axes.len();
        let mut values = vec![0.0; grid.cells()];
        for ((&base, f), &w) in self
            .bases
            .iter()
            .zip(self.frac.chunks_exact(na))
            .zip(particles.weights())
        {
            if w > 0.0 {
                grid.for_corners(base, f, |idx, c| values[idx] += w * c);
            }
        }
        grid.smooth(&mut values);
        self.bases
            .iter()
            .zip(self.frac.chunks_exact(na))
            .map(|(&base, f)| {
                let mut v = 0.0;
                grid.for_corners(base, f, |idx, c| v += c * values[idx]);
                v
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Holonomic2d, Mecanum, MecanumGeometry, Saturation};
    use nalgebra::DMatrix;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};
    use std::f64::consts::PI;
    use std::time::Instant;

    /// `x' = x + u dt` on the line, noiseless.
    struct Line;

    impl MotionModel for Line {
        fn name(&self) -> &str {
            "line"
        }
        fn state_dim(&self) -> usize {
            1
        }
        fn control_dim(&self) -> usize {
            1
        }
        fn noise_dim(&self) -> usize {
            1
        }
        fn step(&self, x: &[f64], u: &[f64], dt: f64, next: &mut [f64]) {
            next[0] = x[0] + u[0] * dt;
        }
        fn jacobians(
            &self,
            _: &[f64],
            _: &[f64],
            dt: f64,
            a: &mut DMatrix<f64>,
            b: &mut DMatrix<f64>,
        ) {
            a.fill(1.0);
            b.fill(dt);
        }
        fn noise_gain(&self, _: &[f64], g: &mut DMatrix<f64>) {
            g.fill(0.0);
        }
        fn saturation(&self) -> Saturation {
            Saturation::Box { limit: 1.0 }
        }
        fn max_planar_speed(&self) -> Option<f64> {
            None
        }
    }

    fn point() -> Holonomic2d {
        Holonomic2d {
            process_noise: [0.0, 0.0],
            u_max: 1.0,
        }
    }

    /// Two Gaussian blobs at (−2, 0) and (2, 0.5), std 0.3, with `n` particles each; the
    /// left blob's particles weigh `heavy` times more.
    fn bimodal(n: usize, heavy: f64, seed: u64) -> Particles {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut states = Vec::new();
        let mut weights = Vec::new();
        for (c, w) in [([-2.0, 0.0], heavy), ([2.0, 0.5], 1.0)] {
            for _ in 0..n {
                for m in c {
                    let e: f64 = StandardNormal.sample(&mut rng);
                    states.push(m + 0.3 * e);
                }
                weights.push(w);
            }
        }
        Particles::new(2, states, weights).unwrap()
    }

    #[test]
    fn silverman_bandwidth_formula() {
        // Two equal-weight points at ±1: σ = 1, N_eff = 2, n_x = 1.
        let p = Particles::uniform_weights(1, vec![-1.0, 1.0]).unwrap();
        let h = silverman_bandwidth(&p, &Line);
        assert_eq!(kde_map_index(&p, &Line, KdeEvaluation::Exact), 0);
        assert!((h[0] - (4.0f64 / 6.0).powf(0.2)).abs() < 1e-12);
    }

    #[test]
    fn map_is_in_heavier_mode_mean_between() {
        for evaluation in [KdeEvaluation::Exact, KdeEvaluation::Binned] {
            let p = bimodal(1500, 2.0, 1);
            let x = p.state(kde_map_index(&p, &point(), evaluation)).to_vec();
            assert!(
                (x[0] + 2.0).abs() < 0.3 && x[1].abs() < 0.3,
                "{evaluation:?}: {x:?}"
            );
            let mean = p.mean(&point());
            assert!(mean[0] > -1.0 && mean[0] < 0.0, "{mean:?}");
        }
        // Unweighted but more particles on the right: the right mode wins.
        let mut p = bimodal(1000, 1.0, 2);
        let extra = bimodal(400, 1.0, 3);
        let mut states = p.states().to_vec();
        states.extend_from_slice(&extra.states()[2 * 400..]);
        p = Particles::uniform_weights(2, states).unwrap();
        assert!(map_estimate(&p, &point())[0] > 1.0);
    }

    #[test]
    fn binned_and_exact_pick_the_same_mode() {
        // The binned density at its pick is within 2% of the exact maximum, and both
        // picks lie in the same blob, within a bandwidth-scale distance.
        let p = bimodal(2000, 1.3, 4);
        let m = point();
        let exact = exact_densities(&p, &m, &silverman_bandwidth(&p, &m));
        let binned = Binned::new(&p, &m, &silverman_bandwidth(&p, &m), &p.mean(&m)).densities(&p);
        let ie = kde_map_index(&p, &m, KdeEvaluation::Exact);
        let ib = kde_map_index(&p, &m, KdeEvaluation::Binned);
        assert!(
            exact[ib] >= 0.98 * exact[ie],
            "{} vs {}",
            exact[ib],
            exact[ie]
        );
        let (a, b) = (p.state(ie), p.state(ib));
        assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 0.15, "{a:?} vs {b:?}");
        // Pointwise agreement where the density matters (above 10% of the peak).
        let peak = exact[ie];
        let mut worst: f64 = 0.0;
        for (e, b) in exact.iter().zip(&binned) {
            if *e > 0.1 * peak {
                worst = worst.max((e - b).abs() / e);
            }
        }
        println!("binned vs exact KDE: worst relative error above 10% of the peak {worst:.2e}");
        assert!(worst < 0.02, "{worst}");
    }

    #[test]
    fn auto_is_exact_on_few_particles_binned_on_many_and_within_tolerance() {
        let m = point();
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for n in [10, 50, 100, 200, 500, 1000, 3000] {
            // A compact Gaussian cloud with random weights (a filter's posterior).
            let states: Vec<f64> = (0..2 * n)
                .map(|_| StandardNormal.sample(&mut rng))
                .collect();
            let weights: Vec<f64> = (0..n)
                .map(|_| {
                    let e: f64 = StandardNormal.sample(&mut rng);
                    (0.5 * e).exp()
                })
                .collect();
            let p = Particles::new(2, states, weights).unwrap();
            let h = silverman_bandwidth(&p, &m);
            let exact = exact_densities(&p, &m, &h);
            let ie = kde_map_index(&p, &m, KdeEvaluation::Exact);
            let ia = kde_map_index(&p, &m, KdeEvaluation::Auto);
            let binned = Binned::new(&p, &m, &h, &p.mean(&m));
            let auto_is_exact = exact_cost_ns(n, 2) <= binned.cost_ns();
            let resolved = KdeEvaluation::Auto.resolve(&p, &m);
            assert_eq!(resolved == KdeEvaluation::Exact, auto_is_exact, "n = {n}");
            if auto_is_exact {
                assert_eq!(ia, ie, "n = {n}");
            } else {
                assert_eq!(ia, kde_map_index(&p, &m, KdeEvaluation::Binned), "n = {n}");
            }
            // The documented tolerance: the pick's exact density is within 2% of the
            // exact maximum.
            assert!(
                exact[ia] >= 0.98 * exact[ie],
                "n = {n}: {} vs {}",
                exact[ia],
                exact[ie]
            );
            match n {
                10 => assert!(auto_is_exact, "10 particles: exact is cheaper"),
                3000 => assert!(!auto_is_exact, "3000 particles: binned is cheaper"),
                _ => {}
            }
        }
    }

    #[test]
    fn heading_kde_wraps_around_pi() {
        // A heading cloud straddling ±π plus a sparse cluster at 0: the MAP heading is near π.
        let m = Mecanum {
            geometry: MecanumGeometry::YOUBOT,
            process_noise: [0.0; 3],
            omega_max: 10.0,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut states = Vec::new();
        for i in 0..3000 {
            let e: f64 = StandardNormal.sample(&mut rng);
            let th = if i % 3 == 0 {
                0.3 * e
            } else {
                crate::model::wrap_angle(PI + 0.1 * e)
            };
            states.extend([0.0, 0.0, th]);
        }
        let p = Particles::uniform_weights(3, states).unwrap();
        for evaluation in [KdeEvaluation::Exact, KdeEvaluation::Binned] {
            let th = p.state(kde_map_index(&p, &m, evaluation))[2];
            assert!(th.abs() > PI - 0.15, "{evaluation:?}: {th}");
        }
    }

    #[test]
    fn single_particle_and_degenerate_spread() {
        let p = Particles::uniform_weights(2, vec![1.0, 2.0]).unwrap();
        assert_eq!(map_estimate(&p, &point()), vec![1.0, 2.0]);
        let p = Particles::new(2, vec![5.0, 0.0, 1.0, 0.0, 1.0, 0.0], vec![0.0, 1.0, 1.0]).unwrap();
        for evaluation in [KdeEvaluation::Exact, KdeEvaluation::Binned] {
            assert_eq!(kde_map_index(&p, &point(), evaluation), 1);
        }
    }

    #[test]
    fn binned_map_timing() {
        // Prints release-mode timings; asserts only correctness (timing varies by host).
        let n = 50_000;
        let p = bimodal(n, 1.5, 7);
        let m = point();
        let best_of = |f: &dyn Fn()| {
            (0..5)
                .map(|_| {
                    let t = Instant::now();
                    f();
                    t.elapsed()
                })
                .min()
                .unwrap_or_default()
        };
        let x = map_estimate(&p, &m);
        let binned = best_of(&|| {
            std::hint::black_box(map_estimate(&p, &m));
        });
        assert!((x[0] + 2.0).abs() < 0.3, "{x:?}");
        let small = bimodal(1024, 1.5, 8);
        let exact = best_of(&|| {
            std::hint::black_box(kde_map_index(&small, &m, KdeEvaluation::Exact));
        });
        let mec = Mecanum {
            geometry: MecanumGeometry::YOUBOT,
            process_noise: [0.0; 3],
            omega_max: 10.0,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        let states3: Vec<f64> = (0..2 * n * 3)
            .map(|_| StandardNormal.sample(&mut rng))
            .collect();
        let p3 = Particles::uniform_weights(3, states3).unwrap();
        let binned3 = best_of(&|| {
            std::hint::black_box(map_estimate(&p3, &mec));
        });
        println!(
            "MAP timing (best of 5): binned N=1e5 n_x=2 {binned:?}; \
             binned N=1e5 n_x=3 {binned3:?}; exact N=2048 n_x=2 {exact:?}"
        );
    }
}
