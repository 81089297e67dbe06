//! Filter step 3, resampling: systematic resampling (Kitagawa 1996).

use super::Particles;
use rand::{Rng, RngExt};

/// Replaces the set by `N` equally weighted copies chosen by systematic resampling.
///
/// One uniform `u_0 ~ U[0, 1/N)` places the `N` points `u_j = u_0 + j/N`; particle `i` is
/// copied once for every point that falls in its slice `[C_{i−1}, C_i)` of the cumulative
/// weights. Hence each count is `⌊N w^i⌋` or `⌈N w^i⌉`, its expectation is exactly `N w^i`
/// (unbiased), and a zero-weight particle is never copied. O(N); allocates one new
/// `N × dim` state buffer.
pub fn resample_systematic<R: Rng + ?Sized>(particles: &mut Particles, rng: &mut R) {
    let n = particles.len();
    let weights = particles.weights();
    // The last particle with positive weight catches the rounding slack of Σ w ≈ 1.
    let last = weights.iter().rposition(|w| *w > 0.0).unwrap_or(n - 1);
    let step = 1.0 / n as f64;
    let u0: f64 = rng.random::<f64>() * step;
    let mut states = Vec::with_capacity(particles.states().len());
    let mut i = 0;
    let mut cumulative = weights[0];
    for j in 0..n {
        let point = u0 + j as f64 * step;
        while point >= cumulative && i < last {
            i += 1;
            cumulative += weights[i];
        }
        states.extend_from_slice(particles.state(i));
    }
    particles.replace_with_equal_weights(states);
}

/// Roughening (Gordon, Salmond and Smith 1993, §4): adds independent Gaussian jitter to
/// every particle, per component `j` with standard deviation `σ_j = K·E_j·N^(−1/d)`, where
/// `E_j` is the range (max − min) of component `j` over the particles, `N` the particle
/// count and `d` the state size. Spreads a depleted cloud so later readings can pull it
/// back (the recovery after a depletion, `docs/belief.md`). Draws `N·d` standard normals.
/// Angles should be wrapped afterwards ([`Particles::normalize_states`]). `K ≤ 0` does
/// nothing.
pub fn roughen<R: Rng + ?Sized>(particles: &mut Particles, k: f64, rng: &mut R) {
    if k.is_nan() || k <= 0.0 {
        return;
    }
    let (n, d) = (particles.len(), particles.dim());
    let scale = k * (n as f64).powf(-1.0 / d as f64);
    let sigma: Vec<f64> = (0..d)
        .map(|j| {
            let (lo, hi) = (0..n).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), i| {
                let v = particles.state(i)[j];
                (lo.min(v), hi.max(v))
            });
            scale * (hi - lo)
        })
        .collect();
    for i in 0..n {
        for (v, s) in particles.state_mut(i).iter_mut().zip(&sigma) {
            let e: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, rng);
            *v += s * e;
        }
    }
}

/// The kernel bandwidth of the regularised filter for `n` particles of dimension `d`:
/// `h = A·n^(−1/(d+4))`, `A = (4/(d+2))^(1/(d+4))`, optimal for a Gaussian density with the
/// Gaussian kernel (Musso, Oudjane, Le Gland 2001, eq. 2.4; `A = 1` for `d = 2`).
pub fn regularize_bandwidth(n: usize, d: usize) -> f64 {
    let d = d as f64;
    (4.0 / (d + 2.0)).powf(1.0 / (d + 4.0)) * (n as f64).powf(-1.0 / (d + 4.0))
}

/// Regularisation (the post-regularised particle filter of Musso, Oudjane and Le Gland
/// 2001): moves every particle by `c·h·L·ε`, `ε ~ N(0, I)`, where `L Lᵀ = cov` (the
/// weighted covariance before the resampling) and `h` is [`regularize_bandwidth`]. The
/// resampled set then samples a kernel density estimate of the posterior instead of copies
/// of a few particles: with a sensor much sharper than the prior's particle spacing and
/// little process noise a bootstrap filter collapses onto the particles nearest the first
/// readings and stays confidently wrong (`docs/belief.md`, "Regularisation"). A covariance
/// that is not positive definite (a cloud of fewer than `d + 1` distinct states) gets a
/// ridge of 1e-12 of its largest diagonal entry. Draws `N·d` standard normals. Angles should
/// be wrapped afterwards ([`Particles::normalize_states`]). `c ≤ 0` does nothing.
pub fn regularize<R: Rng + ?Sized>(
    particles: &mut Particles,
    cov: &nalgebra::DMatrix<f64>,
    c: f64,
    rng: &mut R,
) {
    let (n, d) = (particles.len(), particles.dim());
    if c.is_nan() || c <= 0.0 || n == 0 || cov.nrows() != d || cov.ncols() != d {
        return;
    }
    let h = c * regularize_bandwidth(n, d);
    let mut m = cov.clone();
    let ridge = 1e-12
        * (0..d)
            .map(|j| m[(j, j)])
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
    for j in 0..d {
        m[(j, j)] += ridge;
    }
    let Some(chol) = m.cholesky() else { return };
    let l = chol.l();
    let mut e = vec![0.0; d];
    for i in 0..n {
        for v in e.iter_mut() {
            *v = rand_distr::Distribution::sample(&rand_distr::StandardNormal, rng);
        }
        let x = particles.state_mut(i);
        for (r, v) in x.iter_mut().enumerate() {
            let s: f64 = (0..=r).map(|k| l[(r, k)] * e[k]).sum();
            *v += h * s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn regularisation_moves_each_particle_by_the_kernel_of_the_covariance() {
        assert_eq!(regularize_bandwidth(300, 2), 300f64.powf(-1.0 / 6.0));
        let a3 = (4.0f64 / 5.0).powf(1.0 / 7.0);
        assert!((regularize_bandwidth(500, 3) - a3 * 500f64.powf(-1.0 / 7.0)).abs() < 1e-15);
        // 20 000 copies of one state: the jitter's covariance is (c h)² Σ.
        let n = 20_000;
        let states: Vec<f64> = (0..n).flat_map(|_| [1.0, -2.0]).collect();
        let mut p = Particles::uniform_weights(2, states).unwrap();
        let cov = nalgebra::DMatrix::from_row_slice(2, 2, &[0.04, 0.012, 0.012, 0.01]);
        regularize(&mut p, &cov, 0.5, &mut ChaCha8Rng::seed_from_u64(5));
        let h = 0.5 * regularize_bandwidth(n, 2);
        let (mut m, mut c) = ([0.0; 2], [[0.0; 2]; 2]);
        for i in 0..n {
            let x = p.state(i);
            m[0] += (x[0] - 1.0) / n as f64;
            m[1] += (x[1] + 2.0) / n as f64;
        }
        for i in 0..n {
            let x = p.state(i);
            let d = [x[0] - 1.0 - m[0], x[1] + 2.0 - m[1]];
            for r in 0..2 {
                for k in 0..2 {
                    c[r][k] += d[r] * d[k] / n as f64;
                }
            }
        }
        // Standard errors: mean √(h²Σ/n), covariance entries ≈ h²√(2/n)·scale: 4 of them.
        for r in 0..2 {
            assert!(
                m[r].abs() < 4.0 * h * (cov[(r, r)] / n as f64).sqrt(),
                "{m:?}"
            );
            for k in 0..2 {
                let want = h * h * cov[(r, k)];
                let se = h * h * (2.0 * cov[(r, r)] * cov[(k, k)] / n as f64).sqrt();
                assert!(
                    (c[r][k] - want).abs() < 4.0 * se,
                    "{r}{k}: {} vs {want}",
                    c[r][k]
                );
            }
        }
        // Off: nothing moves.
        let before = p.states().to_vec();
        regularize(&mut p, &cov, 0.0, &mut ChaCha8Rng::seed_from_u64(5));
        assert_eq!(p.states(), &before[..]);
    }

    #[test]
    fn roughening_follows_gordons_rule() {
        // 400 particles on [0, 1]: σ = 0.2 · 1 · 400^(−1) = 5e-4 per particle.
        let states: Vec<f64> = (0..400).map(|i| i as f64 / 399.0).collect();
        let mut p = Particles::uniform_weights(1, states.clone()).unwrap();
        roughen(&mut p, 0.2, &mut ChaCha8Rng::seed_from_u64(3));
        let d: Vec<f64> = (0..400).map(|i| p.state(i)[0] - states[i]).collect();
        let sd = (d.iter().map(|v| v * v).sum::<f64>() / 400.0).sqrt();
        assert!((sd - 5e-4).abs() < 0.6e-4, "{sd}");
        let before = p.clone();
        roughen(&mut p, 0.0, &mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!(p, before);
    }

    /// Particle `i` has state `[i]`, so copies can be counted.
    fn labelled(weights: &[f64]) -> Particles {
        let states = (0..weights.len()).map(|i| i as f64).collect();
        Particles::new(1, states, weights.to_vec()).unwrap()
    }

    fn counts(p: &Particles, n: usize) -> Vec<usize> {
        let mut c = vec![0; n];
        for i in 0..p.len() {
            c[p.state(i)[0] as usize] += 1;
        }
        c
    }

    fn test_weights(n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
        // Uneven weights with a few exact zeros.
        (0..n)
            .map(|i| {
                if i % 7 == 3 {
                    0.0
                } else {
                    rng.random::<f64>().powi(3)
                }
            })
            .collect()
    }

    #[test]
    fn counts_are_within_one_of_n_w() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for n in [1, 2, 5, 64, 1000] {
            let mut w = test_weights(n, &mut rng);
            w[0] += 1e-3;
            let p0 = labelled(&w);
            let mut p = p0.clone();
            resample_systematic(&mut p, &mut rng);
            assert_eq!(p.len(), n);
            assert!(p
                .weights()
                .iter()
                .all(|x| (x - 1.0 / n as f64).abs() < 1e-15));
            for (c, w) in counts(&p, n).iter().zip(p0.weights()) {
                let nw = n as f64 * w;
                assert!(
                    (*c as f64 - nw).abs() < 1.0 + 1e-9,
                    "count {c} vs N·w = {nw}"
                );
                if *w == 0.0 {
                    assert_eq!(*c, 0);
                }
            }
        }
    }

    #[test]
    fn unbiased_counts_and_mean() {
        // E[count_i] = N w_i. Each count takes one of two adjacent values, so its standard
        // deviation is at most ½ and the mean of M repetitions is within 4·½/√M of N w_i
        // (4 standard errors). The resampled mean is Σ c_i x_i / N, unbiased the same way.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 40;
        let mut w = test_weights(n, &mut rng);
        w[1] += 0.1;
        let p0 = labelled(&w);
        let weighted_mean: f64 = (0..n).map(|i| p0.weights()[i] * i as f64).sum();
        let reps = 4000;
        let mut total = vec![0usize; n];
        let mut means = Vec::with_capacity(reps);
        for _ in 0..reps {
            let mut p = p0.clone();
            resample_systematic(&mut p, &mut rng);
            for (t, c) in total.iter_mut().zip(counts(&p, n)) {
                *t += c;
            }
            means.push(p.states().iter().sum::<f64>() / n as f64);
        }
        let tol = 4.0 * 0.5 / (reps as f64).sqrt();
        for (t, w) in total.iter().zip(p0.weights()) {
            let avg = *t as f64 / reps as f64;
            assert!(
                (avg - n as f64 * w).abs() < tol,
                "{avg} vs {}",
                n as f64 * w
            );
        }
        let avg_mean = means.iter().sum::<f64>() / reps as f64;
        let sd = (means.iter().map(|m| (m - avg_mean).powi(2)).sum::<f64>() / reps as f64).sqrt();
        let se = (sd / (reps as f64).sqrt()).max(1e-12);
        assert!(
            (avg_mean - weighted_mean).abs() < 4.0 * se + 1e-12,
            "{avg_mean} vs {weighted_mean}"
        );
    }

    #[test]
    fn single_heavy_particle_takes_everything() {
        let mut p = labelled(&[0.0, 0.0, 1.0, 0.0]);
        resample_systematic(&mut p, &mut ChaCha8Rng::seed_from_u64(0));
        assert_eq!(p.states(), &[2.0; 4]);
    }
}
