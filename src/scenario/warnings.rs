//! Warnings about a valid scenario: values that are allowed but usually a mistake (a unit
//! slip, a degenerate particle count, modes no landmark can tell apart, a landmark inside an
//! obstacle). `slap check` prints them, every run records them in `run.json`
//! (`warnings`), and `--deny-warnings` turns them into errors for scripted use. None of them
//! changes what a run does.

use super::Scenario;
use crate::belief::ComponentKind;
use serde::Serialize;

/// A control period above this (s) is probably milliseconds typed as seconds.
pub const WARN_DT_ABOVE: f64 = 1.0;
/// A bearing noise σ0 above this (rad, ≈ 29°) is probably degrees typed as radians.
pub const WARN_BEARING_SIGMA0_ABOVE: f64 = 0.5;
/// Fewer particles than this cannot represent a prior.
pub const WARN_PARTICLES_BELOW: usize = 50;

/// One warning: the key it is about and what is suspicious.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Warning {
    /// Dotted key, as in scenario errors.
    pub key: String,
    /// What is suspicious about its value, and what was probably meant.
    pub message: String,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "`{}`: {}", self.key, self.message)
    }
}

/// The warnings of a validated scenario, in a fixed order.
pub fn warnings(sc: &Scenario) -> Vec<Warning> {
    warnings_given(sc, super::certify::certainty_bound_of(sc))
}

/// [`warnings`] with the certainty bound of `sc` already computed
/// ([`certainty_bound_of`](super::certify::certainty_bound_of), which forecasts every source
/// and may take up to a second): for a caller that shows the bound too.
pub fn warnings_given(sc: &Scenario, bound: Option<f64>) -> Vec<Warning> {
    let mut out = Vec::new();
    let mut warn = |key: &str, message: String| {
        out.push(Warning {
            key: key.to_string(),
            message,
        })
    };
    if sc.dt > WARN_DT_ABOVE {
        warn(
            "dt",
            format!(
                "dt = {} s is a long control period (dt is in seconds: did you mean {} s?)",
                sc.dt,
                sc.dt / 1000.0
            ),
        );
    }
    if let Some(rb) = sc.sensor.as_range_bearing() {
        if rb.bearing.sigma0 > WARN_BEARING_SIGMA0_ABOVE {
            warn(
                "sensor.bearing.sigma0",
                format!(
                    "σ0 = {} rad is {:.0}° of bearing noise (bearings are in radians: did you mean \
                     {:.4} rad = {} degrees?)",
                    rb.bearing.sigma0,
                    rb.bearing.sigma0.to_degrees(),
                    rb.bearing.sigma0.to_radians(),
                    rb.bearing.sigma0
                ),
            );
        }
    }
    let n = sc.belief.particles;
    if n < WARN_PARTICLES_BELOW {
        let noun = if n == 1 { "particle" } else { "particles" };
        warn(
            "belief.particles",
            format!(
                "{n} {noun} cannot represent a belief (the filter degenerates to a point); use at \
                 least {WARN_PARTICLES_BELOW}, typically hundreds"
            ),
        );
    }
    modes_apart(sc, &mut warn);
    for (i, l) in sc.landmarks.iter().enumerate() {
        if let Some(o) = sc
            .world
            .obstacles
            .iter()
            .find(|o| o.polygon.contains(*l) && o.appears_at <= 0.0)
        {
            warn(
                &format!("landmarks[{i}].position"),
                format!(
                    "{l:?} lies inside obstacle `{}` (a landmark is usually on a wall or in the open)",
                    o.polygon.name()
                ),
            );
        }
    }
    if let Some((_, why)) = bound.and_then(|b| super::certify::out_of_reach_at(sc, b)) {
        let then = if sc.planner.certainty_check {
            "a run stops `goal_uncertain` before its first step (`planner.certainty_check = false` sends the robot anyway)"
        } else {
            "the robot is sent anyway (`planner.certainty_check = false`)"
        };
        warn("goal.probability", format!("{why}; {then}"));
    }
    if let Some((b, share)) =
        bound.and_then(|b| super::certify::barely_within_reach(sc, b).map(|s| (b, s)))
    {
        warn(
            "goal.probability",
            format!(
                "{} is barely within reach: an optimistic bound reaches {b:.3} at best, a \
                 miss chance of {:.3}, {:.0} % of the {:.3} the goal test allows; expect runs \
                 to end `goal_uncertain` (a larger goal.radius, a lower goal.probability or a \
                 landmark nearer the goal gives room; docs/scenario-format.md)",
                sc.goal.probability,
                1.0 - b,
                100.0 * share,
                1.0 - sc.goal.probability
            ),
        );
    }
    if sc.max_steps < sc.planner.horizon {
        warn(
            "max_steps",
            format!(
                "{} steps end the run before the planned arrival at step K = {} (planner.horizon)",
                sc.max_steps, sc.planner.horizon
            ),
        );
    }
    out
}

/// A multi-modal prior needs readings that differ between its modes: with no landmark, or
/// none within `max_range` of a mode's centre or of the goal, nothing may ever tell the
/// modes apart.
fn modes_apart(sc: &Scenario, warn: &mut impl FnMut(&str, String)) {
    let comps = &sc.belief.initial.components;
    if comps.len() < 2 {
        return;
    }
    let centre = |k: &ComponentKind| match k {
        ComponentKind::Gaussian { mean, .. } => [mean[0], mean[1]],
        ComponentKind::Uniform { low, high } => {
            [(low[0] + high[0]) / 2.0, (low[1] + high[1]) / 2.0]
        }
    };
    if sc.landmarks.is_empty() {
        warn(
            "belief.initial",
            format!(
                "a prior of {} components and no landmark: no reading can ever tell its modes apart",
                comps.len()
            ),
        );
        return;
    }
    let Some(range) = sc.sensor.as_range_bearing().and_then(|s| s.max_range) else {
        return;
    };
    let goal = [sc.goal.state[0], sc.goal.state[1]];
    let near = |p: [f64; 2]| {
        sc.landmarks
            .iter()
            .any(|l| (l[0] - p[0]).hypot(l[1] - p[1]) <= range)
    };
    for (i, c) in comps.iter().enumerate() {
        let p = centre(&c.kind);
        if !near(p) && !near(goal) {
            warn(
                &format!("belief.initial[{i}]"),
                format!(
                    "no landmark within sensor.max_range = {range} m of this mode's centre {p:?} \
                     or of the goal: the modes may never be told apart"
                ),
            );
        }
    }
}
