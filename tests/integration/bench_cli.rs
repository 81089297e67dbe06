//! `slap bench`: the JSON of the quick suite has the documented shape (provenance and rows
//! `{name, median_ms, p95_ms, iterations}` with the documented names), and the instance
//! replay re-evaluates a plan's own controls to the plan's cost. About 3 s in release.

use crate::common;
use serde_json::Value;

/// `slap ARGS` in the repository root, which must succeed and print JSON.
fn slap(args: &[&str]) -> Value {
    let out = common::slap(args);
    assert!(
        out.status.success(),
        "slap {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// `slap plan SCENARIO --out DIR` into a fresh temporary directory: the directory and the
/// parsed `plan.json`.
fn planned(scenario: &str, tag: &str) -> (common::TempDir, Value) {
    let dir = common::temp_dir(tag);
    let out = common::slap(&["plan", scenario, "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let plan =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
    (dir, plan)
}

#[test]
fn quick_suite_json_has_provenance_and_named_rows() {
    let v = slap(&["bench", "--quick", "--json"]);
    for key in [
        "version",
        "git_revision",
        "host",
        "date",
        "cpu",
        "cpus",
        "profile",
    ] {
        assert!(v.get(key).is_some(), "missing provenance key {key}: {v}");
    }
    assert_eq!(v["mode"], "quick");
    let rows = v["results"].as_array().expect("results array");
    let names: Vec<&str> = rows.iter().map(|r| r["name"].as_str().unwrap()).collect();
    for want in [
        "convex/cost_gradient",
        "convex/plan",
        "comparison/cost_gradient",
        "comparison/solve_candidate0",
        "comparison/plan_one_candidate",
        "comparison/plan_all_candidates",
        "youbot/solve_candidate0",
        "youbot/plan_all_candidates",
        "barrier/cost_gradient_reach1m",
        "barrier/cost_gradient_reach1m_500_far",
        "dynamic/closed_loop_step",
        "filter/update_n100",
        "filter/update_n100000",
        "map/n1000",
        "map/n100000",
    ] {
        assert!(names.contains(&want), "row {want} missing from {names:?}");
    }
    for r in rows {
        let obj = r.as_object().unwrap();
        assert_eq!(obj.len(), 4, "{r}");
        let (m, p) = (
            r["median_ms"].as_f64().unwrap(),
            r["p95_ms"].as_f64().unwrap(),
        );
        assert!(m > 0.0 && p >= m, "{r}");
        assert!(r["iterations"].as_u64().unwrap() >= 2, "{r}");
    }
}

#[test]
fn instance_replay_evaluates_controls_with_our_cost() {
    let (dir, plan) = planned("scenarios/convex.toml", "cli");
    let controls = dir.join("controls.json");
    std::fs::write(&controls, plan["controls"].to_string()).unwrap();
    let r = slap(&[
        "bench",
        "--instance",
        "scenarios/convex.toml",
        "--repeats",
        "2",
        "--controls",
        controls.to_str().unwrap(),
    ]);
    let planned = plan["cost"]["total"].as_f64().unwrap();
    assert_eq!(r["horizon"], plan["instance"]["horizon"]);
    // The replayed solve is the plan's solve; our cost at the plan's controls is its cost.
    assert_eq!(r["cost"]["total"].as_f64().unwrap(), planned);
    let ev = &r["controls_evaluation"];
    assert_eq!(ev["cost"]["total"].as_f64().unwrap(), planned);
    assert!(ev["terminal_residual"].as_f64().unwrap() < 1e-6);
    assert_eq!(ev["enters_obstacle"], false);
    assert_eq!(r["repeats"], 2);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn instance_replay_is_the_planners_problem_for_every_candidate() {
    // The replayed instance must be the one `slap plan` solves, candidate by candidate: the
    // same initial guess (its cost) and the same optimum. `comparison` has two homotopy
    // candidates; no time budget, so every candidate is optimised whatever the load.
    let (dir, plan) = planned("scenarios/comparison.toml", "cand");
    let candidates = plan["candidates"].as_array().unwrap();
    assert_eq!(candidates.len(), 2);
    for (i, c) in candidates.iter().enumerate() {
        let r = slap(&[
            "bench",
            "--instance",
            "scenarios/comparison.toml",
            "--candidate",
            &i.to_string(),
            "--repeats",
            "1",
        ]);
        assert_eq!(
            r["initial_cost"]["total"], c["initial_cost"]["total"],
            "{i}"
        );
        assert_eq!(r["cost"]["total"], c["cost"]["total"], "{i}");
    }
    let past = common::slap(&[
        "bench",
        "--instance",
        "scenarios/comparison.toml",
        "--candidate",
        "2",
        "--repeats",
        "1",
    ]);
    assert_eq!(past.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&past.stderr).contains("candidate"));
    let _ = std::fs::remove_dir_all(&dir);
}
