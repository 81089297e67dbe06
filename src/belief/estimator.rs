//! Point estimates of a particle belief: MAP (the default, SPEC §2) or the weighted mean.

use super::{map_estimate, Particles};
use crate::model::MotionModel;

/// Which point estimate `x̂` of the belief the planner and the outputs use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimator {
    /// `argmax b(x)`: the particle of highest kernel density ([`map_estimate`]).
    #[default]
    Map,
    /// The weighted mean ([`Particles::mean`], circular for a heading). For a multimodal
    /// belief it can lie between the modes, where the robot is unlikely to be.
    Mean,
}

/// The point estimate `x̂` of `particles` (state units).
///
/// # Panics
/// If `model.state_dim() ≠ particles.dim()`.
pub fn estimate(particles: &Particles, model: &dyn MotionModel, estimator: Estimator) -> Vec<f64> {
    match estimator {
        Estimator::Map => map_estimate(particles, model),
        Estimator::Mean => particles.mean(model),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Holonomic2d;

    #[test]
    fn deserialises_snake_case() {
        let e: Vec<Estimator> = serde_json::from_str(r#"["map", "mean"]"#).unwrap();
        assert_eq!(e, vec![Estimator::Map, Estimator::Mean]);
        assert!(serde_json::from_str::<Estimator>(r#""Map""#).is_err());
        assert_eq!(Estimator::default(), Estimator::Map);
    }

    #[test]
    fn map_and_mean_differ_on_a_bimodal_set() {
        // Three particles at 0, one at 10, equal weights: MAP at 0, mean at 2.5.
        let p =
            Particles::uniform_weights(2, vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 10.0, 0.0]).unwrap();
        let m = Holonomic2d {
            process_noise: [0.0; 2],
            u_max: 1.0,
        };
        assert_eq!(estimate(&p, &m, Estimator::Map), vec![0.0, 0.0]);
        assert_eq!(estimate(&p, &m, Estimator::Mean), vec![2.5, 0.0]);
    }
}
