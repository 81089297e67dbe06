//! The random streams of a run. Every stochastic part draws from its own ChaCha8 stream of
//! the run's seed (`set_stream`), so the same scenario and seed give the same run bit for
//! bit, and changing one part (e.g. the particle count) does not change another's noise.
//!
//! | stream | used by | side |
//! |---|---|---|
//! | 0 `STREAM_PRIOR` | sampling the prior | controller |
//! | 1 `STREAM_PROCESS` | process noise of the true system | environment |
//! | 2 `STREAM_SENSOR` | sensor noise | environment |
//! | 3 `STREAM_FILTER` | the particle filter (prediction noise, resampling) | controller |
//! | 4 `STREAM_TRACKER` | obstacle detections | environment |
//! | 5 `STREAM_FAULTS` | injected faults (outlier readings) | environment |
//! | 6 `STREAM_START` | the true start drawn from the prior (`robot.start_from_prior`) | environment |
//! | 100 `STREAM_GAUSSIAN_PICTURE` | pictures of a Gaussian belief | controller |

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Sampling the prior.
pub const STREAM_PRIOR: u64 = 0;
/// Process noise of the simulated true system.
pub const STREAM_PROCESS: u64 = 1;
/// Noise of the simulated sensor.
pub const STREAM_SENSOR: u64 = 2;
/// The particle filter.
pub const STREAM_FILTER: u64 = 3;
/// Noise of the simulated obstacle detections.
pub const STREAM_TRACKER: u64 = 4;
/// Injected faults.
pub const STREAM_FAULTS: u64 = 5;
/// The true start drawn from the prior (`robot.start_from_prior`).
pub const STREAM_START: u64 = 6;
/// Pictures of a Gaussian belief (the run record's `particles`); far from the others and
/// used for pictures only, so it changes nothing else in the run.
pub const STREAM_GAUSSIAN_PICTURE: u64 = 100;

/// Stream `s` of `seed`.
pub fn stream(seed: u64, s: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(s);
    r
}
