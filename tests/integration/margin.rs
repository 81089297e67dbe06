//! The belief margin (`[planner.margin]`, `docs/barrier.md`): its levels are covers of the
//! polygons grown by each level's margin, the controller picks the level that covers `z σ`
//! of the belief's position spread and steps it down when the estimate is inside, and with
//! the margin off nothing changes.

use slap::controller::{Agent, Controller};
use slap::scenario::{from_toml, Scenario};
use std::path::Path;

const CONVEX: &str = include_str!("../../scenarios/convex.toml");

/// `convex.toml` with a point robot of radius 0.1 m, a wall left of the start (its nearest
/// edge 0.3 m from the start) and `margin` appended.
fn walled(margin: &str) -> Scenario {
    let text = CONVEX.replace("u_max = 1.0 ", "u_max = 1.0\nradius = 0.1 ");
    let text = format!(
        "{text}\n[[obstacles]]\nname = \"wall\"\npolygon = [[-0.6, -1.5], [-0.3, -1.5], [-0.3, 1.5], [-0.6, 1.5]]\n\n{margin}\n"
    );
    from_toml(&text, Path::new("walled.toml")).unwrap()
}

/// Whether the point `p` lies in one of the ellipses of ball 0 at margin level `level`.
fn inside(sc: &Scenario, level: usize, p: [f64; 2]) -> bool {
    let p = nalgebra::Vector2::new(p[0], p[1]);
    sc.layer(level).barrier_frames[0][0]
        .iter()
        .any(|e| e.ellipse.value(&p) <= 1.0)
}

/// The largest level from `asked` down whose ellipses do not hold the point `x`.
fn largest_free_level(sc: &Scenario, x: &[f64], asked: usize) -> usize {
    (0..=asked)
        .rev()
        .find(|&l| !inside(sc, l, [x[0], x[1]]))
        .unwrap()
}

/// Asserts that `events` report the margin of level `level`.
fn assert_reports_level(sc: &Scenario, events: &[String], level: usize, what: &str) {
    let m = reported_margin(events).expect("a margin event");
    assert!(
        (m - sc.layer(level).margin).abs() < 1e-9,
        "{what}: {m} against level {level}, {events:?}"
    );
}

/// The margin (m) the first decision's events report, if any.
fn reported_margin(events: &[String]) -> Option<f64> {
    events.iter().find_map(|e| {
        let rest = e.strip_prefix("belief margin ")?;
        rest.split(" m").next()?.parse().ok()
    })
}

#[test]
fn every_level_covers_the_polygon_grown_by_its_margin() {
    let sc = walled("[planner.margin]\nsigmas = 2.0\nmax = 0.15\nlevels = 3");
    assert_eq!(sc.margin_layers.len(), 3);
    for (l, want) in [(0, 0.0), (1, 0.05), (2, 0.10), (3, 0.15)] {
        let layer = sc.layer(l);
        assert!(
            (layer.margin - want).abs() < 1e-12,
            "level {l}: {}",
            layer.margin
        );
        // Points at distance radius + margin from the wall's boundary, all round it, are in
        // the level's cover; points 2 cm further out on the wall's long sides, where the
        // cover hugs the polygon, are outside the next smaller level's.
        // (0.995: the MVEE is computed to a tolerance.)
        let d = 0.995 * (0.1 + want);
        for k in 0..64 {
            let a = k as f64 * std::f64::consts::TAU / 64.0;
            let (s, c) = a.sin_cos();
            for corner in [[-0.6, -1.5], [-0.3, -1.5], [-0.3, 1.5], [-0.6, 1.5]] {
                let p = [corner[0] + d * c, corner[1] + d * s];
                // Only the points outside the polygon's other corners' reach matter; every
                // one of them is at distance ≤ d from the polygon, so it must be covered.
                assert!(inside(&sc, l, p), "level {l}: {p:?} not covered");
            }
        }
        if l > 0 {
            let p = [-0.3 + 0.1 + want - 0.01, 0.0];
            assert!(inside(&sc, l, p), "level {l}: {p:?}");
        }
    }
    // The levels are not all the same ellipses: the start side of the wall moves out.
    let x_edge = |l: usize| {
        (0..=400)
            .map(|i| -0.3 + i as f64 * 0.001)
            .find(|&x| !inside(&sc, l, [x, 0.0]))
            .unwrap()
    };
    for l in 1..=3 {
        assert!(x_edge(l) > x_edge(l - 1) + 0.03, "level {l}");
    }
}

#[test]
fn the_margin_is_stepped_down_while_the_estimate_is_inside_a_level() {
    // A huge z wants the largest level; the controller takes the largest level whose
    // ellipses hold neither the estimate nor the goal.
    let sc = walled("[planner.margin]\nsigmas = 1000.0\nmax = 1.0\nlevels = 5");
    let mut ctl = Controller::new(&sc, 1).unwrap();
    let x = ctl.estimate();
    let free = |l: usize| !inside(&sc, l, [x[0], x[1]]);
    // The test's own precondition: the largest level holds the estimate, the base does not.
    assert!(!free(5) && free(0), "estimate {x:?}");
    let want = largest_free_level(&sc, &x, 5);
    assert!(want > 0, "no level between 0 and 5 is free: {x:?}");
    let decision = ctl.act(0.0).unwrap();
    assert_reports_level(&sc, &decision.events, want, "stepped down");
    assert!(
        decision.events.iter().any(|e| e.contains("stepped down")),
        "{:?}",
        decision.events
    );
    // The plan it chose is checked against that level's ellipses.
    let plan = decision.plan.expect("a plan");
    assert_ne!(plan.status, slap::planner::PlanStatus::NoCollisionFreePlan);
    for p in &plan.best().trajectory {
        assert!(
            !inside(&sc, want, [p[0], p[1]]),
            "planned {p:?} inside level {want}"
        );
    }
}

#[test]
fn a_narrow_belief_gets_a_small_margin_and_a_wide_one_the_largest() {
    // z σ below the first level's 0.05 m asks for level 1; the prior of convex.toml is two
    // modes 0.68 m apart, so σ > 0.3 m and z = 2 asks for more than the largest level (3).
    // Either is stepped down only if the estimate is inside it.
    for (sigmas, asked) in [(1e-6, 1), (2.0, 3)] {
        let sc = walled(&format!("[planner.margin]\nsigmas = {sigmas}"));
        let mut ctl = Controller::new(&sc, 1).unwrap();
        let x = ctl.estimate();
        let want = largest_free_level(&sc, &x, asked);
        assert!(
            want > 0,
            "sigmas {sigmas}: the estimate {x:?} is inside level 1"
        );
        let d = ctl.act(0.0).unwrap();
        assert_reports_level(&sc, &d.events, want, &format!("sigmas {sigmas}"));
    }
}

#[test]
fn with_the_margin_off_a_run_is_the_same_bit_for_bit() {
    let plain = walled("");
    let off = walled("[planner.margin]\nsigmas = 0.0\nmax = 0.3");
    assert!(off.margin_layers.is_empty());
    let a = slap::sim::run(&plain, 3).unwrap();
    let b = slap::sim::run(&off, 3).unwrap();
    assert_eq!(a.steps.len(), b.steps.len());
    for (x, y) in a.steps.iter().zip(&b.steps) {
        assert_eq!(x.true_state, y.true_state);
        assert_eq!(x.control, y.control);
        assert!(x.events.iter().all(|e| !e.contains("belief margin")));
    }
}

#[test]
fn a_level_whose_ellipses_hold_the_goal_is_marked_at_load_and_never_used() {
    // A second wall 0.5 m right of the goal (2, 2): the larger levels swallow the goal.
    let sc = walled(
        "[[obstacles]]\nname = \"post\"\npolygon = [[2.5, 1.0], [2.7, 1.0], [2.7, 3.0], [2.5, 3.0]]\n\n[planner.margin]\nsigmas = 1000.0\nmax = 0.6\nlevels = 6",
    );
    let held: Vec<bool> = sc.margin_layers.iter().map(|l| l.holds_goal).collect();
    for (l, &h) in held.iter().enumerate() {
        assert_eq!(h, inside(&sc, l + 1, [2.0, 2.0]), "level {}", l + 1);
    }
    // The test's own precondition: some levels hold the goal, level 1 does not.
    assert!(held.iter().any(|&h| h) && !held[0], "{held:?}");
    let mut ctl = Controller::new(&sc, 1).unwrap();
    let d = ctl.act(0.0).unwrap();
    let m = reported_margin(&d.events).expect("a margin event");
    let level = (0..=6)
        .find(|&l| (sc.layer(l).margin - m).abs() < 1e-9)
        .unwrap();
    assert!(level > 0 && !held[level - 1], "level {level}: {held:?}");
}

#[test]
fn a_plan_at_a_margin_gets_the_margins_newton_iterations_and_no_more() {
    // The largest free level is above zero (the test above); its first plan, cold, takes
    // more than 3 Newton iterations with the solver's own cap and 3 at most with the
    // margin's, every candidate.
    let iterations = |cap: usize| {
        let sc = walled(&format!(
            "[planner.margin]\nsigmas = 1000.0\nmax = 1.0\nlevels = 5\nnewton_iterations = {cap}"
        ));
        let mut ctl = Controller::new(&sc, 1).unwrap();
        let plan = ctl.act(0.0).unwrap().plan.expect("a plan");
        plan.candidates
            .iter()
            .map(|c| c.solve.inner_iterations)
            .collect::<Vec<_>>()
    };
    let capped = iterations(3);
    assert!(capped.iter().all(|&n| n <= 3), "{capped:?}");
    let full = iterations(100);
    assert!(full.iter().any(|&n| n > 3), "{full:?}");
    // The key is validated by name.
    let text = CONVEX.to_string() + "\n[planner.margin]\nsigmas = 1.0\nnewton_iterations = 0\n";
    let err = from_toml(&text, Path::new("m.toml"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("planner.margin.newton_iterations"), "{err}");
}

/// The margins (m) of a step's "planned again" events: (the level that failed, the level
/// planned next, whether that plan started from the failed plan's iterate).
fn step_downs(events: &[String]) -> Vec<(f64, f64, bool)> {
    events
        .iter()
        .filter_map(|e| {
            let rest = e.strip_prefix("no collision-free plan with the belief margin ")?;
            let (failed, rest) = rest.split_once(" m: planned again with ")?;
            let (next, rest) = rest.split_once(" m")?;
            Some((
                failed.parse().ok()?,
                next.parse().ok()?,
                rest.contains("iterate that clears it"),
            ))
        })
        .collect()
}

/// When a margin's plan fails, the highest lower level one of its candidates already clears
/// is planned next, from that candidate: a barrier solve from a collision-free start stays
/// collision-free, so such a step never steps down again and never ends without a
/// collision-free plan. `dynamic.toml` at one standard deviation, seeds 1–3, steps down
/// this way (measured: 81 such steps in 20 seeds, none stepped down again).
#[test]
fn a_failed_margin_is_planned_again_from_its_iterate_at_the_highest_level_it_clears() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/dynamic.toml"
    ))
    .unwrap()
        + "\n[planner.margin]\nsigmas = 1.0\n";
    let sc = from_toml(&text, Path::new("dynamic-margin.toml")).unwrap();
    let mut seeded = 0;
    for seed in 1..=3 {
        let run = slap::sim::run(&sc, seed).unwrap();
        for step in &run.steps {
            let downs = step_downs(&step.events);
            for (i, &(failed, next, from_iterate)) in downs.iter().enumerate() {
                assert!(next < failed, "seed {seed}, step {}: {downs:?}", step.step);
                if from_iterate {
                    seeded += 1;
                    assert_eq!(
                        i + 1,
                        downs.len(),
                        "seed {seed}, step {}: {:?}",
                        step.step,
                        step.events
                    );
                    assert!(
                        !step
                            .events
                            .iter()
                            .any(|e| e.contains("NoCollisionFreePlan")),
                        "seed {seed}, step {}: {:?}",
                        step.step,
                        step.events
                    );
                }
            }
        }
    }
    assert!(
        seeded > 0,
        "no step planned again from a failed margin's iterate"
    );
}

/// Under a plan budget a failed margin is planned again at once with no margin
/// (`controller::MARGIN_BUDGET_SHARE`, `docs/barrier.md`): stepping down level by level
/// spent the budget on margins that did not fit, and on BARN steps ended past the deadline
/// or with no plan. `dynamic.toml` at one standard deviation, seeds 1–3: without a budget
/// some step goes from 0.10 m or 0.15 m to 0.05 m; with a budget (60 s, never reached, so
/// the runs are reproducible) every step-down goes to 0, and every plan records the
/// step's whole budget, whatever share of it the margin's plan had.
#[test]
fn under_a_plan_budget_a_failed_margin_is_planned_again_with_no_margin_at_once() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/dynamic.toml"
    ))
    .unwrap()
        + "\n[planner.margin]\nsigmas = 1.0\n";
    assert!(text.contains("\n[planner]\n"));
    let budgeted = text.replace("\n[planner]\n", "\n[planner]\ntime_budget_ms = 60000\n");
    let free = from_toml(&text, Path::new("dynamic-margin.toml")).unwrap();
    let budgeted = from_toml(&budgeted, Path::new("dynamic-margin-budget.toml")).unwrap();
    let (mut between, mut to_zero) = (0, 0);
    for seed in 1..=3 {
        let run = slap::sim::run(&free, seed).unwrap();
        between += run
            .steps
            .iter()
            .flat_map(|s| step_downs(&s.events))
            .filter(|&(_, next, _)| next > 0.0)
            .count();
        let run = slap::sim::run(&budgeted, seed).unwrap();
        for step in &run.steps {
            let downs = step_downs(&step.events);
            assert!(
                downs.len() <= 1 && downs.iter().all(|&(_, next, _)| next == 0.0),
                "seed {seed}, step {}: {downs:?}",
                step.step
            );
            to_zero += downs.len();
            if let Some(p) = &step.plan {
                let b = p
                    .time_budget_ms
                    .expect("a budgeted plan records its budget");
                assert!((b - 60_000.0).abs() < 1.0, "step {}: {b}", step.step);
            }
        }
    }
    assert!(
        between > 0,
        "no step stepped down to a margin above zero without a budget"
    );
    assert!(to_zero > 0, "no failed margin under the budget");
}
