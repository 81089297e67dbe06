//! # slap — Non-Gaussian SLAP
//!
//! Simultaneous localization and planning under non-Gaussian uncertainty, after
//! Rafieisakhaei, Chakravorty and Kumar. A robot starts from a particle belief and plans, at
//! every control step (receding horizon), the controls `u_{t'..t'+K−1}` that minimise
//!
//! ```text
//! J(u) = Σ_{t=t'+1}^{t'+K} [ λ_I·tr(W(x̂_t) S_t) + u_{t−1}ᵀ V u_{t−1} + cost_obst(x̂_{t−1}, x̂_t) ]
//! s.t.   x̂_{t+1} = f(x̂_t, u_t),   x̂_{t'+K} = x_g,   u_t ∈ U (saturation)
//! ```
//!
//! where `S_t` is the second moment of the particle deviations propagated along the nominal
//! trajectory and `W = Hᵀ R H` the observation-space weight of the paper's Lemma 1: the plan
//! compresses the bundle of predicted observation particles (it visits landmarks) while it
//! reaches the goal with little effort.
//!
//! Modules mirror the method: [`model`] (motion and sensing), [`belief`] (particles and the
//! filter), [`planner`] (the optimisation problem and its solver), [`sim`] (the closed loop),
//! [`scenario`] (files validated into runtime types) and [`output`] (JSON and plots).

#![forbid(unsafe_code)]
#![warn(missing_docs)]
// No `unwrap`/`expect`/`panic!` in library code: what a user's data reaches returns typed
// errors (unit tests may unwrap). Indexing is not linted crate-wide (hundreds of provably
// in-bounds uses in the numerical kernels); tests/fuzz.rs is the check there.
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::todo,
        clippy::unimplemented,
        clippy::unreachable
    )
)]

pub mod app;
pub mod belief;
pub mod bench;
pub mod controller;
pub mod error;
pub mod eval;
pub mod geometry;
pub mod model;
pub mod output;
pub mod planner;
pub mod protocol;
pub mod scenario;
pub mod sim;
pub mod world;

pub use error::{Error, Result};
/// The linear-algebra crate of slap's public types (`DMatrix` in the model traits).
pub use nalgebra;
/// The TOML crate of [`scenario::spec`] (registered models read `toml::Table` parameters).
pub use toml;
