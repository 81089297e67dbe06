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
//! reaches the goal with little effort. The formulation, with every open choice fixed, is
//! `docs/SPEC.md`; the deviations are in `docs/deviations.md`.
//!
//! ## A scenario in code, run, and its record
//!
//! A scenario is what a TOML file holds ([`scenario::spec`]); constructors fill every key a
//! user does not care about with a documented default, and the spec writes itself back as a
//! file `slap run` reads:
//!
//! ```
//! use slap::scenario::spec::{LandmarkSpec, ObstacleSpec};
//! use slap::scenario::ScenarioSpec;
//!
//! let mut spec = ScenarioSpec::point_robot("walkthrough", [0.0, 0.0], [2.0, 1.0]);
//! spec.landmarks.push(LandmarkSpec { position: [2.2, -0.3] });
//! spec.obstacles.push(ObstacleSpec::polygon(vec![[0.9, 0.2], [1.2, 0.2], [1.2, 0.7], [0.9, 0.7]]));
//! spec.planner.info_weight = 5.0;          // λ_I: how much localisation is worth
//! let toml = spec.to_toml()?;              // save it, edit it, `slap run` it
//! let scenario = spec.validate()?;         // every value checked; errors name the key
//!
//! let run = slap::sim::run(&scenario, 7)?; // the closed loop, seed 7
//! let s = &run.summary;
//! assert_eq!(s.collisions, 0);
//! println!(
//!     "success {} after {} steps: {:.2} m from the goal, estimation error {:.3} m",
//!     s.success, s.steps, s.distance_to_goal, s.estimation_error
//! );
//! // Per step: the truth, the estimate, a subsample of the particles, the plan.
//! let first = &run.steps[0];
//! assert_eq!(first.true_state, vec![0.0, 0.0]);
//! assert!(first.plan.as_ref().is_some_and(|p| p.horizon > 0));
//! # let _ = toml;
//! # Ok::<(), slap::Error>(())
//! ```
//!
//! ## The agent on its own
//!
//! The closed loop is an [`controller::Agent`] (the [`controller::Controller`]: belief,
//! planner, tracker; never the true state) between decisions and observations, and an
//! environment that is either [`sim::Environment`] or a real robot:
//!
//! ```
//! use slap::controller::{Agent, Controller};
//! use slap::model::{Readings, Sensor};
//!
//! let scenario = slap::scenario::load(std::path::Path::new("scenarios/convex.toml"))?;
//! let mut ctl = Controller::new(&scenario, 1)?;
//! let decision = ctl.act(0.0)?;                    // u_0 and the plan behind it
//! let plan = decision.summary.as_ref().expect("a plan");
//! assert_eq!(plan.trajectory.len(), plan.horizon + 1);
//! let mut z = vec![0.0; scenario.sensor.dim_z()];  // the robot's reading after u_0
//! scenario.sensor.observe(&[0.1, 0.1], &mut z);
//! ctl.observe(&decision.control, &Readings::all(z))?;
//! println!("estimate {:?}, P(goal) {:.3}", ctl.estimate(), ctl.goal_probability());
//! # Ok::<(), slap::Error>(())
//! ```
//!
//! ## Modules
//!
//! They mirror the method, in layer order (each uses only those before it, `ARCHITECTURE.md`,
//! checked by `tests/layers.rs`): [`model`] (motion and sensing, [`model::MotionModel`],
//! [`model::Sensor`], the body) and [`geometry`] (polygons, MVEE ellipses); [`error`] and
//! [`files`] (atomic writes); [`belief`] (particles, the filter, estimators) and
//! [`planner`] (the optimisation problem, its solver, the homotopy explorer); [`world`]
//! (obstacles, their motion, the tracker); [`scenario`] (files validated into runtime
//! types, [`scenario::Plugins`] for your own models); [`controller`] (the agent);
//! [`sim`] (the simulated world, the loop, run records); [`eval`] (Monte Carlo,
//! statistics, comparisons); [`output`] (JSON, HTML, plots with the `plots` feature);
//! [`bench`](mod@bench) (the timing suite). Errors are one type, [`Error`], that names the file, key
//! or quantity involved.
//!
//! Cargo features: `cli` (default; the `slap` program, progress bars, and `plots`) and
//! `plots` (SVG/PNG figures). `default-features = false` builds the library alone.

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

pub mod belief;
#[cfg(feature = "plots")]
pub mod bench;
pub mod controller;
pub mod error;
pub mod eval;
pub mod files;
pub mod geometry;
pub mod import;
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
