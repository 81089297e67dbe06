//! Regression tests of the robustness suite (issue 13, `docs/robustness.md`): each failure
//! class that a fix addresses, on a generated scenario that failed before the fix
//! (`tests/data/robustness/`, written by `slap gen` and copied unchanged; run seed 1 as in
//! `scripts/robustness.sh`).

use slap::scenario::generate::{self, Family};
use slap::sim::{RunRecord, StopReason};
use std::path::Path;

fn run(file: &str) -> RunRecord {
    run_with(file, |_| {})
}

/// As [`run`], with the scenario changed by `edit` first.
fn run_with(file: &str, edit: impl FnOnce(&mut slap::scenario::Scenario)) -> RunRecord {
    run_seeded(file, 1, edit)
}

/// As [`run_with`], with run seed `seed` (`slap run --seed`).
fn run_seeded(
    file: &str,
    seed: u64,
    edit: impl FnOnce(&mut slap::scenario::Scenario),
) -> RunRecord {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/robustness")
        .join(file);
    let mut sc = slap::scenario::load(&path).unwrap();
    edit(&mut sc);
    slap::scenario::check_free_path(&sc).unwrap();
    slap::sim::run(&sc, seed).unwrap()
}

/// The longest run of consecutive steps in contact with an obstacle.
fn longest_contact(run: &RunRecord) -> usize {
    let (mut now, mut longest) = (0, 0);
    for s in &run.steps {
        now = if s.collision { now + 1 } else { 0 };
        longest = longest.max(now);
    }
    longest
}

fn any_event(run: &RunRecord, text: &str) -> bool {
    run.steps
        .iter()
        .any(|s| s.events.iter().any(|e| e.contains(text)))
}

/// "Never arrives": the shrinking horizon sat at its floor (`min_horizon` = 5) and every
/// replan put most of the motion at the plan's end (the information term rewards staying
/// near the landmarks), so the robot crept towards the goal and ended 0.38 m short of it at
/// `max_steps`. Once arrival is overdue the horizon is cut to the shortest that reaches the
/// goal: the robot arrives. It then parks there below the goal probability (goal radius
/// 0.1 m, process noise 0.05): `max_steps` ends the run with a named verdict. That goal
/// probability is out of reach of the certainty bound (0.717 < 0.9), so by default the robot
/// is not sent at all (`scenario::certify`); the test sends it anyway.
#[test]
fn an_overdue_arrival_is_not_postponed_and_max_steps_at_the_goal_is_named() {
    let r = run_with("never-arrives.toml", |sc| {
        sc.planner.certainty_check = false
    });
    let s = &r.summary;
    assert!(any_event(&r, "arrival overdue"), "{s:?}");
    // It arrives: at the end it is parked within two goal radii (0.1 m each), where it
    // used to end 0.38 m short.
    assert!(
        s.distance_to_goal < 0.2,
        "{} m from the goal",
        s.distance_to_goal
    );
    assert_eq!(s.collisions, 0);
    match &s.stop_reason {
        StopReason::GoalProbabilityReached => assert!(s.success),
        StopReason::GoalUncertain { reason, .. } => {
            assert!(
                reason.starts_with("max_steps used up: parked at the goal"),
                "{reason}"
            );
        }
        other => panic!("{other:?}"),
    }
}

/// "Parks below the goal probability": the goal is 4.5 m from the nearest landmark; the
/// belief parked at the goal never gets narrow enough, and the run used up all 210 steps
/// (goal probability 0.46 < 0.85). Without localisation detours (`planner.localise_detours
/// = 0`) the run stops early with the named verdict `goal_uncertain`, saying how far the
/// nearest landmark is.
#[test]
fn parking_at_the_goal_below_the_threshold_stops_with_a_named_verdict() {
    let r = run_with("parks-far-from-landmarks.toml", |sc| {
        sc.planner.localise_detours = 0;
    });
    let s = &r.summary;
    match &s.stop_reason {
        StopReason::GoalUncertain {
            steps,
            best_goal_probability,
            reason,
        } => {
            assert!(*best_goal_probability < 0.85, "{best_goal_probability}");
            assert!(*steps >= 2 * 20, "{steps}");
            assert!(reason.contains("nearest landmark"), "{reason}");
        }
        other => panic!("{other:?}: {s:?}"),
    }
    assert!(s.steps < 210, "{} steps", s.steps);
    assert!(!s.success && s.collisions == 0);
    assert!(!any_event(&r, "localisation detour 1"));
}

/// The same scenario with the default `planner.localise_detours = 2`: the first plan is
/// forecast not to certify the goal (`controller::detour`), so the robot goes to the
/// landmark, localises there and comes back, and the goal test passes with the true robot in
/// the goal (197 steps and `goal_uncertain` at best 0.41 before).
#[test]
fn a_goal_far_from_the_landmarks_is_certified_after_a_localisation_detour() {
    let r = run("parks-far-from-landmarks.toml");
    let s = &r.summary;
    assert!(any_event(&r, "localisation detour 1 of 2"), "{s:?}");
    assert!(any_event(&r, "localised by landmark"), "{s:?}");
    assert_eq!(s.stop_reason, StopReason::GoalProbabilityReached, "{s:?}");
    assert!(s.success && s.reached_goal && s.collisions == 0, "{s:?}");
    assert!(s.steps < 160, "{} steps", s.steps);
}

/// Class 1 with a goal probability that noise keeps lifting: `near-obstacles-s2-005` (goal
/// radius 0.15 m at 0.9, the nearest landmark 1.25 m away). Back from a first detour the
/// goal probability wavered near 0.8 and every new high restarted the wait for it to stop
/// rising, so the second detour started 20 steps late and the robot ran out of steps on its
/// way back (`goal_uncertain` at 120 steps). Settled at the goal, the belief is now forecast
/// staying there: below the threshold, a detour starts at once. Since the way back from a
/// detour counts down by what is left of it (`d20`), this scenario passes after its first
/// detour (49 steps) and never settles below the threshold, so the forecast is shown on
/// `convex-s2-003` (`parked-below-reach.toml`: goal radius 0.1 m at 0.95, the nearest
/// landmark 1.9 m away), where the settled belief is forecast to reach 0.84 at best and a
/// detour starts on that forecast (the second one since the check on the way, `d20`, makes
/// the first).
#[test]
fn settled_at_the_goal_below_the_threshold_the_belief_is_forecast_and_a_detour_starts() {
    let r = run("parked-forecast.toml");
    let s = &r.summary;
    assert!(any_event(&r, "localisation detour 1 of 2"), "{s:?}");
    assert_eq!(s.stop_reason, StopReason::GoalProbabilityReached, "{s:?}");
    assert!(s.success && s.reached_goal && s.collisions == 0, "{s:?}");

    let r = run("parked-below-reach.toml");
    assert!(
        any_event(
            &r,
            " of 2: parked at the goal, the belief is forecast to reach at best"
        ),
        "{:?}",
        r.summary
    );
}

/// The last paragraph, arrival imposed by the horizon: `near-obstacles-s3-005`
/// (horizon 65 steps; the straight line takes 23 at top speed) arrives at step 66, the
/// information term spending the slack on the way. With
/// `planner.arrival_slack = 1.25` the robot commits at the first plan to arrive within 1.25
/// times the straight line's time, and arrives — certified, collision-free — 30 steps sooner.
#[test]
fn a_chosen_arrival_does_not_dawdle() {
    let imposed = run("dawdles.toml");
    let s = &imposed.summary;
    assert!(s.success && s.collisions == 0, "{s:?}");
    assert!(!any_event(&imposed, "arrival chosen"));
    let chosen = run_with("dawdles.toml", |sc| sc.planner.arrival_slack = Some(1.25));
    let c = &chosen.summary;
    assert!(any_event(&chosen, "arrival chosen: by step"), "{c:?}");
    assert!(c.success && c.collisions == 0, "{c:?}");
    assert!(
        (c.steps as f64) < 0.7 * s.steps as f64,
        "{} steps chosen against {} imposed",
        c.steps,
        s.steps
    );
}

/// Asserts that the generated scenario `index` of `family`, generator seed `gen_seed`, is
/// unsolvable because its certainty bound is below the goal probability `p`, that its run
/// stops before the first step with the named verdict (`scenario::certify`), and that the
/// robot sent anyway (`planner.certainty_check = false`) stops with the named verdict below
/// `p`, giving a reason that contains `why`.
fn assert_out_of_reach_and_named(family: Family, gen_seed: u64, index: usize, p: f64, why: &str) {
    let g = generate::generate(family, gen_seed, index).unwrap();
    let solv = &g.entry.solvability;
    let bound = solv.goal_certainty_bound.unwrap();
    assert!(bound < p, "{bound}");
    assert!(!solv.solvable, "{solv:?}");
    assert!(
        solv.reasons.iter().any(|r| r.contains("out of reach")),
        "{:?}",
        solv.reasons
    );
    let mut sc = g.spec.validate().unwrap();
    let r = slap::sim::run(&sc, 1).unwrap();
    match &r.summary.stop_reason {
        StopReason::GoalUncertain {
            steps: 0, reason, ..
        } => {
            assert!(reason.starts_with("before the first step: "), "{reason}");
            assert!(reason.contains("is out of reach"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(r.summary.steps, 0);
    sc.planner.certainty_check = false;
    let r = slap::sim::run(&sc, 1).unwrap();
    assert_named_below(&r, p, why);
    assert!(r.summary.steps > 0);
}

/// Asserts that `r` stopped `goal_uncertain` with its best goal probability below `p` and a
/// reason that contains `why`.
fn assert_named_below(r: &RunRecord, p: f64, why: &str) {
    match &r.summary.stop_reason {
        StopReason::GoalUncertain {
            best_goal_probability,
            reason,
            ..
        } => {
            assert!(*best_goal_probability < p, "{best_goal_probability}");
            assert!(reason.contains(why), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

/// "Parked in contact with a wide belief": `lu-shapes-s1-007` has no landmark, process noise
/// 0.05 m/√s at dt = 0.5 s and a goal radius of 0.25 m at probability 0.9 next to an
/// L-shaped polygon. Sent there, the robot dead-reckons 6 m, parks at the goal on a belief
/// 0.3–0.4 m off the truth and drifts into the polygon: in contact for more than 3 steps
/// before the verdict. The prior moved straight to the goal reaches 0.227 at best, so by
/// default it is not sent: stopped `goal_uncertain` before the first step, in no contact,
/// and `slap check` warns about `goal.probability`.
#[test]
fn a_goal_no_belief_can_certify_is_not_driven_to() {
    let g = generate::generate(Family::LuShapes, 1, 7).unwrap();
    let mut sc = g.spec.validate().unwrap();
    assert!(slap::scenario::warnings(&sc)
        .iter()
        .any(|w| w.key == "goal.probability" && w.message.contains("no landmark")));
    let r = slap::sim::run(&sc, 1).unwrap();
    assert_eq!(r.summary.steps, 0, "{:?}", r.summary);
    assert_eq!(r.summary.collisions, 0);
    assert!(matches!(
        r.summary.stop_reason,
        StopReason::GoalUncertain { steps: 0, .. }
    ));
    sc.planner.certainty_check = false;
    let mut unguarded = sc.clone();
    unguarded.planner.cloud_guard = None;
    let sent = slap::sim::run(&unguarded, 1).unwrap();
    assert!(longest_contact(&sent) > 3, "{:?}", sent.summary);
    assert!(matches!(
        sent.summary.stop_reason,
        StopReason::GoalUncertain { .. }
    ));
    // With the cloud guard (on by default while the belief is wider than
    // `planner.cloud_guard_spread`, as this prior is) the robot sent anyway is turned back
    // from the polygon until the guard reports that the belief is too wide to go on,
    // without contact.
    let guarded = slap::sim::run(&sc, 1).unwrap();
    assert_eq!(guarded.summary.collisions, 0, "{:?}", guarded.summary);
    match &guarded.summary.stop_reason {
        StopReason::Stuck { reason, .. } => {
            assert!(reason.contains("the cloud guard"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
}

/// "Barely within reach": `walls-s3-002` asks for 0.8 within 0.1 m of a goal 3.1 m and a
/// wall away from its only landmark. The optimistic bound reaches 0.926, a miss chance 37 %
/// of the 0.2 allowed, and `slap check` warns; the robot localises at the landmark twice,
/// and with the estimate parked on the goal (`planner.park_cloud = false`) the run ends
/// `goal_uncertain` (so did all three run seeds of the suite before the cloud was parked;
/// since session 37 this run's best, 0.805, is a jump past 0.8 that the settled goal test
/// did not confirm). Of the suite's 39 runs on solvable
/// scenarios so warned, 8 succeeded then (`scenario::certify::BARELY_WITHIN_REACH_SHARE`).
/// With the cloud parked on the goal (the default) this run passes at 0.8 with the true
/// robot in the goal.
#[test]
fn a_goal_barely_within_reach_is_warned_about_and_ends_named() {
    let g = generate::generate(Family::Walls, 3, 2).unwrap();
    assert_eq!(g.spec.name, "walls-s3-002");
    let sc = g.spec.validate().unwrap();
    let w = slap::scenario::warnings(&sc);
    assert!(
        w.iter()
            .any(|w| w.key == "goal.probability" && w.message.contains("barely within reach")),
        "{w:?}"
    );
    let mut estimate_parked = sc.clone();
    estimate_parked.planner.park_cloud = false;
    let r = slap::sim::run(&estimate_parked, 1).unwrap();
    match &r.summary.stop_reason {
        StopReason::GoalUncertain { reason, .. } => {
            assert!(reason.contains("localisation detour"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    let r = slap::sim::run(&sc, 1).unwrap();
    assert!(r.summary.success, "{:?}", r.summary);
    // The shipped scenarios are not flagged.
    for name in ["convex", "comparison", "youbot", "dynamic"] {
        let sc =
            slap::scenario::load(&crate::common::repo(&format!("scenarios/{name}.toml"))).unwrap();
        assert!(
            !slap::scenario::warnings(&sc)
                .iter()
                .any(|w| w.message.contains("barely within reach")),
            "{name}"
        );
    }
}

/// A goal the sensor cannot certify at all: `convex-s1-000` (process noise 0.03 m/√s at
/// dt = 0.2 s, goal radius 0.1 m at probability 0.97, the nearest landmark 1.2 m away). The
/// generator's solvability test calls it unsolvable (the optimistic certainty bound is below
/// 0.97), and the loop stops with the named verdict, saying why no detour can pay (it used
/// to be counted a failure of the loop).
#[test]
fn a_goal_out_of_the_sensors_reach_is_unsolvable_and_named() {
    assert_out_of_reach_and_named(Family::Convex, 1, 0, 0.97, "no localisation detour can pay");
}

/// A goal whose landmarks are too far to visit in time: `convex-far-landmarks-s2-006`
/// (`max_steps` 35 at dt = 0.2 s, the goal 2.2 m from the start, its landmarks 4.6 and 6 m
/// from the goal). The certainty bound assumed a belief localised at a landmark at no cost
/// of time (1.000 > 0.85) and called it solvable; every run parked at the goal and stopped
/// `goal_uncertain` with the round trips 58 and 68 steps long. Counting each landmark only
/// when the straight lines to it and on to the goal fit in `max_steps`, the bound is the
/// prior's own, below 0.85: unsolvable, and the loop names it so.
#[test]
fn a_landmark_too_far_to_visit_in_time_makes_the_goal_unsolvable() {
    assert_out_of_reach_and_named(Family::ConvexFarLandmarks, 2, 6, 0.85, "round trip takes");
}

/// "Grazing collision from estimate error", cured by localising first: `clutter-s3-002`
/// (20 polygons, goal probability 0.97). Its first plan is forecast to pass the goal
/// probability by less than `planner.localise_margin` (0.03), so the robot weighs a
/// localisation detour before driving through the clutter, makes it, and reaches the goal
/// without touching a polygon; with the margin at 0 it goes at once on the optimistic
/// forecast, and the true robot, off its estimate, clips a polygon (`docs/robustness.md`).
#[test]
fn a_forecast_just_above_the_goal_probability_localises_before_the_clutter() {
    let g = generate::generate(Family::Clutter, 3, 2).unwrap();
    let mut sc = g.spec.validate().unwrap();
    assert_eq!(sc.planner.localise_margin, 0.03);
    let run = slap::sim::run(&sc, 1).unwrap();
    assert!(
        any_event(&run, "localisation detour 1 of"),
        "{:?}",
        run.summary
    );
    assert!(
        run.summary.success && run.summary.collisions == 0,
        "{:?}",
        run.summary
    );
    sc.planner.localise_margin = 0.0;
    let run = slap::sim::run(&sc, 1).unwrap();
    assert!(
        !any_event(&run, "localisation detour 1 of"),
        "{:?}",
        run.summary
    );
    assert!(run.summary.collisions > 0, "{:?}", run.summary);
}

/// "Grazing collision from estimate error": `clutter-s3-002`, 20 polygons; with the paper's
/// barrier around the estimate alone the true robot, a few centimetres off the estimate,
/// clipped a polygon for 2 steps (`docs/robustness.md`, `48382ba`). With the belief margin
/// (`[planner.margin] sigmas = 2`, opt-in, `docs/barrier.md`) the barrier grows with the
/// belief's spread and the run is collision-free and reaches the goal.
#[test]
fn the_belief_margin_keeps_the_true_robot_off_a_polygon_it_grazed() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/robustness/grazing-clutter.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    // On the paper's cost (the belief clearance off) and without the default cloud guard, as
    // measured: with both the clearance and the margin this run clips the polygon for 2
    // steps (docs/barrier.md).
    let with_margin =
        format!("{text}\n[planner.margin]\nsigmas = 2.0\n\n[planner.clearance]\nsigmas = 0.0\n");
    let mut sc = slap::scenario::from_toml(&with_margin, &path).unwrap();
    sc.planner.cloud_guard = None;
    assert!(!sc.margin_layers.is_empty());
    let r = slap::sim::run(&sc, 1).unwrap();
    let s = &r.summary;
    assert!(any_event(&r, "belief margin"), "{s:?}");
    assert_eq!(s.collisions, 0, "{s:?}");
    assert!(s.success, "{s:?}");
}

/// "Wrong prior mode into an obstacle": the estimate sits on the heavier prior mode, the
/// true robot on the other, across a wall; the plan drives the true robot into the wall,
/// the estimate then lands inside the wall's ellipse, and every later step was "no
/// collision-free plan → zero control": 24 steps in contact, then `stuck`. Now the robot
/// escapes out of the ellipse and goes on. The mode guard and its sidestep (the next
/// tests) keep this scenario out of contact, so here they are switched off the way a
/// one-mode belief switches them off: `belief.mode_radius = 10` m makes the whole cloud
/// one mode. The true robot meets the wall, the estimate jumps into the wall's ellipse
/// when the readings resolve the modes, and escapes.
#[test]
fn an_estimate_inside_an_ellipse_escapes_instead_of_holding_in_contact() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/robustness/wrong-mode-contact.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let one_mode = text.replacen("[belief]\n", "[belief]\nmode_radius = 10.0\n", 1);
    assert_ne!(one_mode, text);
    let mut sc = slap::scenario::from_toml(&one_mode, &path).unwrap();
    // The cloud guard too (on by default for a belief this wide): it keeps the true robot
    // off the wall, and this test is of what happens when nothing does.
    sc.planner.cloud_guard = None;
    let r = slap::sim::run(&sc, 1).unwrap();
    assert!(!any_event(&r, "mode safety"));
    assert!(!any_event(&r, "cloud safety"));
    let s = &r.summary;
    assert!(any_event(&r, "escape manoeuvre"), "{s:?}");
    assert!(
        !matches!(s.stop_reason, StopReason::Stuck { .. }),
        "{:?}",
        s.stop_reason
    );
    let longest = longest_contact(&r);
    assert!(
        longest <= 6,
        "{longest} consecutive steps in contact (24 before)"
    );
    assert!(s.reached_goal, "{} m from the goal", s.distance_to_goal);
}

/// "Wrong prior mode into an obstacle", before contact: the same `two-mode-s3-001`, a two-mode
/// prior (weights 0.65 / 0.35, 1.2 m apart) across a wall. The estimate sits on the
/// heavier mode north of the wall; the true robot starts on the other, and the plan's first
/// steps north drove it into the wall for 5 steps. The mode guard moves every mode of the
/// belief with the plan's control and scales the control until none enters an obstacle's
/// ellipse: the robot slows (or, where no share is clear, sidesteps) at the wall while the
/// readings tell the modes apart, then goes on, collision-free.
#[test]
fn a_control_that_drives_another_prior_mode_into_a_wall_is_scaled_down() {
    let r = run("wrong-mode-contact.toml");
    let s = &r.summary;
    assert!(
        any_event(&r, "mode safety: the plan's first control scaled by"),
        "{s:?}"
    );
    assert_eq!(s.collisions, 0, "{s:?}");
    assert_eq!(s.stop_reason, StopReason::GoalProbabilityReached, "{s:?}");
    assert!(s.success, "{s:?}");
}

/// "Planner error" on a scenario without landmarks: `walls-s1-002` asks for the softmin
/// aggregation of the information term, whose value over no landmark was +∞, so every plan
/// stopped on a non-finite cost (zero control for 5 steps, then `planner_error`). With no
/// landmark the term is 0, as the sum's: the run plans, parks and ends with the named
/// verdict (the scenario is unsolvable: no landmark, a two-mode prior).
#[test]
fn a_sensor_without_landmarks_plans_with_either_aggregation() {
    let r = run("no-landmark-softmin.toml");
    let s = &r.summary;
    assert!(!any_event(&r, "planner failed"), "{s:?}");
    assert!(
        matches!(s.stop_reason, StopReason::GoalUncertain { .. }),
        "{:?}",
        s.stop_reason
    );
    assert_eq!(s.collisions, 0, "{s:?}");
}

/// The verdict at `max_steps` names a goal probability that has just jumped past the
/// threshold as such: `stops-at-the-goal-edge.toml` jumps 0.056 → 0.898 (threshold 0.85) at
/// step 33 and the settled goal test certifies it at step 34. Cut to 33 steps, the run ends
/// `goal_uncertain`, and its reason used to say "at best … < 0.85 … the belief cannot get
/// narrow enough here", which was false.
#[test]
fn a_goal_probability_that_jumped_past_the_threshold_at_the_last_step_is_named_so() {
    let r = run_with("stops-at-the-goal-edge.toml", |sc| sc.max_steps = 33);
    let s = &r.summary;
    let StopReason::GoalUncertain {
        best_goal_probability,
        reason,
        ..
    } = &s.stop_reason
    else {
        panic!("{:?}", s.stop_reason)
    };
    assert!(*best_goal_probability > 0.85, "{best_goal_probability}");
    assert!(
        reason.contains("above 0.85 only after rises of more than goal.settle_rise"),
        "{reason}"
    );
    assert!(!reason.contains("cannot get narrow enough"), "{reason}");
    // Uncut, the next step confirms it.
    let whole = run("stops-at-the-goal-edge.toml");
    assert_eq!(
        whole.summary.stop_reason,
        StopReason::GoalProbabilityReached
    );
    assert_eq!(whole.summary.steps, 34);
}

/// "Wrong prior mode", held until let go: `near-obstacles-s3-006`, the true robot on the
/// lighter mode (weight 0.35) 0.07 m from a polygon's ellipse, the estimate on the other
/// mode 1.2 m away, no landmark in range of either. Every share of the plan's first control
/// drove the lighter mode into the ellipse, so the mode guard held the robot; holding did
/// not tell the modes apart, after 20 steps the guard let go, and the true robot drove
/// into the polygon for 6 steps (every run seed). Held, the robot now sidesteps: the move
/// closest to the plan's direction that is clear for every mode and the estimate.
#[test]
fn a_robot_the_mode_guard_holds_sidesteps_instead_of_waiting_to_be_let_go() {
    for seed in [1, 3] {
        let r = run_seeded("wrong-mode-beside-a-wall.toml", seed, |_| {});
        let s = &r.summary;
        assert!(any_event(&r, "mode safety: sidestep"), "seed {seed}: {s:?}");
        assert!(
            !any_event(&r, "mode safety: released"),
            "seed {seed}: {s:?}"
        );
        assert_eq!(s.collisions, 0, "seed {seed}: {s:?}");
        assert!(s.success, "seed {seed}: {s:?}");
    }
}

/// A mover that turns: `dynamic-s2-003`, a spiral at 1.14 m/s (the robot's top speed is
/// 0.5 m/s) circling the way to the goal. The constant-velocity tracker's straight-line
/// predictions lost it on every run seed and it hit the robot (3–4 collision steps); the
/// IMM tracker predicts it along its arc, and the run is collision-free.
#[test]
fn a_turning_mover_is_predicted_along_its_arc_and_not_hit() {
    use slap::world::TrackerModel;
    let r = run_seeded("turning-mover.toml", 1, |_| {});
    assert_eq!(r.summary.collisions, 0, "{:?}", r.summary);
    assert!(r.summary.success, "{:?}", r.summary);
    assert!(
        any_event(&r, "obstacle `obstacle_1` turns ("),
        "the spiral is predicted along its arc"
    );
    let cv = run_seeded("turning-mover.toml", 1, |sc| {
        sc.tracker.model = TrackerModel::ConstantVelocity
    });
    assert!(cv.summary.collisions > 0, "{:?}", cv.summary);
    assert!(!any_event(&cv, "turns ("));
}

/// "Held without a collision-free plan" in a world with moving obstacles: `dynamic-s1-006`,
/// two static polygons and one mover; the straight line to the goal crosses a static
/// polygon. The homotopy explorer used to be off as soon as anything moved, so the only
/// candidate was the straight line, every plan entered the polygon and the robot held
/// still for all 400 steps. The static obstacles now get their classes (the mover is left
/// to the barrier over its predicted frames): the first plan goes around and the run
/// succeeds.
#[test]
fn a_static_obstacle_beside_moving_ones_is_planned_around_by_its_homotopy_classes() {
    let r = run("static-beside-movers.toml");
    let s = &r.summary;
    let first = r.steps[0].plan.as_ref().unwrap();
    assert!(first.candidates > 1, "{first:?}");
    assert!(first.status.is_usable(), "{:?}", first.status);
    assert!(s.no_plan_steps < 20, "{s:?}");
    assert_eq!(s.collisions, 0, "{s:?}");
    assert!(s.success, "{s:?}");
}

/// "Never arrives" with an extended horizon: `convex-far-landmarks-s3-003`; the robot fell
/// behind its shrinking schedule, and every later plan was extended to the goal's reach
/// with slack afresh. The information term spent the slack on the first steps each time,
/// the estimate hardly moved, and the robot hovered 1.2 m short of the goal until
/// `max_steps` (unnamed). An extended horizon is now a commitment, one step shorter at
/// each step while the goal is in reach: the robot arrives, parks, and the run ends with
/// the named verdict (no localisation detour fits in the steps left).
#[test]
fn an_extended_horizon_is_kept_so_the_robot_does_not_hover_short_of_the_goal() {
    let r = run("hovers-short-of-the-goal.toml");
    let s = &r.summary;
    assert!(any_event(&r, "horizon extended"), "{s:?}");
    assert!(s.reached_goal, "{} m from the goal", s.distance_to_goal);
    assert_eq!(s.collisions, 0);
    match &s.stop_reason {
        StopReason::GoalProbabilityReached => assert!(s.success),
        StopReason::GoalUncertain { reason, .. } => {
            assert!(reason.contains("parked at the goal"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

/// "Parks below the goal probability" by creeping in: `static-s3-005`, run seeds 2 and 3.
/// Behind the schedule, every slip of the estimate out of the committed horizon's reach
/// extended the horizon to the reach *with* slack (10 % and a step), and once overdue
/// every replan was cut to that reach too; the information term spent the slack on the
/// first step each time (the first control a sixth of the top speed), the robot covered
/// the last 0.4 m in 13 steps and the run ended `goal_uncertain` at `max_steps` with the
/// truth inside the goal. Re-extended and cut to the tight reach, without slack, it
/// arrives and the goal test passes with steps to spare.
#[test]
fn a_slipped_or_overdue_arrival_is_given_no_slack_to_creep_in_with() {
    for seed in [2, 3] {
        let r = run_seeded("creeps-in.toml", seed, |_| {});
        let s = &r.summary;
        assert!(any_event(&r, "horizon extended"), "seed {seed}: {s:?}");
        assert_eq!(s.collisions, 0, "seed {seed}: {s:?}");
        assert!(s.success, "seed {seed}: {:?}", s.stop_reason);
        assert!(s.steps <= 45, "seed {seed}: {} of 50 steps", s.steps);
    }
}

/// "Stuck" beside long walls: `walls-s1-000`, the way around the walls (8.7 m) is longer
/// than the horizon covers at full speed (65 steps of 0.12 m), so the initial guess along
/// the explorer's path did not fit under saturation, the optimised plans entered a wall,
/// and after 20 steps without a collision-free plan the run stopped `stuck`. After such a
/// plan the horizon now covers the explorer's shortest way at the model's speed in every
/// direction, and stays committed: the run succeeds.
#[test]
fn a_way_around_walls_longer_than_the_horizon_extends_it() {
    succeeds_with_an_extended_horizon("way-around-walls.toml");
}

/// `file` runs with an extended horizon, is not `stuck`, and is a collision-free success.
fn succeeds_with_an_extended_horizon(file: &str) {
    let r = run(file);
    let s = &r.summary;
    assert!(any_event(&r, "horizon extended"), "{s:?}");
    assert!(
        !matches!(s.stop_reason, StopReason::Stuck { .. }),
        "{:?}",
        s.stop_reason
    );
    assert_eq!(s.collisions, 0, "{s:?}");
    assert!(s.success, "{s:?}");
}

/// "Ellipse swallows free space": `near-obstacles-s3-001`, the goal next to a polygon whose
/// ellipses make the way around them 3.1 m against 1.9 m on the true polygons; the horizon
/// covered only the straight line, no plan was collision-free and the run stopped `stuck`
/// after 29 steps. With the horizon of the way around (as above) it arrives, collision-free.
/// It succeeded until `d20`; since the countdown goes on to the goal it arrives 5 steps
/// sooner and the goal test passes with the truth 0.11 m from the goal centre (radius 0.1 m,
/// estimate error 0.096 m against a cloud of 0.033 m standard deviation): the class "goal
/// test passed outside the goal" of `docs/robustness.md`, not this one.
#[test]
fn a_way_the_ellipses_lengthen_is_given_the_horizon_it_needs() {
    let r = run("cover-lengthens-the-way.toml");
    let s = &r.summary;
    assert!(any_event(&r, "horizon extended"), "{s:?}");
    assert_eq!(s.stop_reason, StopReason::GoalProbabilityReached, "{s:?}");
    assert_eq!(s.collisions, 0, "{s:?}");
    assert!(s.distance_to_goal < 0.15, "{s:?}");
}

/// Issue 13's class 3, "start inside a barrier ellipse": `check` used to accept such a
/// start, the path search refused it, and the robot held still with zero control while
/// process noise drifted it into the polygon. The first draw of the `near-obstacles`
/// family that puts the start there (refused since, as its manifest records) is a clear
/// error naming `robot.start`; run anyway (a user's own loop need not call the check),
/// the controller does not hold still in it: after two steps without a collision-free
/// plan the horizon of the way around lets it leave (`near-obstacles-s1-001`, attempt 0:
/// 3 steps held, no contact, stopped by the goal test 0.16 m from the goal).
#[test]
fn a_start_inside_an_ellipse_is_refused_by_name_and_not_held_in_when_run_anyway() {
    let (seed, index, attempt) = (1..=3)
        .flat_map(|seed| (0..8).map(move |i| (seed, i)))
        .find_map(|(seed, i)| {
            let g = generate::generate(Family::NearObstacles, seed, i).unwrap();
            g.entry
                .refused
                .iter()
                .find(|r| r.by == "check" && r.key == "robot.start")
                .map(|r| (seed, i, r.attempt))
        })
        .expect("the suite has a draw with the start inside an ellipse");
    assert_eq!((seed, index, attempt), (1, 1, 0), "the draw the docs name");
    let spec = generate::generate_attempt(Family::NearObstacles, seed, index, attempt).unwrap();
    let sc = spec.validate().unwrap();
    match slap::scenario::check_free_path(&sc) {
        Err(slap::Error::Scenario { key, message, .. }) => {
            assert_eq!(key, "robot.start");
            assert!(message.contains("ellipse"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    let run = slap::sim::run(&sc, 1).unwrap();
    let s = &run.summary;
    assert!(s.held_still_steps <= 5, "{s:?}");
    assert_eq!(s.collisions, 0, "{s:?}");
    assert_eq!(s.stop_reason, StopReason::GoalProbabilityReached, "{s:?}");
    assert!(s.distance_to_goal < 0.5, "{s:?}");
}

/// Without a landmark nothing can narrow the belief: `lu-shapes-s1-007` (unsolvable, no
/// landmarks) parked at the goal next to a polygon on a belief of 0.35–0.45 m² and waited
/// the full patience (40 steps without the goal probability rising) for the verdict, its true
/// position drifting against the polygon for 29 consecutive steps. The verdict now comes after
/// a quarter of the patience; the contact ends with it (18 steps).
#[test]
fn without_landmarks_the_parked_verdict_does_not_wait_the_full_patience() {
    let g = generate::generate(Family::LuShapes, 1, 7).unwrap();
    let path = Path::new("lu-shapes-s1-007.toml");
    let sc = slap::scenario::from_toml(&g.spec.to_toml().unwrap(), path).unwrap();
    assert!(sc.landmarks.is_empty());
    let r = slap::sim::run(&sc, 1).unwrap();
    let s = &r.summary;
    match &s.stop_reason {
        StopReason::GoalUncertain { steps, reason, .. } => {
            assert!(reason.contains("the sensor has no landmark"), "{reason}");
            assert!(*steps <= 10, "{steps} steps without progress: {reason}");
        }
        other => panic!("{other:?}"),
    }
    assert!(longest_contact(&r) < 29, "{}", longest_contact(&r));
}

/// "Grazing collisions from estimate error" with the cloud guard: `near-obstacles-s3-007`,
/// the goal 0.15 m from a polygon; the estimate, 0.26 m off, parked at the goal clear of
/// every ellipse while the true robot, on the other side of the cloud, was in contact with
/// the polygon for 6 steps (2 since the inertia correction shifts the states too). With
/// the cloud guard at every step (`planner.cloud_guard = 0.1`, `cloud_guard_spread = 0`) the plan's first
/// control is scaled down while it would drive more than a tenth of the particles' weight
/// into an obstacle's ellipse: fewer collision steps, none in a row (it was none at all
/// before the state shift; now one, at the second-to-last step, while the guard holds the
/// robot still at the polygon's edge and the process noise moves it), and the run ends with
/// the named verdict.
#[test]
fn the_cloud_guard_keeps_the_particles_off_the_polygon_the_estimate_parked_beside() {
    // On the paper's loop (the belief clearance and the default guard off), as measured; the
    // clearance alone keeps this run off the polygon (the next test).
    let without = run_with("cloud-grazing.toml", paper_loop);
    assert!(without.summary.collisions > 0, "{:?}", without.summary);
    let r = run_with("cloud-grazing.toml", |sc| {
        paper_loop(sc);
        always_guarded(sc)
    });
    let s = &r.summary;
    assert!(
        any_event(&r, "cloud safety: the plan's first control scaled by"),
        "{s:?}"
    );
    assert!(s.collisions < without.summary.collisions, "{s:?}");
    assert!(longest_contact(&r) <= 1, "{}", longest_contact(&r));
    assert!(
        matches!(s.stop_reason, StopReason::GoalUncertain { .. }),
        "{:?}",
        s.stop_reason
    );
}

/// The paper's loop for the obstacles: the belief clearance and the cloud guard, both on by
/// default, off (the tests of mechanisms measured without them).
fn paper_loop(sc: &mut slap::scenario::Scenario) {
    sc.planner.clearance.sigmas = 0.0;
    sc.planner.cloud_guard = None;
}

/// The cloud guard at a tenth of the particles' weight on at every step, whatever the
/// belief's spread (`planner.cloud_guard = 0.1` with `cloud_guard_spread = 0` in a file; the
/// tests of the guard measured so before it was on by default above a spread).
fn always_guarded(sc: &mut slap::scenario::Scenario) {
    sc.planner.cloud_guard = Some(0.1);
    sc.planner.cloud_guard_spread = 0.0;
}

/// "Grazing collisions from estimate error" with the belief clearance (`[planner.clearance]`,
/// on by default, `docs/barrier.md`): on `near-obstacles-s3-007` the estimate parks at the
/// goal 0.15 m from a polygon, 0.26 m off the truth, and with the paper's cost the true robot
/// touches the polygon for 2 steps. The clearance asks every planned state to stay 2 σ of
/// the belief's spread along the ellipse's normal off the ellipse (a soft, linearised chance
/// constraint): the plan keeps the estimate farther off and the true robot does not touch it.
/// Parked there, the step that centres the cloud on the goal (`planner.park_cloud`) drives
/// no more of the particles' weight into the ellipses than the plan's step or the cloud
/// guard's share allows: without that condition the run with the guard off (the second
/// below) was in contact for 13 steps.
#[test]
fn the_belief_clearance_keeps_the_true_robot_off_the_polygon_the_estimate_parked_beside() {
    let paper = run_with("cloud-grazing.toml", paper_loop);
    assert!(paper.summary.collisions > 0, "{:?}", paper.summary);
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/robustness/cloud-grazing.toml");
    let sc = slap::scenario::load(&path).unwrap();
    assert!(sc.planner.clearance.is_on(), "on by default");
    // The clearance alone (the cloud guard, on by default for this wide belief, off), and
    // the default loop.
    let r = run_with("cloud-grazing.toml", |sc| sc.planner.cloud_guard = None);
    assert_eq!(r.summary.collisions, 0, "{:?}", r.summary);
    let r = run("cloud-grazing.toml");
    assert_eq!(r.summary.collisions, 0, "{:?}", r.summary);
}

/// The cloud guard on by default where the plan cannot keep the belief off the obstacles
/// (`planner.cloud_guard_spread`, 0.15 m: the belief clearance's cap on `2σ` exceeded twice
/// over). On `parked-forecast.toml` the belief stays narrower than that (at most 0.135 m,
/// the square root of the trace of its position covariance): the guard at every step would
/// scale two controls there, by default it is off and the run is the run without it, step
/// for step. On `clutter-s3-006` (a uniform prior 0.7 × 0.4 m among polygons 0.5 m apart)
/// the true robot touches a polygon for more than 3 steps in a row on run seeds 1 and 3
/// without the guard; by default the guard is on for that belief, turns the robot back and
/// stops the run by name, in contact for fewer steps in a row.
#[test]
fn the_cloud_guard_is_on_by_default_only_for_a_belief_wider_than_its_spread() {
    let true_path =
        |r: &RunRecord| -> Vec<Vec<f64>> { r.steps.iter().map(|s| s.true_state.clone()).collect() };
    // The plan's own controls (`planner.park_cloud = false`): parked, the step that centres
    // the cloud on the goal passes the guard whole, so only the plan's controls show it.
    let plans = |sc: &mut slap::scenario::Scenario| sc.planner.park_cloud = false;
    let default = run_with("parked-forecast.toml", plans);
    let off = run_with("parked-forecast.toml", |sc| {
        plans(sc);
        sc.planner.cloud_guard = None
    });
    let always = run_with("parked-forecast.toml", |sc| {
        plans(sc);
        always_guarded(sc)
    });
    assert!(!any_event(&default, "cloud safety"));
    assert_eq!(true_path(&default), true_path(&off));
    assert_eq!(default.summary.steps, off.summary.steps);
    assert!(
        any_event(&always, "cloud safety: the plan's first control scaled by"),
        "{:?}",
        always.summary
    );
    let sc = generate::generate(Family::Clutter, 3, 6)
        .unwrap()
        .spec
        .validate()
        .unwrap();
    assert_eq!(
        sc.planner.cloud_guard,
        Some(slap::planner::CLOUD_GUARD_SHARE)
    );
    assert_eq!(
        sc.planner.cloud_guard_spread,
        slap::planner::CLOUD_GUARD_SPREAD
    );
    let mut unguarded = sc.clone();
    unguarded.planner.cloud_guard = None;
    for seed in [1, 3] {
        let before = slap::sim::run(&unguarded, seed).unwrap();
        assert!(longest_contact(&before) > 3, "{:?}", before.summary);
        let r = slap::sim::run(&sc, seed).unwrap();
        assert!(
            longest_contact(&r) < longest_contact(&before),
            "seed {seed}: {} against {}",
            longest_contact(&r),
            longest_contact(&before)
        );
        match &r.summary.stop_reason {
            StopReason::Stuck { reason, .. } => assert!(
                reason.contains("planner.cloud_guard_spread = 0.15 m")
                    && reason.contains("too wide"),
                "{reason}"
            ),
            other => panic!("seed {seed}: {other:?}"),
        }
    }
}

/// "Stopped by the goal test outside the goal" (the largest class on solvable scenarios
/// after the certainty verdicts): the cloud swept into the goal region at speed, the goal
/// probability jumped from 0.61 to 0.98 in one step and the paper's test stopped the run with
/// the true robot 1.09 goal radii from the goal. The settled test (`goal.settle_rise`,
/// default 0.05) certifies such a jump one step later, deeper in: the run succeeds.
#[test]
fn a_goal_probability_that_jumps_across_the_threshold_is_certified_one_step_later() {
    let paper = run_with("stops-at-the-goal-edge.toml", |sc| {
        sc.goal.settle_rise = 1.0
    });
    let s = &paper.summary;
    assert_eq!(s.stop_reason, StopReason::GoalProbabilityReached, "{s:?}");
    assert!(!s.reached_goal && !s.success, "{s:?}");
    let n = paper.steps.len();
    let jump = paper.steps[n - 1].goal_probability - paper.steps[n - 2].goal_probability;
    assert!(jump > 0.3, "the last step's rise was {jump}");

    let r = run("stops-at-the-goal-edge.toml");
    let s = &r.summary;
    assert!(s.success, "{s:?}");
    assert_eq!(r.steps.len(), n + 1, "one step later");
    let p = |k: usize| r.steps[k].goal_probability;
    assert!(p(n - 1) > 0.85 && p(n) > 0.85, "above the threshold twice");
}

/// "Collision with a moving obstacle": with no collision-free plan the robot held still, and
/// a mover whose predicted ellipse reached the held body drove into it (2 steps in contact
/// on run seed 1, 7 on seed 2). Holding is not safe there: the robot dodges one step's reach
/// in the direction that keeps it clear of the predictions longest, and the run succeeds.
/// The hold came with the constant-velocity tracker (the scenario's set-up when it failed);
/// the IMM tracker's predictions hold the robot only where no dodge is needed, and its run
/// succeeds too.
#[test]
fn a_held_robot_dodges_a_mover_instead_of_waiting_to_be_hit() {
    let r = run_with("mover-meets-held-robot.toml", |sc| {
        sc.tracker.model = slap::world::TrackerModel::ConstantVelocity
    });
    let s = &r.summary;
    assert!(any_event(&r, "dodge"), "{s:?}");
    assert_eq!(s.collisions, 0, "{s:?}");
    assert!(s.success, "{s:?}");
    let imm = run("mover-meets-held-robot.toml");
    assert_eq!(imm.summary.collisions, 0, "{:?}", imm.summary);
    assert!(imm.summary.success, "{:?}", imm.summary);
}

/// "Parks below the goal probability" after a localisation detour whose way back goes round
/// a wall: the horizon committed for the way back was judged by the whole way's length over
/// the straight line (1.6 here) even on its straight last stretch, so the countdown was
/// never in reach, restarted with slack at every replan, and the robot crept the last metre
/// (24 steps back where the forecast counted 11): it arrived with too wide a belief, twice,
/// and the run ended `goal_uncertain` at `max_steps` (100). Judged by what is left of the
/// way, and counting down to one step after a plan that reached the goal, the robot is back
/// 17 steps after localising and the goal test passes. (Since session 37, with less slack on
/// a detour's ways, the first way back takes 13 steps but arrives at 0.75 < 0.8; a second
/// detour follows, and the goal test passes 15 steps after the robot localised again.)
#[test]
fn the_way_back_from_a_detour_counts_down_by_what_is_left_of_it() {
    let r = run("detour-way-back-round-a-wall.toml");
    let s = &r.summary;
    assert!(any_event(&r, "localisation detour 1 of"), "{s:?}");
    assert!(s.success, "{s:?}");
    let localised = r
        .steps
        .iter()
        .rposition(|st| {
            st.events
                .iter()
                .any(|e| e.contains("localised by landmark"))
        })
        .expect("a localisation at the detour point");
    assert!(
        r.steps.len() - localised <= 20,
        "back in {} steps",
        r.steps.len() - localised
    );
}

/// "Parks below the goal probability" after both detours: `convex-s1-002` (goal 2.4 m from
/// the nearest landmark, 0.9 asked). With 25 % slack on the horizon of a detour's ways
/// (`detour::HORIZON_SLACK`), run seeds 1 and 9 came back from both detours with the belief
/// too wide (at best 0.889 and 0.884) and ended `goal_uncertain` after 243 and 246 steps.
/// With 10 % the way back takes fewer steps of process noise and the goal test passes.
#[test]
fn a_detour_way_with_less_slack_arrives_back_narrow_enough() {
    for seed in [1, 9] {
        let r = run_seeded("detour-slack.toml", seed, |_| {});
        let s = &r.summary;
        assert!(
            any_event(&r, "localisation detour 1 of"),
            "seed {seed}: {s:?}"
        );
        assert_eq!(s.collisions, 0, "seed {seed}: {s:?}");
        assert!(s.success, "seed {seed}: {:?}", s.stop_reason);
    }
}

/// "Parks below the goal probability": `two-mode-s2-007` (two prior modes 1.6 m apart, one
/// landmark 4.6 m from the goal, goal radius 0.15 m at 0.95). The first plan bent past the
/// landmark and was forecast to certify the goal (1.000), so no detour was made; the replans,
/// from a narrower belief, went straight, and the robot parked at the goal at 0.84 with no
/// time left for a round trip (`goal_uncertain` at `max_steps`, 170). The check is now
/// repeated on the way, every 10 steps along the current plan from the belief then: at step
/// 10 that plan is forecast to reach 0.80, the detour starts, and the goal test passes.
#[test]
fn a_plan_that_no_longer_passes_the_landmark_is_caught_on_the_way() {
    let r = run("en-route-forecast.toml");
    let s = &r.summary;
    assert!(
        any_event(
            &r,
            "localisation detour 1 of 2: on the way, the plan from the belief now is forecast"
        ),
        "{s:?}"
    );
    assert!(s.success, "{s:?}");
    assert!(s.steps < 120, "{} steps", s.steps);
}

/// "Parks below the goal probability" after a detour given up: `near-obstacles-s1-001` on
/// run seed 3 (mecanum base). Its detour's way had no collision-free plan for 3 steps and
/// was given up (the horizon covered the way at the base's top speed, which it has only
/// turning; off a detour a failed plan already switched to the speed it has in every
/// direction), and the run ended `goal_uncertain`. After a failed plan a detour's way now
/// gets that speed too: the detour is made and the goal test passes with the robot in the
/// goal. (Since the warm start is repaired after a jump of the estimate, `track_previous`
/// in `src/planner/plan.rs`, this run's way back grazes a polygon for 2 steps at step 134,
/// the estimate 0.12 m off: the grazing class of `docs/robustness.md`, not this test's.)
#[test]
fn a_detour_way_whose_plan_failed_is_given_the_sure_speed() {
    let r = run_seeded("detour-way-sure-speed.toml", 3, |_| {});
    let s = &r.summary;
    assert!(any_event(&r, "localisation detour 1 of 2"), "{s:?}");
    assert!(!any_event(&r, "localisation detour given up"), "{s:?}");
    assert!(s.believed_reached && s.reached_goal, "{s:?}");
    assert_eq!(s.stop_reason, StopReason::GoalProbabilityReached, "{s:?}");
}

/// "In contact for more than 3 steps", the last such runs of the suite (session 31): a wide
/// belief among obstacles. `clutter-s3-006` starts on a uniform prior 0.7 × 0.4 m wide among
/// polygons 0.5 m apart, its only landmark 2.9 m away behind the clutter: the true robot,
/// 0.3 m off its estimate, is driven along a polygon for 7 steps in a row on run seeds 1
/// and 3. With the cloud guard at every step (`planner.cloud_guard = 0.1`,
/// `cloud_guard_spread = 0`) no step drives more
/// than a tenth of the particles' weight into an ellipse; the robot turns back and forth at
/// the edge of the clutter, and once that has gone on for twice `planner.max_held_steps`
/// steps without the estimate coming 0.1 m nearer the goal, it stops with the named verdict
/// that the belief is too wide to go on, not touching a polygon (it used to run on to
/// `max_steps`). `dynamic-s3-000` (run seed 1, the point robot held 3–5 cm from a polygon
/// while it let a mover pass, 5 steps in contact) reaches the goal with no contact.
#[test]
fn a_belief_too_wide_for_the_clutter_is_stopped_by_name_by_the_cloud_guard() {
    let mut sc = generate::generate(Family::Clutter, 3, 6)
        .unwrap()
        .spec
        .validate()
        .unwrap();
    // On the paper's loop (the clearance and the default guard off), as measured; the default
    // loop's runs are in
    // `the_cloud_guard_is_on_by_default_only_for_a_belief_wider_than_its_spread`.
    paper_loop(&mut sc);
    let mut guarded = sc.clone();
    always_guarded(&mut guarded);
    for seed in [1, 3] {
        let before = slap::sim::run(&sc, seed).unwrap();
        assert!(longest_contact(&before) > 3, "{:?}", before.summary);
        let r = slap::sim::run(&guarded, seed).unwrap();
        let s = &r.summary;
        assert_eq!(s.collisions, 0, "seed {seed}: {s:?}");
        assert!(s.steps < sc.max_steps, "seed {seed}: {s:?}");
        match &s.stop_reason {
            StopReason::Stuck { steps, reason } => {
                assert_eq!(*steps, 2 * sc.planner.max_held_steps, "{reason}");
                assert!(
                    reason.contains("the cloud guard") && reason.contains("too wide"),
                    "{reason}"
                );
            }
            other => panic!("seed {seed}: {other:?}"),
        }
    }
    let mut sc = generate::generate(Family::Dynamic, 3, 0)
        .unwrap()
        .spec
        .validate()
        .unwrap();
    // With the default loop (the belief clearance; the cloud guard on while the belief is
    // wide) the contact is at most 3 steps in a row.
    let with_clearance = slap::sim::run(&sc, 1).unwrap();
    assert!(
        longest_contact(&with_clearance) <= 3,
        "{:?}",
        with_clearance.summary
    );
    paper_loop(&mut sc);
    let before = slap::sim::run(&sc, 1).unwrap();
    assert!(longest_contact(&before) > 3, "{:?}", before.summary);
    always_guarded(&mut sc);
    let r = slap::sim::run(&sc, 1).unwrap();
    assert!(r.summary.success, "{:?}", r.summary);
    assert_eq!(r.summary.collisions, 0, "{:?}", r.summary);
}

/// "Parks below the goal probability" where the belief can pass: on `static-s2-005` (the
/// mecanum base, a two-mode prior, goal radius 0.25 m at probability 0.97; `cloud-parked.toml`)
/// the plan parks the estimate, the particle of highest kernel density, on the goal; it
/// moves among the particles from step to step and the goal disc, centred on it, holds at
/// best 0.959 of the weight: `goal_uncertain` after 115 steps. Parking the cloud instead
/// (`planner.park_cloud`, on by default: one step puts the centre of the particles' densest
/// goal-sized disc on the goal, `docs/deviations.md`, "The cloud parked at the goal"), the
/// goal test passes at step 81 with the true robot in the goal.
#[test]
fn the_cloud_and_not_the_estimate_is_parked_on_the_goal() {
    let estimate_parked = run_with("cloud-parked.toml", |sc| sc.planner.park_cloud = false);
    let s = &estimate_parked.summary;
    match &s.stop_reason {
        StopReason::GoalUncertain {
            best_goal_probability,
            ..
        } => assert!(*best_goal_probability < 0.97, "{s:?}"),
        other => panic!("{other:?}"),
    }
    assert!(!any_event(&estimate_parked, "planner.park_cloud"));
    let r = run("cloud-parked.toml");
    assert!(
        r.summary.success && r.summary.collisions == 0,
        "{:?}",
        r.summary
    );
    assert!(any_event(
        &r,
        "centres the particles' goal disc on the goal"
    ));
    assert!(
        r.summary.steps < s.steps,
        "{} against {}",
        r.summary.steps,
        s.steps
    );
}
