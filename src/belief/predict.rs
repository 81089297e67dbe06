//! Filter step 1, prediction: propagate every particle through the process model with
//! sampled noise (SPEC §1–2).

use super::Particles;
use crate::model::MotionModel;
use crate::{Error, Result};
use nalgebra::DMatrix;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Moves every particle by `x ← f(x, u) + G(x) w √dt`, `w ~ N(0, I)`, then wraps its angles
/// with [`MotionModel::normalize`]. Weights are unchanged. `u` in control units, `dt` in
/// seconds. Draws `N·noise_dim` standard normals from `rng`, particle by particle.
///
/// # Errors
/// [`Error::InvalidInput`] if the particle or control size does not match the model, or
/// `u`/`dt` is not finite or `dt < 0`; the particles are untouched then.
/// [`Error::NonFinite`] naming the particle and component if the model's `step` or
/// `noise_gain` makes a predicted state NaN or infinite (a broken user model): it is caught
/// before it is stored, but the particles before it have moved, so the belief must not be
/// used further. `step` is 0 there (the filter does not know the loop step; the closed loop
/// reports its own).
pub fn predict<R: Rng + ?Sized>(
    particles: &mut Particles,
    model: &dyn MotionModel,
    u: &[f64],
    dt: f64,
    rng: &mut R,
) -> Result<()> {
    check_control(particles, model, u, dt)?;
    let n = model.state_dim();
    let nw = model.noise_dim();
    let sqrt_dt = dt.sqrt();
    let mut g = DMatrix::zeros(n, nw);
    let mut next = vec![0.0; n];
    let mut w = vec![0.0; nw];
    for i in 0..particles.len() {
        let x = particles.state(i);
        model.step(x, u, dt, &mut next);
        model.noise_gain(x, &mut g);
        for wk in w.iter_mut() {
            *wk = StandardNormal.sample(rng);
        }
        for (r, v) in next.iter_mut().enumerate() {
            *v += sqrt_dt * (0..nw).map(|k| g[(r, k)] * w[k]).sum::<f64>();
        }
        model.normalize(&mut next);
        if let Some(k) = next.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                quantity: format!(
                    "predicted state of particle {i} (component {k}, model `{}`)",
                    model.name()
                ),
                step: 0,
                value: next[k],
            });
        }
        particles.state_mut(i).copy_from_slice(&next);
    }
    Ok(())
}

/// Checks that particles, control and time step fit the model.
pub(crate) fn check_control(
    particles: &Particles,
    model: &dyn MotionModel,
    u: &[f64],
    dt: f64,
) -> Result<()> {
    if particles.dim() != model.state_dim() {
        return Err(Error::InvalidInput(format!(
            "particles have dimension {} but model `{}` has state dimension {}",
            particles.dim(),
            model.name(),
            model.state_dim()
        )));
    }
    if u.len() != model.control_dim() {
        return Err(Error::InvalidInput(format!(
            "control has {} components but model `{}` expects {}",
            u.len(),
            model.name(),
            model.control_dim()
        )));
    }
    if let Some(k) = u.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidInput(format!(
            "control component {k} is not finite ({})",
            u[k]
        )));
    }
    if !(dt.is_finite() && dt >= 0.0) {
        return Err(Error::InvalidInput(format!(
            "time step must be finite and ≥ 0, got {dt}"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Holonomic2d;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn noiseless_prediction_is_the_model_step() {
        let m = Holonomic2d {
            process_noise: [0.0, 0.0],
            u_max: 1.0,
        };
        let mut p = Particles::uniform_weights(2, vec![0.0, 0.0, 1.0, 2.0]).unwrap();
        predict(
            &mut p,
            &m,
            &[0.5, -1.0],
            0.2,
            &mut ChaCha8Rng::seed_from_u64(0),
        )
        .unwrap();
        assert_eq!(p.states(), &[0.1, -0.2, 1.1, 1.8]);
    }

    #[test]
    fn noise_has_variance_sigma_squared_dt() {
        let m = Holonomic2d {
            process_noise: [0.3, 0.1],
            u_max: 1.0,
        };
        let n = 40_000;
        let mut p = Particles::uniform_weights(2, vec![0.0; 2 * n]).unwrap();
        predict(
            &mut p,
            &m,
            &[0.0, 0.0],
            0.5,
            &mut ChaCha8Rng::seed_from_u64(1),
        )
        .unwrap();
        let c = p.covariance(&m);
        // Var = σ² dt; 4 standard errors of a sample variance: 4·Var·√(2/n).
        for (d, s) in [0.3f64, 0.1].iter().enumerate() {
            let var = s * s * 0.5;
            assert!((c[(d, d)] - var).abs() < 4.0 * var * (2.0 / n as f64).sqrt());
        }
    }

    #[test]
    fn bad_inputs_leave_particles_untouched() {
        let m = Holonomic2d {
            process_noise: [0.1, 0.1],
            u_max: 1.0,
        };
        let mut p = Particles::uniform_weights(2, vec![0.0, 0.0]).unwrap();
        let before = p.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert!(predict(&mut p, &m, &[0.0], 0.1, &mut rng).is_err());
        assert!(predict(&mut p, &m, &[0.0, f64::NAN], 0.1, &mut rng).is_err());
        assert!(predict(&mut p, &m, &[0.0, 0.0], -0.1, &mut rng).is_err());
        let mut q = Particles::uniform_weights(3, vec![0.0; 3]).unwrap();
        assert!(predict(&mut q, &m, &[0.0, 0.0], 0.1, &mut rng).is_err());
        assert_eq!(p, before);
    }
}
