//! The validated `[faults]` of a scenario (`docs/reliability.md`): what the simulated
//! environment injects into a run — sensor dropout, outlier readings, a kidnapped robot,
//! forced particle depletion, obstacle track loss and planner failure. The injection itself
//! is the environment's (`sim::faults`); these are only the settings, in steps.
//!
//! Times are seconds; a window `[start, end)` covers the steps `t` with
//! `start ≤ t·dt < end`, a point event `at` fires at the first step with `t·dt ≥ at`.

use super::spec::{DropoutSpec, FaultsSpec, KidnapSpec, OutliersSpec, TrackLossSpec};
use crate::world::World;
use crate::{Error, Result};
use std::path::Path;

/// Default largest garbage range of an outlier (m).
pub const DEFAULT_OUTLIER_MAX_RANGE: f64 = 10.0;

/// Steps `[first, end)` of a window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct StepWindow {
    /// First step inside.
    pub first: usize,
    /// First step after.
    pub end: usize,
}

impl StepWindow {
    /// Whether step `t` is inside.
    pub fn contains(self, t: usize) -> bool {
        (self.first..self.end).contains(&t)
    }
}

/// Sensor dropout: the listed landmarks give nothing in a window.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Dropout {
    /// Steps affected.
    pub window: StepWindow,
    /// Landmark indices (every landmark if the scenario listed none).
    pub landmarks: Vec<usize>,
}

/// Outlier readings: each visible reading is replaced by garbage with a probability.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Outliers {
    /// Steps affected.
    pub window: StepWindow,
    /// Probability per visible reading.
    pub probability: f64,
    /// Garbage ranges are uniform on `[0, max_range]` (m); bearings uniform on `(−π, π]`.
    pub max_range: f64,
}

/// A kidnapping: the true state jumps by `offset` at a step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Kidnap {
    /// Step it happens (after the motion of this step, before the reading).
    pub step: usize,
    /// Jump (position in m, heading in rad), as many entries as given.
    pub offset: Vec<f64>,
}

/// Track loss: the tracker gets no measurement of one obstacle in a window.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrackLoss {
    /// Obstacle index.
    pub obstacle: usize,
    /// Its name (for events).
    pub name: String,
    /// Steps affected.
    pub window: StepWindow,
}

/// The validated `[faults]` of a scenario (empty: no faults).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct FaultSettings {
    /// Sensor dropouts.
    pub dropout: Vec<Dropout>,
    /// Outlier readings.
    pub outliers: Option<Outliers>,
    /// Kidnappings.
    pub kidnap: Vec<Kidnap>,
    /// Steps whose filter update is forced to deplete.
    pub depletion: Vec<usize>,
    /// Track losses.
    pub track_loss: Vec<TrackLoss>,
    /// Windows in which every plan fails.
    pub planner_failure: Vec<StepWindow>,
}

/// The first step `t` with `t·dt ≥ time` (a tolerance of 1e-9 steps absorbs rounding).
fn step_at(time: f64, dt: f64) -> usize {
    let s = (time / dt - 1e-9).ceil();
    if s <= 0.0 {
        0
    } else if s >= usize::MAX as f64 {
        usize::MAX
    } else {
        s as usize
    }
}

impl FaultSettings {
    /// Whether any fault is configured.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Validates `[faults]` against the rest of the scenario: `dt` (s), state size `nx`,
    /// landmark count and the world (obstacle names).
    ///
    /// # Errors
    /// [`Error::Scenario`] naming `file`, the dotted key (`faults.dropout[1].end`) and the
    /// problem.
    pub fn validate(
        spec: Option<&FaultsSpec>,
        file: &Path,
        dt: f64,
        nx: usize,
        landmarks: usize,
        world: &World,
    ) -> Result<Self> {
        let Some(spec) = spec else {
            return Ok(Self::default());
        };
        let c = Check { file, dt };
        let mut out = Self::default();
        for (i, d) in spec.dropout.iter().enumerate() {
            out.dropout
                .push(c.dropout(&format!("faults.dropout[{i}]"), d, landmarks)?);
        }
        if let Some(o) = &spec.outliers {
            out.outliers = Some(c.outliers("faults.outliers", o)?);
        }
        for (i, k) in spec.kidnap.iter().enumerate() {
            out.kidnap
                .push(c.kidnap(&format!("faults.kidnap[{i}]"), k, nx)?);
        }
        for (i, d) in spec.depletion.iter().enumerate() {
            let at = c.time(format!("faults.depletion[{i}].at"), d.at)?;
            out.depletion.push(step_at(at, dt));
        }
        for (i, l) in spec.track_loss.iter().enumerate() {
            out.track_loss
                .push(c.track_loss(&format!("faults.track_loss[{i}]"), l, world)?);
        }
        for (i, w) in spec.planner_failure.iter().enumerate() {
            out.planner_failure.push(c.window(
                &format!("faults.planner_failure[{i}]"),
                w.start,
                w.end,
            )?);
        }
        Ok(out)
    }
}

/// The checks of one `[faults]` section: errors name `file` and the key; times become steps
/// of `dt`.
struct Check<'a> {
    file: &'a Path,
    dt: f64,
}

impl Check<'_> {
    fn fail(&self, key: String, message: String) -> Error {
        Error::Scenario {
            file: self.file.to_path_buf(),
            key,
            message,
        }
    }

    fn time(&self, key: String, v: f64) -> Result<f64> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.fail(key, format!("must be a finite time ≥ 0 (s), got {v}")))
        }
    }

    fn window(&self, key: &str, start: f64, end: f64) -> Result<StepWindow> {
        let start = self.time(format!("{key}.start"), start)?;
        let end = self.time(format!("{key}.end"), end)?;
        if end <= start {
            return Err(self.fail(
                format!("{key}.end"),
                format!("must exceed start = {start} s, got {end} s"),
            ));
        }
        Ok(StepWindow {
            first: step_at(start, self.dt),
            end: step_at(end, self.dt),
        })
    }

    fn dropout(&self, key: &str, d: &DropoutSpec, landmarks: usize) -> Result<Dropout> {
        let w = self.window(key, d.start, d.end)?;
        let list = match &d.landmarks {
            None => (0..landmarks).collect(),
            Some(l) if l.is_empty() => {
                return Err(self.fail(
                    format!("{key}.landmarks"),
                    "must list at least one landmark index (leave it out for every landmark)"
                        .into(),
                ))
            }
            Some(l) => {
                if let Some((j, bad)) = l.iter().enumerate().find(|(_, &v)| v >= landmarks) {
                    return Err(self.fail(
                        format!("{key}.landmarks[{j}]"),
                        format!(
                            "landmark {bad} does not exist: the scenario has {landmarks} (indices 0..{landmarks})"
                        ),
                    ));
                }
                l.clone()
            }
        };
        Ok(Dropout {
            window: w,
            landmarks: list,
        })
    }

    fn outliers(&self, key: &str, o: &OutliersSpec) -> Result<Outliers> {
        if !(o.probability.is_finite() && o.probability > 0.0 && o.probability <= 1.0) {
            return Err(self.fail(
                format!("{key}.probability"),
                format!("must lie in (0, 1], got {}", o.probability),
            ));
        }
        let max_range = o.max_range.unwrap_or(DEFAULT_OUTLIER_MAX_RANGE);
        if !(max_range.is_finite() && max_range > 0.0) {
            return Err(self.fail(
                format!("{key}.max_range"),
                format!("must be a positive finite range (m), got {max_range}"),
            ));
        }
        let start = o.start.unwrap_or(0.0);
        let w = match o.end {
            Some(end) => self.window(key, start, end)?,
            None => StepWindow {
                first: step_at(self.time(format!("{key}.start"), start)?, self.dt),
                end: usize::MAX,
            },
        };
        Ok(Outliers {
            window: w,
            probability: o.probability,
            max_range,
        })
    }

    fn kidnap(&self, key: &str, k: &KidnapSpec, nx: usize) -> Result<Kidnap> {
        let at = self.time(format!("{key}.at"), k.at)?;
        if k.offset.len() < 2 || k.offset.len() > nx {
            return Err(self.fail(
                format!("{key}.offset"),
                format!(
                    "must have 2 entries [dx, dy] (m){}, got {}",
                    if nx > 2 {
                        format!(" or {nx} with the heading jump (rad)")
                    } else {
                        String::new()
                    },
                    k.offset.len()
                ),
            ));
        }
        if let Some((j, v)) = k
            .offset
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite() || v.abs() > crate::scenario::MAX_COORDINATE)
        {
            return Err(self.fail(
                format!("{key}.offset[{j}]"),
                format!(
                    "must be finite and within ±{} (m or rad), got {v}",
                    crate::scenario::MAX_COORDINATE
                ),
            ));
        }
        Ok(Kidnap {
            step: step_at(at, self.dt),
            offset: k.offset.clone(),
        })
    }

    fn track_loss(&self, key: &str, l: &TrackLossSpec, world: &World) -> Result<TrackLoss> {
        let w = self.window(key, l.start, l.end)?;
        let found = world
            .obstacles
            .iter()
            .position(|o| o.polygon.name() == l.obstacle);
        let obstacle = match found {
            Some(j) if !world.obstacles[j].is_map() => j,
            Some(_) => {
                return Err(self.fail(
                    format!("{key}.obstacle"),
                    format!(
                        "obstacle `{}` is part of the known map (it neither moves nor appears): the tracker never measures it",
                        l.obstacle
                    ),
                ))
            }
            None => {
                let names: Vec<&str> = world.obstacles.iter().map(|o| o.polygon.name()).collect();
                return Err(self.fail(
                    format!("{key}.obstacle"),
                    format!(
                        "no obstacle is named `{}` (the obstacles are: {})",
                        l.obstacle,
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                ));
            }
        };
        Ok(TrackLoss {
            obstacle,
            name: l.obstacle.clone(),
            window: w,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_of_times() {
        assert_eq!(step_at(0.0, 0.2), 0);
        assert_eq!(step_at(0.6, 0.2), 3); // 0.6/0.2 = 2.9999999999999996
        assert_eq!(step_at(0.61, 0.2), 4);
        assert_eq!(step_at(1e300, 1e-3), usize::MAX);
        let w = StepWindow { first: 2, end: 4 };
        assert!(!w.contains(1) && w.contains(2) && w.contains(3) && !w.contains(4));
    }
}
