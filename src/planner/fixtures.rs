//! Models and a sensor shared by the planner's unit tests (the obstacle derivatives and the
//! Riccati recursion build their problems from the same ones).

use crate::model::{
    Holonomic2d, InfoAggregation, Landmark, Mecanum, MecanumGeometry, NoiseGrowth, RangeBearing,
};

/// A range-bearing sensor with one landmark at `(1, 0.5)` and light-dark noise, measuring
/// the heading at `heading` (the mecanum base's state index 2) or not.
pub(crate) fn sensor(heading: Option<usize>) -> RangeBearing {
    let noise = NoiseGrowth {
        sigma0: 0.01,
        kappa: 0.05,
    };
    RangeBearing {
        landmarks: vec![Landmark {
            position: [1.0, 0.5],
        }],
        range: noise,
        bearing: noise,
        max_range: None,
        heading_index: heading,
        aggregation: InfoAggregation::Sum,
    }
}

/// The point robot and the youBot's mecanum base, noise-free.
pub(crate) fn models() -> (Holonomic2d, Mecanum) {
    (
        Holonomic2d {
            process_noise: [0.0; 2],
            u_max: 1.0,
        },
        Mecanum {
            geometry: MecanumGeometry::YOUBOT,
            process_noise: [0.0; 3],
            omega_max: 12.0,
        },
    )
}
