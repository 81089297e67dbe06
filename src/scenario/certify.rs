//! Whether the goal can be certified at all, judged before the first step (issue 13).
//!
//! The loop stops when the goal probability `P(b_t, r, x_g)` passes `goal.probability`
//! (SPEC §5). Some scenarios ask for more certainty than any belief can reach at the goal:
//! no landmark is near enough for its readings, or the process noise spreads the belief
//! faster than they narrow it. A robot sent there anyway drives to the goal, parks, and is
//! stopped `goal_uncertain` many steps later — on a wide belief, which near a polygon is
//! how a robot ends up in contact for many steps (`lu-shapes-s1-007`: no landmark, 14 steps
//! in contact before the verdict).
//!
//! The test is the generator's certainty bound ([`crate::belief::certainty_bound`]), from
//! what the controller knows — the prior, the models, the landmarks, the goal — never from
//! the true state: the best, over
//!
//! - each prior component alone (as if the robot knew it was in that one), and
//! - a point belief at every landmark (a localisation there at no cost, held from the step
//!   the straight line from the nearest component's centre reaches it at full speed),
//!
//! of the linear-Gaussian forecast moved along the straight line to the goal at full speed
//! and then parked there (its best step). Every choice is optimistic — no obstacle lengthens
//! a way, no reading is missed, a point belief is better than any filter holds — so a goal
//! probability above the bound is out of reach of every controller under the linearised
//! models. The verdict needs the bound below `goal.probability − `[`CERTAINTY_MARGIN`]: the
//! particle filter's goal probability is a sampled mass, and a uniform prior's component is
//! forecast as the Gaussian of its variance.

use crate::belief::{certainty_bound, ComponentKind, InitialBelief, FORECAST_PARK_STEPS};
use crate::scenario::Scenario;
use nalgebra::DMatrix;

/// How far below `goal.probability` the certainty bound must be for the verdict before the
/// first step (a probability).
pub const CERTAINTY_MARGIN: f64 = 0.05;

/// Most forecast work the bound may take, in steps × readings summed over its sources
/// (about 1 s on the machine of `docs/performance.md`, 45 ns each); a scenario that would
/// take more is not judged (`None`: no verdict, the robot is sent).
pub const MAX_BOUND_WORK: usize = 20_000_000;

/// The certainty bound of `sc` (the module's doc), `None` when the model cannot bound its
/// planar speed, the prior has no component, or the forecast would take more than
/// [`MAX_BOUND_WORK`].
pub fn certainty_bound_of(sc: &Scenario) -> Option<f64> {
    let model = sc.robot.model.as_ref();
    let speed = model.max_planar_speed().filter(|s| *s > 0.0)?;
    let n = model.state_dim();
    let components = component_moments(&sc.belief.initial, n);
    if components.is_empty() {
        return None;
    }
    let centres: Vec<[f64; 2]> = components.iter().map(|(c, _)| *c).collect();
    let mut sources: Vec<([f64; 2], DMatrix<f64>, usize)> =
        components.into_iter().map(|(c, s)| (c, s, 0)).collect();
    for l in &sc.landmarks {
        let nearest = centres
            .iter()
            .map(|c| (c[0] - l[0]).hypot(c[1] - l[1]))
            .fold(f64::INFINITY, f64::min);
        let before = (nearest / (speed * sc.dt) - 1e-9).ceil().max(0.0) as usize;
        sources.push((*l, DMatrix::zeros(n, n), before));
    }
    let goal = [sc.goal.state[0], sc.goal.state[1]];
    let park = FORECAST_PARK_STEPS.min(sc.max_steps);
    let work: usize = sources
        .iter()
        .map(|(at, _, _)| {
            let d = (goal[0] - at[0]).hypot(goal[1] - at[1]);
            let steps = (d / (speed * sc.dt)).ceil().min(sc.max_steps as f64) as usize;
            (steps + park).saturating_mul(sc.sensor.dim_z().max(1))
        })
        .fold(0usize, usize::saturating_add);
    if work > MAX_BOUND_WORK {
        return None;
    }
    Some(certainty_bound(
        model,
        sc.sensor.as_ref(),
        sc.dt,
        &sc.goal.state,
        sc.goal.radius,
        &sources,
        sc.max_steps,
    ))
}

/// Each prior component's planar centre and second moment about it (`n × n`): a Gaussian's
/// `std²`, a box's `(high − low)²/12` on the diagonal, 0 for the components it does not
/// give. The sources of the certainty bounds here and in the generator's solvability test.
pub fn component_moments(initial: &InitialBelief, n: usize) -> Vec<([f64; 2], DMatrix<f64>)> {
    initial
        .components
        .iter()
        .map(|c| {
            let (centre, var): ([f64; 2], Vec<f64>) = match &c.kind {
                ComponentKind::Gaussian { mean, std } => {
                    ([mean[0], mean[1]], std.iter().map(|s| s * s).collect())
                }
                ComponentKind::Uniform { low, high } => (
                    [(low[0] + high[0]) / 2.0, (low[1] + high[1]) / 2.0],
                    low.iter()
                        .zip(high)
                        .map(|(a, b)| (b - a) * (b - a) / 12.0)
                        .collect(),
                ),
            };
            let mut s = DMatrix::zeros(n, n);
            for (i, v) in var.iter().take(n).enumerate() {
                s[(i, i)] = *v;
            }
            (centre, s)
        })
        .collect()
}

/// Why the goal of `sc` cannot be certified (the bound and the reason in words), or `None`
/// when the bound reaches within [`CERTAINTY_MARGIN`] of `goal.probability`, cannot be
/// computed, or is 0 because no source's way fits in `max_steps` (a time limit shorter than
/// the way is the user's to choose: the run stops at `max_steps`, as without the check).
pub fn out_of_reach(sc: &Scenario) -> Option<(f64, String)> {
    out_of_reach_at(sc, certainty_bound_of(sc)?)
}

/// [`out_of_reach`] for the certainty bound `bound` of `sc` ([`certainty_bound_of`]).
pub fn out_of_reach_at(sc: &Scenario, bound: f64) -> Option<(f64, String)> {
    let thr = sc.goal.probability;
    (bound > 0.0 && bound < thr - CERTAINTY_MARGIN).then(|| {
        let what = if sc.landmarks.is_empty() {
            "the sensor has no landmark, and the prior moved straight to the goal at full speed"
        } else {
            "a belief that is one prior component alone or a point at a landmark, moved straight to the goal at full speed and parked there,"
        };
        (
            bound,
            format!(
                "the goal probability {thr} is out of reach: {what} reaches {bound:.3} at best \
                 (linear-Gaussian forecast, an optimistic bound)"
            ),
        )
    })
}

/// A goal whose certainty bound leaves a miss chance `1 − B` of at least this share of the
/// `1 − goal.probability` the goal test allows is *barely within reach*
/// ([`barely_within_reach`]).
///
/// Measured on the project's generated suite (`docs/robustness.md`, session 31: 552 runs of
/// its 184 solvable scenarios at `d75828f`): at a share of at least 0.3, 8 of 39 runs (13
/// scenarios) succeeded; below 0.01, 415 of 435; in between, 64 of 78.
pub const BARELY_WITHIN_REACH_SHARE: f64 = 0.3;

/// The share `(1 − B) / (1 − goal.probability)` for the certainty bound `bound` of `sc`, when
/// it is at least [`BARELY_WITHIN_REACH_SHARE`] and the goal is not out of reach
/// ([`out_of_reach_at`]): the bound is optimistic (a point belief at a landmark, straight
/// lines), so a goal it passes by little is one the loop mostly cannot certify either, and
/// its runs end `goal_uncertain` after a detour or two. `None` for a bound of 0 (no way fits
/// in `max_steps`) or a goal probability of 1 or more.
pub fn barely_within_reach(sc: &Scenario, bound: f64) -> Option<f64> {
    let thr = sc.goal.probability;
    if bound <= 0.0 || thr >= 1.0 || out_of_reach_at(sc, bound).is_some() {
        return None;
    }
    let share = (1.0 - bound) / (1.0 - thr);
    (share >= BARELY_WITHIN_REACH_SHARE).then_some(share)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::generate::{generate, Family};

    /// The bound is optimistic against the generator's (which follows the body's ways round
    /// the true polygons, and moves a landmark-less prior rigidly as a whole): below it by
    /// less than half the margin where both exist (0.019 at most on these 72 scenarios:
    /// `near-obstacles-s2-003`, a box prior), and a scenario it turns away the generator
    /// calls unsolvable.
    #[test]
    fn the_bound_is_as_optimistic_as_the_generators_and_refuses_only_unsolvable_goals() {
        let (mut refused, mut compared, mut worst) = (0, 0, (0.0_f64, String::new()));
        for family in Family::ALL {
            for seed in [1, 2] {
                for index in 0..4 {
                    let g = generate(family, seed, index).unwrap();
                    let sc = g.spec.validate().unwrap();
                    let solv = &g.entry.solvability;
                    let ours = certainty_bound_of(&sc).unwrap();
                    let theirs = solv.goal_certainty_bound.or(solv.prior_goal_probability);
                    if let Some(theirs) = theirs {
                        compared += 1;
                        if ours > 0.0 && theirs - ours > worst.0 {
                            worst = (theirs - ours, sc.name.clone());
                        }
                    }
                    if out_of_reach(&sc).is_some() {
                        refused += 1;
                        assert!(!solv.solvable, "{} refused, solvable", sc.name);
                    }
                }
            }
        }
        // Below it only by the forecast's approximations (a box prior as the Gaussian of its
        // variance, the straight line's readings against the way's): well inside the margin.
        assert!(worst.0 < 0.5 * CERTAINTY_MARGIN, "{worst:?}");
        assert!(compared >= 60, "{compared}");
        assert!(refused >= 3, "{refused}");
    }

    /// A scenario whose forecast would take more than [`MAX_BOUND_WORK`] is not judged
    /// (no verdict, at once) rather than held up: 600 landmarks along a 400 m way.
    #[test]
    fn a_bound_too_costly_to_forecast_is_not_judged() {
        let mut spec =
            crate::scenario::ScenarioSpec::point_robot("certify", [0.0, 0.0], [400.0, 0.0]);
        spec.max_steps = 20_000;
        spec.planner.horizon = 5_000;
        spec.landmarks = (0..600)
            .map(|i| crate::scenario::spec::LandmarkSpec {
                position: [i as f64 * 0.66, if i % 2 == 0 { 2.0 } else { -2.0 }],
            })
            .collect();
        let sc = spec.validate().unwrap();
        assert_eq!(certainty_bound_of(&sc), None);
        assert!(out_of_reach(&sc).is_none());
        // A tenth of the way is judged.
        spec.goal.state = vec![40.0, 0.0];
        spec.landmarks.truncate(60);
        assert!(certainty_bound_of(&spec.validate().unwrap()).is_some());
    }

    /// Without landmarks nothing narrows the belief: a prior as wide as the goal region is
    /// refused, one a tenth as wide is sent; within the margin below the goal probability,
    /// the robot is sent.
    #[test]
    fn a_wide_prior_without_landmarks_is_refused_and_a_narrow_one_is_not() {
        let with_std = |std: f64, p: f64| {
            let mut spec =
                crate::scenario::ScenarioSpec::point_robot("certify", [0.0, 0.0], [2.0, 0.0]);
            spec.belief.initial[0].std = Some(vec![std, std]);
            spec.landmarks.clear();
            spec.goal.radius = 0.2;
            spec.goal.probability = p;
            spec.validate().unwrap()
        };
        let wide = with_std(0.2, 0.9);
        let b = certainty_bound_of(&wide).unwrap();
        assert!(b < 0.5, "{b}");
        let (bound, why) = out_of_reach(&wide).unwrap();
        assert_eq!(bound, b);
        assert!(why.contains("no landmark"), "{why}");
        let narrow = with_std(0.02, 0.9);
        assert!(certainty_bound_of(&narrow).unwrap() > 0.9);
        assert!(out_of_reach(&narrow).is_none());
        // Asked for a probability just above the bound: within the margin, sent.
        let near = with_std(0.2, b + 0.5 * CERTAINTY_MARGIN);
        assert!(out_of_reach(&near).is_none());
        let far = with_std(0.2, b + 1.5 * CERTAINTY_MARGIN);
        assert!(out_of_reach(&far).is_some());
    }

    /// A goal the bound passes by little is barely within reach: with the bound `B` of a
    /// landmark-less prior fixed, `goal.probability` `p` is raised until the miss chance
    /// `1 − B` is [`BARELY_WITHIN_REACH_SHARE`] of `1 − p` (flagged from there on, with the
    /// share), up to where the goal is out of reach (then that verdict, not this one).
    #[test]
    fn a_goal_the_bound_passes_by_little_is_barely_within_reach() {
        let with_p = |p: f64| {
            let mut spec =
                crate::scenario::ScenarioSpec::point_robot("certify", [0.0, 0.0], [2.0, 0.0]);
            spec.belief.initial[0].std = Some(vec![0.1, 0.1]);
            spec.landmarks.clear();
            spec.goal.radius = 0.2;
            spec.goal.probability = p;
            spec.validate().unwrap()
        };
        let b = certainty_bound_of(&with_p(0.5)).unwrap();
        assert!(b > 0.6 && b < 0.9, "{b}");
        // The share is (1 − B)/(1 − p): p where it is exactly the threshold share.
        let at = 1.0 - (1.0 - b) / BARELY_WITHIN_REACH_SHARE;
        let sc = with_p(at - 0.01);
        assert_eq!(certainty_bound_of(&sc), Some(b));
        assert_eq!(barely_within_reach(&sc, b), None);
        let sc = with_p(at + 0.01);
        let share = barely_within_reach(&sc, b).unwrap();
        assert!(
            (share - (1.0 - b) / (1.0 - (at + 0.01))).abs() < 1e-12,
            "{share}"
        );
        assert!(share > BARELY_WITHIN_REACH_SHARE, "{share}");
        // Above the bound but within the margin: still barely within reach (share > 1).
        let sc = with_p(b + 0.5 * CERTAINTY_MARGIN);
        assert!(barely_within_reach(&sc, b).unwrap() > 1.0);
        // Out of reach: that verdict instead.
        let sc = with_p(b + 1.5 * CERTAINTY_MARGIN);
        assert!(out_of_reach_at(&sc, b).is_some());
        assert_eq!(barely_within_reach(&sc, b), None);
        // A bound of 0 (no way fits in max_steps) says nothing.
        assert_eq!(barely_within_reach(&with_p(0.9), 0.0), None);
    }
}
