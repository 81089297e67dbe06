//! The closed loop on the shipped convex scenario: success, reproducibility, and the effect
//! of the information cost.

use slap::scenario;
use std::path::Path;

fn convex() -> scenario::Scenario {
    scenario::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/convex.toml"
    )))
    .unwrap()
}

#[test]
fn convex_scenario_reaches_the_goal_on_several_seeds() {
    let sc = convex();
    for seed in [1, 2, 3] {
        let run = slap::sim::run(&sc, seed).unwrap();
        let s = &run.summary;
        assert!(s.success, "seed {seed}: {s:?}");
        assert_eq!(s.collisions, 0);
        assert!(s.final_goal_probability > sc.goal.probability);
        // Every applied control respects the saturation.
        for st in &run.steps {
            if let Some(u) = &st.control {
                assert!(u[0].hypot(u[1]) <= 1.0 + 1e-12, "seed {seed}: {u:?}");
            }
        }
    }
}

/// A run as JSON without its wall-clock plan times (the only fields allowed to differ).
fn strip(r: &slap::sim::RunRecord) -> serde_json::Value {
    let mut v = serde_json::to_value(r).unwrap();
    v["summary"]["plan_time_ms"] = serde_json::Value::Null;
    for s in v["steps"].as_array_mut().unwrap() {
        if s["plan"].is_object() {
            s["plan"]["plan_time_ms"] = serde_json::Value::Null;
        }
    }
    v
}

#[test]
fn same_seed_same_run_bit_for_bit() {
    let sc = convex();
    let a = slap::sim::run(&sc, 11).unwrap();
    let b = slap::sim::run(&sc, 11).unwrap();
    assert_eq!(strip(&a), strip(&b));
    let c = slap::sim::run(&sc, 12).unwrap();
    assert_ne!(
        strip(&a)["steps"][1]["true_state"],
        strip(&c)["steps"][1]["true_state"]
    );
}

#[test]
fn information_cost_bends_the_path_toward_the_landmarks() {
    // The landmarks lie below the start–goal diagonal: with the information cost the true
    // path swings below it (x − y > 0.3 m somewhere); without, it stays near the diagonal.
    let sc = convex();
    let mut no_info = sc.clone();
    no_info.planner.info_weight = 0.0;
    let swing = |sc: &scenario::Scenario| {
        let run = slap::sim::run(sc, 1).unwrap();
        run.steps
            .iter()
            .map(|s| s.true_state[0] - s.true_state[1])
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (with, without) = (swing(&sc), swing(&no_info));
    assert!(
        with > 0.3 && without < 0.15,
        "with info {with}, without {without}"
    );
}

#[test]
fn receding_horizon_also_reaches_the_goal() {
    // Fixed K: the plan always ends at the goal K steps ahead, so the robot approaches
    // geometrically; it must still stop by the goal test with the true state inside the
    // region. (With a strong information weight a receding plan keeps detouring toward the
    // landmarks and never commits — at λ_I = 5 seed 2 does not arrive in 300 steps — which
    // is why the shipped scenarios use the shrinking horizon; see docs/deviations.md.)
    let mut sc = convex();
    sc.planner.horizon_mode = slap::planner::HorizonMode::Receding;
    sc.planner.horizon = 40;
    sc.planner.info_weight = 1.0;
    let run = slap::sim::run(&sc, 2).unwrap();
    assert!(run.summary.success, "{:?}", run.summary);
    // K = 40 until arrival is overdue (step 40), then at most 40 (the shortest horizon
    // that reaches the goal, issue 13).
    assert!(run
        .steps
        .iter()
        .enumerate()
        .filter_map(|(t, s)| s.plan.as_ref().map(|p| (t, p)))
        .all(|(t, p)| if t < 40 {
            p.horizon == 40
        } else {
            p.horizon <= 40
        }));
}

#[test]
fn appear_seed_13_succeeds_without_collision() {
    // Regression: on `appear.toml` seed 13 the warm start's gradient used to be not finite
    // right after the wall appears (step 9); the run had to rule that candidate out. With the
    // analytic information Hessian and the Newton iterate kept at its iteration limit the
    // failure no longer occurs; the run must still succeed. Ruling out a failing candidate is
    // tested in `planner::plan` (`a_candidate_whose_rollout_is_not_finite_is_ruled_out_not_the_plan`).
    let sc = scenario::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/appear.toml"
    )))
    .unwrap();
    let run = slap::sim::run(&sc, 13).unwrap();
    assert!(run.summary.success, "{:?}", run.summary);
    assert_eq!(run.summary.collisions, 0);
}

#[test]
fn dynamic_run_is_bit_for_bit_reproducible() {
    // The moving-obstacle scenario exercises the tracker, the time-varying barrier and the
    // Newton iterates kept at their iteration limit; no wall-clock limit may change a result.
    let sc = scenario::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/dynamic.toml"
    )))
    .unwrap();
    let a = slap::sim::run(&sc, 2).unwrap();
    let b = slap::sim::run(&sc, 2).unwrap();
    assert!(
        a.summary.unconverged_plans > 0,
        "no unconverged plan exercised"
    );
    assert_eq!(strip(&a), strip(&b));
}

/// The run records how its plans kept their budget: nothing without a budget; with a budget
/// that never binds every plan counted, none cut or late; with one that always binds (1 µs)
/// every plan cut short and the counts agree with the per-step records.
#[test]
fn the_run_summary_counts_budgets_cuts_and_overruns() {
    let mut sc = convex();
    let run = slap::sim::run(&sc, 1).unwrap();
    assert!(run.summary.budget.is_none());
    assert!(run
        .steps
        .iter()
        .filter_map(|s| s.plan.as_ref())
        .all(|p| p.time_budget_ms.is_none() && p.budget_overrun_ms.is_none()));

    sc.planner.time_budget_ms = Some(1e7);
    let run = slap::sim::run(&sc, 1).unwrap();
    let plans: Vec<_> = run.steps.iter().filter_map(|s| s.plan.as_ref()).collect();
    let b = run.summary.budget.expect("budget counts");
    assert_eq!(b.plans, plans.len());
    assert_eq!((b.cut, b.overruns, b.max_overrun_ms), (0, 0, 0.0));

    sc.planner.time_budget_ms = Some(1e-3);
    let run = slap::sim::run(&sc, 1).unwrap();
    let plans: Vec<_> = run.steps.iter().filter_map(|s| s.plan.as_ref()).collect();
    let b = run.summary.budget.expect("budget counts");
    assert_eq!(b.plans, plans.len());
    assert!(b.cut > 0, "{b:?}");
    let late: Vec<f64> = plans
        .iter()
        .map(|p| p.budget_overrun_ms.expect("overrun recorded"))
        .collect();
    assert_eq!(b.overruns, late.iter().filter(|&&o| o > 0.0).count());
    assert_eq!(b.max_overrun_ms, late.iter().copied().fold(0.0, f64::max));
}

/// With a plan budget the explorer, which is not anytime, must not spend the deadline before
/// any solve: a scheduled exploration next to a warm start is postponed while the last one
/// took more than `EXPLORE_BUDGET_SHARE` of the budget, and the step's events say so. With a
/// budget no exploration fits in (1 µs), every exploration after the first plan's is
/// postponed; without a budget none is.
#[test]
fn explorations_that_do_not_fit_the_budget_are_postponed() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut sc = scenario::load(&dir.join("comparison.toml")).unwrap();
    sc.max_steps = 25;
    let every = sc.planner.homotopy_every;
    let postponed = |run: &slap::sim::RunRecord| -> Vec<usize> {
        run.steps
            .iter()
            .filter(|s| {
                s.events
                    .iter()
                    .any(|e| e.starts_with("homotopy exploration postponed"))
            })
            .map(|s| s.step)
            .collect()
    };
    sc.planner.time_budget_ms = None;
    let run = slap::sim::run(&sc, 1).unwrap();
    assert!(postponed(&run).is_empty());
    sc.planner.time_budget_ms = Some(1e-3);
    let run = slap::sim::run(&sc, 1).unwrap();
    let steps = postponed(&run);
    assert!(!steps.is_empty(), "no exploration postponed");
    assert!(steps.iter().all(|t| t % every == 0), "{steps:?}");
    for t in steps {
        let plan = run.steps[t].plan.as_ref().expect("a plan");
        assert_eq!(plan.candidates, 1, "step {t}: only the warm start");
    }
}
