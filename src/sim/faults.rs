//! Faults injected into the closed loop (`[faults]` in a scenario, `docs/reliability.md`):
//! sensor dropout, outlier readings, a kidnapped robot, forced particle depletion, obstacle
//! track loss and planner failure. Each one the loop meets is recorded as an event on its
//! step (`"fault: …"`) and counted in [`FaultCounts`] (the run summary's `faults`). The
//! settings are the scenario's ([`FaultSettings`], validated in `scenario::faults`).
//!
//! All random draws (which readings become outliers and their values) come from the run's
//! fault stream, so a faulty run is as reproducible as a clean one.

use super::record::FaultCounts;
use crate::model::MotionModel;
pub use crate::scenario::faults::{
    Dropout, FaultSettings, Kidnap, Outliers, StepWindow, TrackLoss, DEFAULT_OUTLIER_MAX_RANGE,
};
use crate::world::Measurement;
use crate::Error;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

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
