//! Scenario files (TOML) validated into runtime types.
//!
//! [`spec`] is what a user writes; [`load`] parses it (unknown keys, wrong types and missing
//! keys are errors naming the key) and [`validate`] checks every value and builds the
//! [`Scenario`] the closed loop runs. Every problem is an [`Error::Scenario`] naming the
//! file, the dotted key and what is wrong. The format is documented key by key in
//! `docs/scenario-format.md`.

mod build;
pub mod certify;
pub mod faults;
mod free_path;
pub mod generate;
mod imported;
mod obstacles;
mod plugins;
pub mod spec;
mod validate;
mod warnings;

use crate::model::Footprint;
pub use build::IN_CODE;
pub use free_path::{check_free_path, MAX_VERDICT_ELLIPSES};
pub use imported::{
    import_scenario, write_scenario, ImportOptions, ImportReport, ImportSource,
    DEFAULT_BODY_RADIUS, IMPORT_AXIS_WEIGHT, IMPORT_BARRIER_M, IMPORT_DT, IMPORT_REACH,
};
pub use obstacles::{MAX_COVER_ELLIPSES, MAX_MAP_OBSTACLES, MAX_OBSTACLES};
pub use plugins::{ModelFactory, Plugins, SensorContext, SensorFactory};
pub use spec::ScenarioSpec;
pub use validate::{
    validate, validate_with, MAX_BARRIER_POINTS, MAX_BARRIER_Q, MAX_COORDINATE,
    MAX_HOMOTOPY_CLASSES, MAX_HORIZON, MAX_INNER_ITERATIONS, MAX_LANDMARKS, MAX_LBFGS_MEMORY,
    MAX_MARGIN, MAX_MARGIN_LEVELS, MAX_OUTER_ITERATIONS, MAX_PARTICLES, MAX_PLAN_THREADS,
    MAX_POLYGON_VERTICES, MAX_STEPS, PLUGIN_DERIVATIVE_TOLERANCE,
};
pub use warnings::{
    warnings, warnings_given, Warning, WARN_BEARING_SIGMA0_ABOVE, WARN_DT_ABOVE,
    WARN_PARTICLES_BELOW,
};

use crate::belief::{Estimator, FilterSettings, InitialBelief};
use crate::model::{MotionModel, Sensor};
use crate::planner::{BodyBall, PlannerSettings};
use crate::{Error, Result};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The ellipses of one level of the belief margin (`planner.margin`): the same covers as the
/// scenario's own, of the polygons inflated by each ball's radius plus `margin`.
#[derive(Debug, Clone, PartialEq)]
pub struct MarginLayer {
    /// The margin (m) added to every ball's radius.
    pub margin: f64,
    /// Barrier ellipses `[ball][0][j]` at rest, as [`Scenario::barrier_frames`].
    pub barrier_frames: Vec<Vec<Vec<crate::planner::BarrierEllipse>>>,
    /// Homotopy ellipses, as [`Scenario::homotopy_ellipses`].
    pub homotopy_ellipses: Vec<crate::geometry::Ellipse>,
    /// Owners, as [`Scenario::ellipse_owner`] (a level's cover may split differently).
    pub ellipse_owner: Vec<usize>,
    /// Whether a body ball at the goal state lies in one of this level's ellipses of a map
    /// obstacle: the level can then never be used (no plan could end at the goal).
    pub holds_goal: bool,
}

/// The ellipses of one margin level, borrowed from the scenario ([`Scenario::layer`]).
#[derive(Debug, Clone, Copy)]
pub struct LayerRef<'a> {
    /// The margin (m); 0 for level 0.
    pub margin: f64,
    /// Barrier ellipses `[ball][0][j]` at rest.
    pub barrier_frames: &'a [Vec<Vec<crate::planner::BarrierEllipse>>],
    /// Homotopy ellipses.
    pub homotopy_ellipses: &'a [crate::geometry::Ellipse],
    /// `owner[j]`: the obstacle of ellipse `j`.
    pub ellipse_owner: &'a [usize],
}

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
    pub sensor: Arc<dyn Sensor>,
    /// Planar positions of the sensor's landmarks (m), as `sensor.landmarks()` gives them.
    pub landmarks: Vec<[f64; 2]>,
    /// Planner settings.
    pub planner: PlannerSettings,
    /// Particles kept per step in a run record.
    pub max_output_particles: usize,
    /// Obstacles (true polygons).
    pub world: crate::world::World,
    /// Barrier ellipses `[ball][0][i]` of every obstacle as written (at rest), empty without
    /// obstacles. The planner uses them as they are when nothing moves; otherwise the loop
    /// moves them to the tracker's predictions frame by frame.
    pub barrier_frames: Vec<Vec<Vec<crate::planner::BarrierEllipse>>>,
    /// Obstacle tracker settings (used when [`crate::world::World::is_dynamic`]).
    pub tracker: crate::world::TrackerSettings,
    /// Ellipses the homotopy explorer plans around (every obstacle's cover as written).
    pub homotopy_ellipses: Vec<crate::geometry::Ellipse>,
    /// `ellipse_owner[j]`: the obstacle (index into `world.obstacles`) that ellipse `j` of
    /// every barrier frame and of `homotopy_ellipses` belongs to; an obstacle's cover may
    /// have several ellipses (`docs/geometry.md`, covers).
    pub ellipse_owner: Vec<usize>,
    /// The belief margin's levels `ℓ = 1 … L` (`planner.margin`; empty when it is off or
    /// there are no obstacles). Level 0 is the fields above.
    pub margin_layers: Vec<MarginLayer>,
    /// Faults injected into the closed loop (none by default).
    pub faults: faults::FaultSettings,
    /// The mode-aware planner's settings (`[modes]`).
    pub modes: ModeSettings,
}

impl Scenario {
    /// The ellipses of belief-margin level `level` (0: the scenario's own, no margin; above
    /// the last level: the last).
    pub fn layer(&self, level: usize) -> LayerRef<'_> {
        match level.checked_sub(1).and_then(|l| {
            self.margin_layers
                .get(l)
                .or_else(|| self.margin_layers.last())
        }) {
            Some(m) => LayerRef {
                margin: m.margin,
                barrier_frames: &m.barrier_frames,
                homotopy_ellipses: &m.homotopy_ellipses,
                ellipse_owner: &m.ellipse_owner,
            },
            None => LayerRef {
                margin: 0.0,
                barrier_frames: &self.barrier_frames,
                homotopy_ellipses: &self.homotopy_ellipses,
                ellipse_owner: &self.ellipse_owner,
            },
        }
    }
}

impl std::fmt::Debug for Scenario {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scenario")
            .field("name", &self.name)
            .field("source", &self.source)
            .field("seed", &self.seed)
            .field("dt", &self.dt)
            .field("max_steps", &self.max_steps)
            .field("robot", &self.robot)
            .field("belief", &self.belief)
            .field("goal", &self.goal)
            .field("sensor", &self.sensor.name())
            .field("landmarks", &self.landmarks)
            .field("planner", &self.planner)
            .field("world", &self.world)
            .field("faults", &self.faults)
            .finish_non_exhaustive()
    }
}

/// The robot: model, true start, body.
#[derive(Clone)]
pub struct Robot {
    /// Motion model.
    pub model: Arc<dyn MotionModel>,
    /// True initial state (the nominal one when `start_from_prior`).
    pub start: Vec<f64>,
    /// Each run draws its true initial state from the prior ([`crate::sim::true_start`]).
    pub start_from_prior: bool,
    /// Balls covering the body (barrier).
    pub balls: Vec<BodyBall>,
    /// True footprint (collisions).
    pub footprint: Footprint,
}

impl std::fmt::Debug for Robot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Robot")
            .field("model", &self.model.name())
            .field("start", &self.start)
            .field("start_from_prior", &self.start_from_prior)
            .field("balls", &self.balls)
            .field("footprint", &self.footprint)
            .finish()
    }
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
    /// Radius (m) of the true mode in the evaluation (`belief.mode_radius`): the belief mass
    /// within it of the true position is recorded every step.
    pub mode_radius: f64,
}

/// Settings of the mode-aware planner variant (`[modes]`, `crate::planner::ModeAware`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ModeSettings {
    /// `λ_D`: weight of the disambiguation term (cost units per confused step).
    pub disambiguation_weight: f64,
    /// Distance (m) from a landmark of the disambiguation waypoints.
    pub waypoint_standoff: f64,
}

impl Default for ModeSettings {
    fn default() -> Self {
        Self {
            disambiguation_weight: 50.0,
            waypoint_standoff: 0.3,
        }
    }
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
    /// A step whose goal probability rose by more than this since the previous step passes
    /// the goal test only if the previous step passed it too ([`Goal::passed`]; in `[0, 1]`,
    /// default [`DEFAULT_SETTLE_RISE`], 1 = the paper's test).
    pub settle_rise: f64,
}

/// The default of `goal.settle_rise` (docs/deviations.md, "A settled goal test").
pub const DEFAULT_SETTLE_RISE: f64 = 0.05;

impl Goal {
    /// The goal test on a belief whose goal probability is `p` now and was `previous` one
    /// step before (`previous = p` when there is no step before).
    ///
    /// The paper's test (Algorithm 1, SPEC §5) stops at the first step with
    /// `P(b_t, r, x_g) > w_th`. When the cloud sweeps into the goal region at speed, `P`
    /// jumps (0.6 → 0.98 in one step on the generated suite) and the test is decided by the
    /// edge of the cloud, its least reliable part: a finite, resampled particle set is
    /// overconfident in its tails. The settled test asks that the belief has stopped
    /// changing fast before it certifies the goal:
    ///
    /// ```text
    /// passed  ⇔  p > w_th  ∧  ( previous > w_th  ∨  p − previous ≤ settle_rise )
    /// ```
    ///
    /// so a slow rise (a belief parked at the goal narrowing step by step) stops as soon as
    /// it passes, as in the paper, and a jump waits one step, in which the robot moves
    /// deeper in. With `settle_rise = 1` it is the paper's test.
    pub fn passed(&self, p: f64, previous: f64) -> bool {
        p > self.probability && (previous > self.probability || p - previous <= self.settle_rise)
    }
}

/// Reads and validates a scenario file.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read; [`Error::Scenario`] naming the key for any
/// syntax, type or value problem, and with key `<file>` for a file that is not UTF-8 text.
pub fn load(path: &Path) -> Result<Scenario> {
    load_with(path, &Plugins::default())
}

/// [`load`] with user-registered models and sensors ([`Plugins`]).
///
/// # Errors
/// As [`load`].
pub fn load_with(path: &Path, plugins: &Plugins) -> Result<Scenario> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let text = utf8(bytes, path)?;
    validate_with(&parse(&text, path)?, path, plugins)
}

/// Validates the bytes of a scenario file; `path` names it in messages. What [`load`] does
/// after reading the file (the fuzz test feeds mutated files through it).
///
/// # Errors
/// As [`load`], without the read error.
pub fn from_bytes(bytes: Vec<u8>, path: &Path) -> Result<Scenario> {
    from_toml(&utf8(bytes, path)?, path)
}

/// The bytes of a scenario file as text, or an error naming the first invalid byte.
fn utf8(bytes: Vec<u8>, path: &Path) -> Result<String> {
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        Error::Scenario {
            file: path.to_path_buf(),
            key: "<file>".into(),
            message: format!(
                "not UTF-8 text: invalid byte 0x{:02x} at offset {at} (line {line}); a scenario is a TOML text file",
                bytes.get(at).copied().unwrap_or_default()
            ),
        }
    })
}

/// Parses and validates scenario text; `path` names it in messages.
///
/// # Errors
/// As [`load`].
pub fn from_toml(text: &str, path: &Path) -> Result<Scenario> {
    let spec = parse(text, path)?;
    validate(&spec, path)
}

/// Keys that must be tables. `serde` would also accept an array here and fill the fields in
/// declaration order, so `[[robot]]` for `[robot]` gave a baffling message deep inside.
const TABLES: &[&str] = &[
    "robot",
    "belief",
    "goal",
    "sensor",
    "robot.params",
    "sensor.range",
    "sensor.bearing",
    "sensor.params",
    "planner",
    "planner.barrier",
    "planner.solver",
    "tracker",
    "world",
    "output",
    "faults",
    "faults.outliers",
];

/// Keys inside each element of an array of tables that must be tables:
/// `(array, key)` as in `obstacles[i].motion`.
const ELEMENT_TABLES: &[(&str, &str)] = &[("obstacles", "motion")];

/// Keys that must be arrays of tables (each element a table, for the same reason).
const TABLE_ARRAYS: &[&str] = &[
    "belief.initial",
    "landmarks",
    "obstacles",
    "robot.balls",
    "faults.dropout",
    "faults.kidnap",
    "faults.depletion",
    "faults.track_loss",
    "faults.planner_failure",
];

/// Fixed-size arrays of the spec (`[f64; 2]`, `[f64; 3]` fields): `toml` fills them from the
/// first entries and silently drops any extra ones, so their lengths are checked here. Each
/// entry is `(array of tables or "", dotted key inside it or at the top, nested, length,
/// meaning)`: with `nested`, the key holds a list of them (`obstacles[i].polygon[j]`).
const PAIRS: &[(&str, &str, bool, usize, &str)] = &[
    ("landmarks", "position", false, 2, "[x, y]"),
    ("obstacles", "polygon", true, 2, "[x, y]"),
    ("obstacles", "motion.velocity", false, 2, "[v_x, v_y]"),
    ("obstacles", "motion.centre", false, 2, "[x, y]"),
    ("obstacles", "motion.waypoints", true, 3, "[t, x, y]"),
    ("", "robot.footprint", false, 2, "[length, width]"),
];

/// Looks up a dotted key (no indices) in a table.
fn lookup<'a>(root: &'a toml::Table, dotted: &str) -> Option<&'a toml::Value> {
    let mut parts = dotted.split('.');
    let mut v = root.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v)
}

/// Shape checks that the typed deserialisation does not make (see [`TABLES`],
/// [`TABLE_ARRAYS`], [`PAIRS`]). Values of the wrong type are left to it.
fn check_shapes(root: &toml::Table, fail: &dyn Fn(String, String) -> Error) -> Result<()> {
    let found = |v: &toml::Value| match v {
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
        _ => "a single value",
    };
    for &key in TABLES {
        if let Some(v @ toml::Value::Array(_)) = lookup(root, key) {
            return Err(fail(
                key.to_string(),
                format!(
                    "invalid type: expected a table (`[{key}]` or `{{ … }}`), found {}",
                    found(v)
                ),
            ));
        }
    }
    for &key in TABLE_ARRAYS {
        if let Some(toml::Value::Array(items)) = lookup(root, key) {
            for (i, item) in items.iter().enumerate() {
                if !item.is_table() {
                    return Err(fail(
                        format!("{key}[{i}]"),
                        format!(
                            "invalid type: expected a table (`[[{key}]]` or `{{ … }}`), found {}",
                            found(item)
                        ),
                    ));
                }
            }
        }
    }
    for &(array, key) in ELEMENT_TABLES {
        if let Some(toml::Value::Array(items)) = lookup(root, array) {
            for (i, item) in items.iter().enumerate() {
                if let Some(v @ toml::Value::Array(_)) = item.get(key) {
                    return Err(fail(
                        format!("{array}[{i}].{key}"),
                        format!(
                            "invalid type: expected a table (`{key} = {{ … }}`), found {}",
                            found(v)
                        ),
                    ));
                }
            }
        }
    }
    let pair = |key: String, v: &toml::Value, len: usize, meaning: &str| -> Result<()> {
        match v.as_array() {
            Some(a) if a.len() != len => Err(fail(
                key,
                format!("must have {len} entries {meaning}, got {}", a.len()),
            )),
            _ => Ok(()),
        }
    };
    for &(array, key, nested, len, meaning) in PAIRS {
        let values: Vec<(String, &toml::Value)> = if array.is_empty() {
            lookup(root, key)
                .map(|v| (key.to_string(), v))
                .into_iter()
                .collect()
        } else {
            match lookup(root, array).and_then(toml::Value::as_array) {
                Some(items) => items
                    .iter()
                    .enumerate()
                    .filter_map(|(i, t)| {
                        lookup(t.as_table()?, key).map(|v| (format!("{array}[{i}].{key}"), v))
                    })
                    .collect(),
                None => Vec::new(),
            }
        };
        for (k, v) in values {
            if nested {
                for (j, p) in v.as_array().into_iter().flatten().enumerate() {
                    pair(format!("{k}[{j}]"), p, len, meaning)?;
                }
            } else {
                pair(k, v, len, meaning)?;
            }
        }
    }
    Ok(())
}

/// The key a `serde` error is about: `path` is where the deserialiser stood, which for a
/// missing field is the table that lacks it, so the field's name is appended.
fn error_key(path: &str, message: &str) -> String {
    let field = message
        .strip_prefix("missing field `")
        .and_then(|rest| rest.split('`').next());
    match (path, field) {
        (".", Some(f)) => f.to_string(),
        (".", None) => "<root>".to_string(),
        (p, Some(f)) => format!("{p}.{f}"),
        (p, None) => p.to_string(),
    }
}

/// Rewrites the few parser messages that speak of Rust types instead of the file.
fn error_message(message: &str) -> String {
    if message.starts_with("data did not match any variant of untagged enum Scalar") {
        return "invalid type: expected a number or a list of numbers".to_string();
    }
    if message == "wanted string or table" {
        return "invalid type: expected a name in quotes (see docs/scenario-format.md)".to_string();
    }
    // "expected struct NoiseSpec" names a Rust type; the file has tables.
    match message.split_once("expected struct ") {
        Some((head, rest)) => {
            let tail = rest.trim_start_matches(|ch: char| ch.is_alphanumeric() || ch == '_');
            format!("{head}expected a table{tail}")
        }
        None => message.to_string(),
    }
}

/// Parses scenario text into the user-facing [`spec::ScenarioSpec`] (no value checks).
///
/// # Errors
/// [`Error::Scenario`] with the dotted key of the offending entry (`belief.initial[1].std`;
/// `<file>` for syntax errors) and the parser's message with line and column.
pub fn parse(text: &str, path: &Path) -> Result<spec::ScenarioSpec> {
    let err = |key: String, message: String| Error::Scenario {
        file: path.to_path_buf(),
        key,
        message,
    };
    let locate = |message: String, span: Option<std::ops::Range<usize>>| -> String {
        match span {
            Some(span) => {
                // Spans are byte offsets; step back to a character boundary to be safe.
                let mut at = span.start.min(text.len());
                while !text.is_char_boundary(at) {
                    at -= 1;
                }
                let before = &text[..at];
                let line = before.matches('\n').count() + 1;
                let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
                format!("{message} (line {line}, column {col})")
            }
            None => message,
        }
    };
    let syntax = |e: &toml::de::Error| {
        let mut message = e.message().trim().to_string();
        // The parser says "duplicate key" without the key; its span covers the key.
        if message == "duplicate key" {
            if let Some(name) = e.span().and_then(|r| text.get(r)) {
                message = format!("duplicate key `{}`", name.trim());
            }
        }
        err("<file>".into(), locate(message, e.span()))
    };
    let de = toml::de::Deserializer::parse(text).map_err(|e| syntax(&e))?;
    // A value `toml::Value` cannot hold (an integer beyond i64) fails here; the typed pass
    // below then names its key.
    let table: Result<toml::Table, _> = text.parse();
    if let Ok(table) = &table {
        check_shapes(table, &err)?;
    }
    let spec = serde_path_to_error::deserialize(de).map_err(|e| {
        let message = e.inner().message().trim();
        let key = error_key(&e.path().to_string(), message);
        err(key, locate(error_message(message), e.inner().span()))
    })?;
    match table {
        Ok(_) => Ok(spec),
        Err(e) => Err(syntax(&e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn goal(settle_rise: f64) -> Goal {
        Goal {
            state: vec![0.0, 0.0],
            radius: 0.25,
            probability: 0.9,
            settle_rise,
        }
    }

    #[test]
    fn the_settled_goal_test_waits_one_step_after_a_jump_and_not_after_a_slow_rise() {
        let g = goal(DEFAULT_SETTLE_RISE);
        // A jump across the threshold (0.62 → 0.98): not yet; one step later, still above: yes.
        assert!(!g.passed(0.98, 0.62));
        assert!(g.passed(0.99, 0.98));
        assert!(g.passed(0.91, 0.98), "a fall that stays above passes");
        // A slow rise across it (0.88 → 0.91, within settle_rise): at once, as the paper.
        assert!(g.passed(0.91, 0.88));
        assert!(
            g.passed(0.929, 0.88),
            "a rise just below settle_rise passes"
        );
        assert!(!g.passed(0.9301, 0.88));
        // Never at or below the threshold, whatever came before.
        assert!(!g.passed(0.9, 0.95));
        assert!(!g.passed(0.5, 0.99));
        // The first step (previous = p): the paper's test.
        assert!(g.passed(0.95, 0.95));
        // settle_rise = 1 is the paper's test: the first step above the threshold.
        let paper = goal(1.0);
        assert!(paper.passed(1.0, 0.0));
        assert!(!paper.passed(0.9, 0.0));
        // settle_rise = 0: every rise across the threshold waits one step.
        let strict = goal(0.0);
        assert!(!strict.passed(0.905, 0.9));
        assert!(strict.passed(0.905, 0.905));
    }
}
