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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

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
