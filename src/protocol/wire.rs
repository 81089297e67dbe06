//! The wire format of the controller's interfaces: how the numbers a robot stack sends
//! (controls, sensor readings, obstacle detections) become the controller's inputs, and how
//! its answers (decisions, filter diagnostics, status, belief) are written. `slap serve`
//! ([`super::Session`], `docs/protocol.md`) and the Python package both go through these
//! functions, so the two interfaces check the same things and say the same.
//!
//! Every check names the offending key (`z[3]`, `detections[1].centre`), so a client can
//! fix its message; nothing here panics on what a client sends.

use crate::controller::{Agent, Controller, Decision, Hold, Observed, PlanSummary, Status};
use crate::model::{MotionModel, Readings};
use crate::scenario::Scenario;
use crate::world::Measurement;
use serde::{Deserialize, Serialize};

/// What kind of problem a request had; the `code` of an error response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// The line is not JSON (or not UTF-8 text).
    Parse,
    /// The JSON is not a request object: no `op`, a field of the wrong type, a missing or
    /// unknown field.
    InvalidRequest,
    /// `op` names no request of this protocol version.
    UnknownRequest,
    /// A request that needs the controller before `reset` made one.
    NotReady,
    /// Values that do not fit the scenario: wrong sizes, NaN or infinity, negative times,
    /// a detection of a map obstacle.
    InvalidInput,
    /// The line is longer than [`super::MAX_REQUEST_BYTES`].
    TooLarge,
    /// The goal cannot be reached from the estimate within the horizon.
    GoalUnreachable,
    /// A NaN or infinity arose inside the controller (the controller is kept; the client
    /// decides whether to `reset`).
    NonFinite,
    /// The planner's solver failed.
    Solver,
    /// Any other failure of the controller.
    Failed,
}

/// A request that could not be served: its [`ErrorCode`], the offending key if one is to
/// blame, and what is wrong.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[error("{}{message}", key.as_ref().map(|k| format!("`{k}`: ")).unwrap_or_default())]
pub struct WireError {
    /// What kind of problem.
    pub code: ErrorCode,
    /// The offending key, dotted with indices (`detections[1].centre`), if one is to blame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl WireError {
    /// An [`ErrorCode::InvalidInput`] error about `key`.
    pub fn input(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            code: ErrorCode::InvalidInput,
            key: Some(key.into()),
            message: message.into(),
        }
    }
}

impl From<crate::Error> for WireError {
    fn from(e: crate::Error) -> Self {
        use crate::Error;
        let code = match &e {
            Error::InvalidInput(_) | Error::Scenario { .. } | Error::Geometry(_) => {
                ErrorCode::InvalidInput
            }
            Error::GoalUnreachable { .. } => ErrorCode::GoalUnreachable,
            Error::NonFinite { .. } => ErrorCode::NonFinite,
            Error::Solver(_) => ErrorCode::Solver,
            _ => ErrorCode::Failed,
        };
        let key = match &e {
            Error::Scenario { key, .. } => Some(key.clone()),
            _ => None,
        };
        Self {
            code,
            key,
            message: e.to_string(),
        }
    }
}

/// `Err` naming `key[k]` for the first NaN or infinite entry of `values`.
fn finite(key: &str, values: &[f64]) -> Result<(), WireError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(WireError::input(
            format!("{key}[{k}]"),
            format!("must be a finite number, got {}", values[k]),
        )),
        None => Ok(()),
    }
}

/// A time `t` (s since the start of the mission): finite and not negative.
///
/// # Errors
/// [`ErrorCode::InvalidInput`] naming `key`.
pub fn time(key: &str, t: f64) -> Result<f64, WireError> {
    if t.is_finite() && t >= 0.0 {
        Ok(t)
    } else {
        Err(WireError::input(
            key,
            format!("must be a finite time in seconds, at least 0; got {t}"),
        ))
    }
}

/// The control `u` the robot applied: `n_u` finite numbers.
///
/// # Errors
/// [`ErrorCode::InvalidInput`] naming `control` or `control[k]`.
pub fn control(model: &dyn MotionModel, u: &[f64]) -> Result<Vec<f64>, WireError> {
    let nu = model.control_dim();
    if u.len() != nu {
        return Err(WireError::input(
            "control",
            format!(
                "must have {nu} entries (the controls of `{}`), got {}",
                model.name(),
                u.len()
            ),
        ));
    }
    finite("control", u)?;
    Ok(u.to_vec())
}

/// The readings received after the control: the one place where what a client sends
/// becomes the controller's [`Readings`].
///
/// `z` has one entry per reading slot of the sensor (`dim_z`, slot meaning as the
/// sensor defines it: for `range_bearing`, slots `2k` and `2k + 1` are the range (m) and
/// bearing (rad) of landmark `k`). A slot is received when its entry is a number and, if
/// `mask` is given, `mask[k]` is true; `None` (JSON `null`) marks a slot not received.
/// Received entries must be finite; a slot not received is passed to the filter as 0 and
/// never read.
///
/// # Errors
/// [`ErrorCode::InvalidInput`] naming `z`, `mask`, `z[k]`.
pub fn readings(
    dim_z: usize,
    z: &[Option<f64>],
    mask: Option<&[bool]>,
) -> Result<Readings, WireError> {
    if z.len() != dim_z {
        return Err(WireError::input(
            "z",
            format!(
                "must have {dim_z} entries (one per reading slot of the sensor), got {}",
                z.len()
            ),
        ));
    }
    if let Some(m) = mask {
        if m.len() != dim_z {
            return Err(WireError::input(
                "mask",
                format!("must have {dim_z} entries, like `z`, got {}", m.len()),
            ));
        }
    }
    let mut out = Readings::none(dim_z);
    for (k, v) in z.iter().enumerate() {
        let wanted = mask.and_then(|m| m.get(k)).copied().unwrap_or(true);
        match v {
            Some(v) if wanted || v.is_finite() => {
                if !v.is_finite() {
                    return Err(WireError::input(
                        format!("z[{k}]"),
                        format!(
                            "a received reading must be a finite number, got {v} \
                             (mark a missing one with null or mask[{k}] = false)"
                        ),
                    ));
                }
                out.z[k] = *v;
                out.mask[k] = wanted;
            }
            // Not received (a NaN placeholder under mask = false is not read either).
            _ => {}
        }
    }
    Ok(out)
}

/// One obstacle detection as a client sends it: the centroid (m) and the orientation (rad)
/// relative to the polygon as written in the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Detection {
    /// Centroid `[x, y]` (m).
    pub centre: [f64; 2],
    /// Orientation (rad) relative to the polygon as written; 0 if omitted.
    #[serde(default)]
    pub angle: f64,
}

/// Obstacle detections, indexed like the scenario's obstacles (`None`: not detected), as
/// the tracker takes them. Only obstacles that move or appear are tracked: a detection of a
/// map obstacle is refused.
///
/// # Errors
/// [`ErrorCode::InvalidInput`] naming `detections` or `detections[i]…`.
pub fn detections(
    scenario: &Scenario,
    detections: &[Option<Detection>],
) -> Result<Vec<Option<Measurement>>, WireError> {
    let obstacles = &scenario.world.obstacles;
    if detections.len() != obstacles.len() {
        return Err(WireError::input(
            "detections",
            format!(
                "must have {} entries (one per obstacle of the scenario, null when not \
                 detected), got {}",
                obstacles.len(),
                detections.len()
            ),
        ));
    }
    detections
        .iter()
        .zip(obstacles)
        .enumerate()
        .map(|(i, (d, o))| {
            let Some(d) = d else { return Ok(None) };
            if o.is_map() {
                return Err(WireError::input(
                    format!("detections[{i}]"),
                    format!(
                        "obstacle `{}` is part of the map (it neither moves nor appears): \
                         send null for it",
                        o.polygon.name()
                    ),
                ));
            }
            finite(&format!("detections[{i}].centre"), &d.centre)?;
            if !d.angle.is_finite() {
                return Err(WireError::input(
                    format!("detections[{i}].angle"),
                    format!("must be a finite angle in radians, got {}", d.angle),
                ));
            }
            Ok(Some(Measurement {
                centre: d.centre,
                angle: d.angle,
            }))
        })
        .collect()
}

/// A decision as the interfaces report it (the parts a run record keeps).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DecisionReply {
    /// `u_t`, to apply now.
    pub control: Vec<f64>,
    /// Why the control is zero, if the robot is held still.
    pub hold: Option<Hold>,
    /// The plan behind it (`None` when none was made).
    pub plan: Option<PlanSummary>,
    /// Wall-clock planning time (ms), when it planned.
    pub plan_time_ms: Option<f64>,
    /// Whether the decision counts as not converged.
    pub unconverged: bool,
    /// Notable events, in order.
    pub events: Vec<String>,
}

impl From<Decision> for DecisionReply {
    fn from(d: Decision) -> Self {
        Self {
            control: d.control,
            hold: d.hold,
            plan: d.summary,
            plan_time_ms: d.plan_time_ms,
            unconverged: d.unconverged,
            events: d.events,
        }
    }
}

/// The particle filter's diagnostics of one update.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FilterReply {
    /// Effective sample size after reweighting, before resampling.
    pub ess: f64,
    /// Whether it resampled.
    pub resampled: bool,
    /// Whether every likelihood underflowed.
    pub depleted: bool,
    /// Particles injected because no particle explained the readings.
    pub injected: usize,
    /// `ln p̂(z_t | z_{1:t−1})` (`null` when every likelihood was 0).
    pub log_evidence: f64,
    /// The best particle's `χ²` over the received readings.
    pub min_chi2: f64,
}

/// What an observation did, and where the belief stands after it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObservedReply {
    /// Filter diagnostics (`None` for a Gaussian belief).
    pub filter: Option<FilterReply>,
    /// Notable events.
    pub events: Vec<String>,
    /// `x̂` after the update.
    pub estimate: Vec<f64>,
    /// `P(b, r, x_g)` after the update.
    pub goal_probability: f64,
}

impl ObservedReply {
    /// The reply to an observation `o` of `controller`.
    pub fn new(o: Observed, controller: &Controller) -> Self {
        Self {
            filter: o.report.map(|r| FilterReply {
                ess: r.ess_before_resample,
                resampled: r.resampled,
                depleted: r.depleted,
                injected: r.injected,
                log_evidence: r.log_evidence,
                min_chi2: r.min_chi2,
            }),
            events: o.events,
            estimate: controller.estimate(),
            goal_probability: controller.goal_probability(),
        }
    }
}

/// Where the mission stands, from the controller's belief alone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatusReply {
    /// Reached, running, blocked or unreachable (tagged by `kind`).
    pub status: Status,
    /// `P(b, r, x_g)`.
    pub goal_probability: f64,
    /// `x̂`.
    pub estimate: Vec<f64>,
    /// Trace of the position covariance (m²).
    pub position_variance: f64,
}

impl StatusReply {
    /// The status of `controller` at time `now` (s).
    pub fn new(controller: &Controller, now: f64) -> Self {
        Self {
            status: controller.status(now),
            goal_probability: controller.goal_probability(),
            estimate: controller.estimate(),
            position_variance: controller.position_variance(),
        }
    }
}

/// The belief `b_t`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BeliefReply {
    /// Weighted particles: `states[i]` with weight `weights[i]`.
    Particles {
        /// Particle states (`n_x` numbers each).
        states: Vec<Vec<f64>>,
        /// Their normalised weights (all of them sum to 1; a subsample's do not).
        weights: Vec<f64>,
        /// How many particles the belief holds.
        total: usize,
    },
    /// One Gaussian.
    Gaussian {
        /// Mean.
        mean: Vec<f64>,
        /// Covariance, row by row.
        covariance: Vec<Vec<f64>>,
    },
}

impl BeliefReply {
    /// The belief of `controller`: every particle, or with `max`, every `⌈N / max⌉`-th one
    /// (the rule of the run records' particle pictures).
    pub fn new(controller: &Controller, max: Option<usize>) -> Self {
        match controller.belief_state() {
            crate::controller::Belief::Particles { particles, .. } => {
                let n = particles.len();
                let stride = max.map_or(1, |m| n.div_ceil(m.max(1)).max(1));
                let idx: Vec<usize> = (0..n).step_by(stride).collect();
                Self::Particles {
                    states: idx.iter().map(|&i| particles.state(i).to_vec()).collect(),
                    weights: idx
                        .iter()
                        .map(|&i| particles.weights().get(i).copied().unwrap_or(0.0))
                        .collect(),
                    total: n,
                }
            }
            crate::controller::Belief::Gaussian { belief, .. } => Self::Gaussian {
                mean: belief.mean.clone(),
                covariance: belief
                    .cov
                    .row_iter()
                    .map(|r| r.iter().copied().collect())
                    .collect(),
            },
        }
    }
}

/// What a client needs to know of the scenario to talk to its controller.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioInfo {
    /// Scenario name.
    pub name: String,
    /// Control period (s): the time one control is applied.
    pub dt: f64,
    /// The scenario's step limit.
    pub max_steps: usize,
    /// The scenario's seed (`reset` without a seed uses it).
    pub seed: u64,
    /// Motion model name.
    pub model: String,
    /// `n_x`.
    pub state_dim: usize,
    /// `n_u`: entries of a control.
    pub control_dim: usize,
    /// Index of the heading in the state, if it has one.
    pub heading_index: Option<usize>,
    /// The sensor.
    pub sensor: SensorInfo,
    /// The goal region.
    pub goal: GoalInfo,
    /// The obstacles, in the order of `observe_obstacles`' detections.
    pub obstacles: Vec<ObstacleInfo>,
    /// Whether obstacles move or appear (the controller then needs `observe_obstacles`).
    pub dynamic: bool,
}

/// The sensor of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorInfo {
    /// Sensor name.
    pub name: String,
    /// Reading slots: entries of `z`.
    pub dim_z: usize,
    /// Landmark positions (m).
    pub landmarks: Vec<[f64; 2]>,
}

/// The goal region of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GoalInfo {
    /// Goal state.
    pub state: Vec<f64>,
    /// Radius (m).
    pub radius: f64,
    /// The mission is reached when the goal probability exceeds this.
    pub probability: f64,
}

/// One obstacle of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObstacleInfo {
    /// Name.
    pub name: String,
    /// Part of the map (neither moves nor appears): never detected.
    pub map: bool,
    /// The polygon as written (m): detections give its centroid and orientation.
    pub polygon: Vec<[f64; 2]>,
}

impl ScenarioInfo {
    /// The information of `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        let model = scenario.robot.model.as_ref();
        Self {
            name: scenario.name.clone(),
            dt: scenario.dt,
            max_steps: scenario.max_steps,
            seed: scenario.seed,
            model: model.name().to_string(),
            state_dim: model.state_dim(),
            control_dim: model.control_dim(),
            heading_index: model.heading_index(),
            sensor: SensorInfo {
                name: scenario.sensor.name().to_string(),
                dim_z: scenario.sensor.dim_z(),
                landmarks: scenario.landmarks.clone(),
            },
            goal: GoalInfo {
                state: scenario.goal.state.clone(),
                radius: scenario.goal.radius,
                probability: scenario.goal.probability,
            },
            obstacles: scenario
                .world
                .obstacles
                .iter()
                .map(|o| ObstacleInfo {
                    name: o.polygon.name().to_string(),
                    map: o.is_map(),
                    polygon: o.polygon.vertices().to_vec(),
                })
                .collect(),
            dynamic: scenario.world.is_dynamic(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readings_of_the_wrong_size_name_the_key() {
        let e = readings(4, &[Some(1.0); 3], None).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("z"));
        let e = readings(2, &[Some(1.0); 2], Some(&[true])).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("mask"));
    }

    #[test]
    fn null_and_mask_mark_missing_readings_and_nan_is_refused_when_received() {
        let r = readings(
            3,
            &[Some(1.0), None, Some(f64::NAN)],
            Some(&[true, true, false]),
        )
        .unwrap();
        assert_eq!(r.mask, vec![true, false, false]);
        assert_eq!(r.z, vec![1.0, 0.0, 0.0]);
        let e = readings(2, &[Some(1.0), Some(f64::INFINITY)], None).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("z[1]"));
        assert_eq!(e.code, ErrorCode::InvalidInput);
    }

    #[test]
    fn times_must_be_finite_and_not_negative() {
        assert_eq!(time("t", 0.5), Ok(0.5));
        for bad in [-0.1, f64::NAN, f64::INFINITY] {
            assert!(time("t", bad).is_err());
        }
    }
}
