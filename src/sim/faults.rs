//! Faults injected into the closed loop (`[faults]` in a scenario, `docs/reliability.md`):
//! sensor dropout, outlier readings, a kidnapped robot, forced particle depletion, obstacle
//! track loss and planner failure. Each one the loop meets is recorded as an event on its
//! step (`"fault: …"`) and counted in [`FaultCounts`] (the run summary's `faults`).
//!
//! Times are seconds; a window `[start, end)` covers the steps `t` with
//! `start ≤ t·dt < end`, a point event `at` fires at the first step with `t·dt ≥ at`. All
//! random draws (which readings become outliers and their values) come from the run's
//! fault stream, so a faulty run is as reproducible as a clean one.

use super::record::FaultCounts;
use crate::model::MotionModel;
use crate::scenario::spec::FaultsSpec;
use crate::world::{Measurement, World};
use crate::{Error, Result};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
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
    fn contains(self, t: usize) -> bool {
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
        let fail = |key: String, message: String| Error::Scenario {
            file: file.to_path_buf(),
            key,
            message,
        };
        let time = |key: String, v: f64| -> Result<f64> {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(fail(key, format!("must be a finite time ≥ 0 (s), got {v}")))
            }
        };
        let window = |key: &str, start: f64, end: f64| -> Result<StepWindow> {
            let start = time(format!("{key}.start"), start)?;
            let end = time(format!("{key}.end"), end)?;
            if end <= start {
                return Err(fail(
                    format!("{key}.end"),
                    format!("must exceed start = {start} s, got {end} s"),
                ));
            }
            Ok(StepWindow {
                first: step_at(start, dt),
                end: step_at(end, dt),
            })
        };
        let mut out = Self::default();
        for (i, d) in spec.dropout.iter().enumerate() {
            let key = format!("faults.dropout[{i}]");
            let w = window(&key, d.start, d.end)?;
            let list = match &d.landmarks {
                None => (0..landmarks).collect(),
                Some(l) if l.is_empty() => {
                    return Err(fail(
                        format!("{key}.landmarks"),
                        "must list at least one landmark index (leave it out for every landmark)"
                            .into(),
                    ))
                }
                Some(l) => {
                    if let Some((j, bad)) = l.iter().enumerate().find(|(_, &v)| v >= landmarks) {
                        return Err(fail(
                            format!("{key}.landmarks[{j}]"),
                            format!(
                                "landmark {bad} does not exist: the scenario has {landmarks} (indices 0..{landmarks})"
                            ),
                        ));
                    }
                    l.clone()
                }
            };
            out.dropout.push(Dropout {
                window: w,
                landmarks: list,
            });
        }
        if let Some(o) = &spec.outliers {
            let key = "faults.outliers";
            if !(o.probability.is_finite() && o.probability > 0.0 && o.probability <= 1.0) {
                return Err(fail(
                    format!("{key}.probability"),
                    format!("must lie in (0, 1], got {}", o.probability),
                ));
            }
            let max_range = o.max_range.unwrap_or(DEFAULT_OUTLIER_MAX_RANGE);
            if !(max_range.is_finite() && max_range > 0.0) {
                return Err(fail(
                    format!("{key}.max_range"),
                    format!("must be a positive finite range (m), got {max_range}"),
                ));
            }
            let start = o.start.unwrap_or(0.0);
            let w = match o.end {
                Some(end) => window(key, start, end)?,
                None => StepWindow {
                    first: step_at(time(format!("{key}.start"), start)?, dt),
                    end: usize::MAX,
                },
            };
            out.outliers = Some(Outliers {
                window: w,
                probability: o.probability,
                max_range,
            });
        }
        for (i, k) in spec.kidnap.iter().enumerate() {
            let key = format!("faults.kidnap[{i}]");
            let at = time(format!("{key}.at"), k.at)?;
            if k.offset.len() < 2 || k.offset.len() > nx {
                return Err(fail(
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
                return Err(fail(
                    format!("{key}.offset[{j}]"),
                    format!(
                        "must be finite and within ±{} (m or rad), got {v}",
                        crate::scenario::MAX_COORDINATE
                    ),
                ));
            }
            out.kidnap.push(Kidnap {
                step: step_at(at, dt),
                offset: k.offset.clone(),
            });
        }
        for (i, d) in spec.depletion.iter().enumerate() {
            let at = time(format!("faults.depletion[{i}].at"), d.at)?;
            out.depletion.push(step_at(at, dt));
        }
        for (i, l) in spec.track_loss.iter().enumerate() {
            let key = format!("faults.track_loss[{i}]");
            let w = window(&key, l.start, l.end)?;
            let found = world
                .obstacles
                .iter()
                .position(|o| o.polygon.name() == l.obstacle);
            let obstacle = match found {
                Some(j) if !world.obstacles[j].is_map() => j,
                Some(_) => {
                    return Err(fail(
                        format!("{key}.obstacle"),
                        format!(
                            "obstacle `{}` is part of the known map (it neither moves nor appears): the tracker never measures it",
                            l.obstacle
                        ),
                    ))
                }
                None => {
                    let names: Vec<&str> =
                        world.obstacles.iter().map(|o| o.polygon.name()).collect();
                    return Err(fail(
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
            out.track_loss.push(TrackLoss {
                obstacle,
                name: l.obstacle.clone(),
                window: w,
            });
        }
        for (i, w) in spec.planner_failure.iter().enumerate() {
            out.planner_failure.push(window(
                &format!("faults.planner_failure[{i}]"),
                w.start,
                w.end,
            )?);
        }
        Ok(out)
    }
}

/// The faults of one run: the settings, the fault random stream and the counts so far.
#[derive(Debug, Clone)]
pub struct Faults<'a> {
    settings: &'a FaultSettings,
    rng: ChaCha8Rng,
    counts: FaultCounts,
}

impl<'a> Faults<'a> {
    /// The faults of a run, drawing from `rng` (the run's fault stream).
    pub fn new(settings: &'a FaultSettings, rng: ChaCha8Rng) -> Self {
        Self {
            settings,
            rng,
            counts: FaultCounts::default(),
        }
    }

    /// What was injected so far.
    pub fn counts(&self) -> FaultCounts {
        self.counts
    }

    /// Kidnapping at step `t`: adds the offset to the true state `x` (angles wrapped).
    pub fn kidnap(
        &mut self,
        t: usize,
        model: &dyn MotionModel,
        x: &mut [f64],
        events: &mut Vec<String>,
    ) {
        for k in self.settings.kidnap.iter().filter(|k| k.step == t) {
            for (v, d) in x.iter_mut().zip(&k.offset) {
                *v += d;
            }
            model.normalize(x);
            self.counts.kidnaps += 1;
            events.push(format!(
                "fault: kidnapped: the true state jumped by {:?} to {:?}",
                k.offset, x
            ));
        }
    }

    /// Sensor faults on the reading `z_{t+1}` taken after step `t`'s control: dropout masks
    /// the readings of the affected landmarks (range `2j`, bearing `2j + 1`), then each
    /// remaining visible reading becomes an outlier with the configured probability.
    pub fn corrupt_reading(
        &mut self,
        t: usize,
        z: &mut [f64],
        mask: &mut [bool],
        events: &mut Vec<String>,
    ) {
        let mut dropped = Vec::new();
        for d in self
            .settings
            .dropout
            .iter()
            .filter(|d| d.window.contains(t))
        {
            for &j in &d.landmarks {
                for k in [2 * j, 2 * j + 1] {
                    if let Some(m) = mask.get_mut(k) {
                        *m = false;
                    }
                }
                if !dropped.contains(&j) {
                    dropped.push(j);
                }
            }
        }
        if !dropped.is_empty() {
            self.counts.dropout_steps += 1;
            events.push(format!(
                "fault: sensor dropout: landmarks {dropped:?} give nothing"
            ));
        }
        if let Some(o) = self
            .settings
            .outliers
            .as_ref()
            .filter(|o| o.window.contains(t))
        {
            let mut replaced = 0;
            for (k, (v, m)) in z.iter_mut().zip(mask.iter()).enumerate() {
                // One draw per reading, visible or not, so the stream does not depend on
                // which readings are visible.
                let hit = self.rng.random::<f64>() < o.probability;
                let garbage = self.rng.random::<f64>();
                if *m && hit {
                    *v = if k % 2 == 0 {
                        garbage * o.max_range
                    } else {
                        (garbage * 2.0 - 1.0) * std::f64::consts::PI
                    };
                    replaced += 1;
                }
            }
            if replaced > 0 {
                self.counts.outlier_readings += replaced;
                events.push(format!("fault: {replaced} reading(s) replaced by outliers"));
            }
        }
    }

    /// Whether the filter update after step `t` is forced to deplete (recorded).
    pub fn force_depletion(&mut self, t: usize, events: &mut Vec<String>) -> bool {
        let hit = self.settings.depletion.contains(&t);
        if hit {
            self.counts.forced_depletions += 1;
            events.push("fault: forced depletion: every likelihood treated as underflowed".into());
        }
        hit
    }

    /// Track loss at step `t`: removes the measurements of the lost obstacles (their tracks
    /// coast on the constant-velocity prediction).
    pub fn drop_tracks(
        &mut self,
        t: usize,
        measurements: &mut [Option<Measurement>],
        events: &mut Vec<String>,
    ) {
        for l in self
            .settings
            .track_loss
            .iter()
            .filter(|l| l.window.contains(t))
        {
            if let Some(m) = measurements.get_mut(l.obstacle).filter(|m| m.is_some()) {
                *m = None;
                self.counts.track_loss_steps += 1;
                events.push(format!(
                    "fault: track loss: no measurement of obstacle `{}`, its track coasts",
                    l.name
                ));
            }
        }
    }

    /// A forced planner failure at step `t`, as the error the planner would give (the
    /// controller takes its safe fallback: zero control, at most a few steps in a row).
    /// Counted by [`Faults::count_planner_failure`] when it replaced a plan.
    pub fn planner_failure(&self, t: usize) -> Option<Error> {
        self.settings
            .planner_failure
            .iter()
            .any(|w| w.contains(t))
            .then(|| {
                Error::Solver(format!(
                    "injected fault: forced planner failure at step {t}"
                ))
            })
    }

    /// Counts one injected planner failure that replaced a plan.
    pub fn count_planner_failure(&mut self) {
        self.counts.planner_failures += 1;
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
