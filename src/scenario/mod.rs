//! Scenario files (TOML) validated into runtime types.
//!
//! [`spec`] is what a user writes; [`load`] parses it (unknown keys, wrong types and missing
//! keys are errors naming the key) and [`validate`] checks every value and builds the
//! [`Scenario`] the closed loop runs. Every problem is an [`Error::Scenario`] naming the
//! file, the dotted key and what is wrong. The format is documented key by key in
//! `docs/scenario-format.md`.

mod obstacles;
pub mod spec;
mod validate;

pub use obstacles::MAX_OBSTACLES;
pub use validate::validate;

use crate::belief::{Estimator, FilterSettings, InitialBelief};
use crate::model::{MotionModel, RangeBearing};
use crate::planner::{BodyBall, PlannerSettings};
use crate::{Error, Result};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A validated scenario: everything a closed-loop run needs.
#[derive(Clone)]
pub struct Scenario {
    /// Name.
    pub name: String,
    /// File it came from (for messages and provenance).
    pub source: PathBuf,
    /// Master seed.
    pub seed: u64,
    /// Control period (s).
    pub dt: f64,
    /// Largest number of closed-loop steps.
    pub max_steps: usize,
    /// The robot.
    pub robot: Robot,
    /// Initial belief, filter and estimator.
    pub belief: BeliefConfig,
    /// Goal region.
    pub goal: Goal,
    /// The sensor (true and planning model alike).
    pub sensor: RangeBearing,
    /// Planner settings.
    pub planner: PlannerSettings,
    /// Particles kept per step in a run record.
    pub max_output_particles: usize,
    /// Obstacles (true polygons).
    pub world: crate::world::World,
    /// Barrier ellipses `[ball][0][i]` (static obstacles), empty without obstacles.
    pub barrier_frames: Vec<Vec<Vec<crate::planner::BarrierEllipse>>>,
    /// Ellipses the homotopy explorer plans around.
    pub homotopy_ellipses: Vec<crate::geometry::Ellipse>,
}

/// The robot: model, true start, body.
#[derive(Clone)]
pub struct Robot {
    /// Motion model.
    pub model: Arc<dyn MotionModel>,
    /// True initial state.
    pub start: Vec<f64>,
    /// Balls covering the body (barrier).
    pub balls: Vec<BodyBall>,
    /// True footprint (collisions).
    pub footprint: Footprint,
}

/// The true body used to judge collisions.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Footprint {
    /// A disc at the position (radius 0: a point).
    Disc {
        /// Radius (m).
        radius: f64,
    },
    /// A rectangle centred at the position, long side along the heading.
    Rectangle {
        /// Length along the heading (m).
        length: f64,
        /// Width (m).
        width: f64,
    },
}

/// Initial belief and filter settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BeliefConfig {
    /// Number of particles N.
    pub particles: usize,
    /// Prior.
    pub initial: InitialBelief,
    /// Filter settings.
    pub filter: FilterSettings,
    /// Point estimator.
    pub estimator: Estimator,
}

/// Goal region and stopping test.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Goal {
    /// Goal state (first components of the state).
    pub state: Vec<f64>,
    /// Radius of the goal region (m, position).
    pub radius: f64,
    /// Stop when the goal probability exceeds this.
    pub probability: f64,
}

/// Reads and validates a scenario file.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read; [`Error::Scenario`] naming the key for any
/// syntax, type or value problem.
pub fn load(path: &Path) -> Result<Scenario> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    from_toml(&text, path)
}

/// Parses and validates scenario text; `path` names it in messages.
///
/// # Errors
/// As [`load`].
pub fn from_toml(text: &str, path: &Path) -> Result<Scenario> {
    let spec = parse(text, path)?;
    validate(&spec, path)
}

/// Parses scenario text into the user-facing [`spec::ScenarioSpec`] (no value checks).
///
/// # Errors
/// [`Error::Scenario`] with the dotted key of the offending entry (`<file>` for syntax
/// errors) and the parser's message with line and column.
pub fn parse(text: &str, path: &Path) -> Result<spec::ScenarioSpec> {
    let err = |key: String, message: String| Error::Scenario {
        file: path.to_path_buf(),
        key,
        message,
    };
    let locate = |e: &toml::de::Error| -> String {
        let msg = e.message().trim().to_string();
        match e.span() {
            Some(span) => {
                let before = &text[..span.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
                format!("{msg} (line {line}, column {col})")
            }
            None => msg,
        }
    };
    let de = toml::de::Deserializer::parse(text).map_err(|e| err("<file>".into(), locate(&e)))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let key = e.path().to_string();
        let key = if key == "." {
            "<root>".to_string()
        } else {
            key
        };
        err(key, locate(e.inner()))
    })
}
