//! `slap compare` and the baselines behind it: every planner runs the same seeds, the table
//! agrees with each planner's own `summary.json` and with paired differences recomputed
//! here from `runs.jsonl`; the `gaussian` loop starts from the moment-matched prior and the
//! `shortest-path` loop goes around the obstacles without optimising.

use serde_json::Value;
use slap::belief::GaussianBelief;
use slap::controller::Variant;
use slap::eval::PlannerChoice;
use slap::sim::run_variant;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use crate::common;
use common::temp_dir;

const CONVEX: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/convex.toml");
const COMPARISON: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/comparison.toml");
const RUNS: usize = 3;

fn slap() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slap"))
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `index → (seed, estimation_error, success)` of a planner's `runs.jsonl`.
fn runs(dir: &Path) -> BTreeMap<u64, (u64, Option<f64>, bool)> {
    std::fs::read_to_string(dir.join("runs.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).unwrap();
            (
                v["index"].as_u64().unwrap(),
                (
                    v["seed"].as_u64().unwrap(),
                    v["summary"]["estimation_error"].as_f64(),
                    v["summary"]["success"].as_bool().unwrap(),
                ),
            )
        })
        .collect()
}

#[test]
fn compare_runs_every_planner_on_the_same_seeds_and_tabulates_them() {
    let out = temp_dir("all");
    let o = slap()
        .args([
            "compare",
            CONVEX,
            "--runs",
            &RUNS.to_string(),
            "--jobs",
            "2",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let names = ["slap", "no-info", "shortest-path", "gaussian"];
    for n in names {
        assert!(stdout.contains(&format!("| {n} |")), "{stdout}");
    }
    let cmp = json(&out.join("compare.json"));
    assert_eq!(cmp["runs_per_planner"], RUNS);
    let rows = cmp["planners"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    let reference = runs(&out.join("slap"));
    assert_eq!(reference.len(), RUNS);
    for (row, name) in rows.iter().zip(names) {
        assert_eq!(row["planner"], name);
        let dir = out.join(name);
        // The row is the planner's own Monte Carlo summary.
        let summary = json(&dir.join("summary.json"));
        assert_eq!(summary["planner"], name);
        for key in [
            "success_rate",
            "collision_rate",
            "estimation_error",
            "steps",
        ] {
            assert_eq!(row[key], summary[key], "{name} {key}");
        }
        // Same seeds for every planner.
        let these = runs(&dir);
        let seeds = |m: &BTreeMap<u64, (u64, Option<f64>, bool)>| {
            m.iter().map(|(i, v)| (*i, v.0)).collect::<Vec<_>>()
        };
        assert_eq!(seeds(&these), seeds(&reference), "{name}");
        // The paired numbers, recomputed from the runs.
        if name == "slap" {
            assert!(row["paired"].is_null());
            continue;
        }
        let d: Vec<f64> = these
            .iter()
            .map(|(i, v)| v.1.unwrap() - reference[i].1.unwrap())
            .collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let paired = &row["paired"];
        assert_eq!(paired["reference"], "slap");
        let got = paired["estimation_error_difference"]["mean"]
            .as_f64()
            .unwrap();
        assert!((got - mean).abs() < 1e-12, "{name}: {got} vs {mean}");
        let only_this = these.iter().filter(|(i, v)| v.2 && !reference[i].2).count();
        assert_eq!(paired["success_only_this"], only_this, "{name}");
        let p = paired["mcnemar_p"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&p));
    }
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(md.contains("Δ error vs slap") && md.contains("git "));
    let png = std::fs::read(out.join("compare.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let svg = std::fs::read_to_string(out.join("compare.svg")).unwrap();
    assert!(svg.contains("shortest-path") && svg.contains("success rate"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn compare_refuses_bad_planner_lists() {
    let out = temp_dir("bad");
    for list in ["slap,slap", "slap,ekf", ""] {
        let o = slap()
            .args(["compare", CONVEX, "--runs", "1", "--planners", list])
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "`{list}`");
    }
    // Nothing was run for a refused list.
    assert!(!out.join("slap").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn gaussian_loop_starts_from_the_moment_matched_prior() {
    let sc = slap::scenario::load(Path::new(CONVEX)).unwrap();
    let run = run_variant(&sc, 42, PlannerChoice::Gaussian.variant()).unwrap();
    let prior = GaussianBelief::moment_match(&sc.belief.initial).unwrap();
    let first = &run.steps[0];
    assert_eq!(first.estimate, prior.mean);
    assert!((first.position_variance - prior.position_variance()).abs() < 1e-15);
    assert!((first.goal_probability - prior.goal_probability([2.0, 2.0], 0.15)).abs() < 1e-15);
    // The EKF keeps no particles: no filter diagnostics, pictures drawn from the Gaussian.
    assert!(run.steps.iter().all(|s| s.filter.is_none()));
    assert_eq!(
        first.particles.len(),
        sc.belief.particles.min(sc.max_output_particles)
    );
    // The paper's loop on the same seed starts from the sampled prior's MAP instead.
    let paper = run_variant(&sc, 42, Variant::default()).unwrap();
    assert_ne!(paper.steps[0].estimate, prior.mean);
    assert!(paper.steps.iter().take(3).all(|s| s.filter.is_some()));
}

#[test]
fn shortest_path_goes_around_the_wall_without_optimising() {
    let sc = slap::scenario::load(Path::new(COMPARISON)).unwrap();
    let run = run_variant(&sc, sc.seed, PlannerChoice::ShortestPath.variant()).unwrap();
    let s = &run.summary;
    // It reaches the goal region without touching the wall (whether the belief then gets
    // sure enough to stop is what the comparison measures: here the only landmark is far).
    assert_eq!(s.collisions, 0, "{:?}", s.stop_reason);
    let near_goal = run
        .steps
        .iter()
        .any(|st| (st.true_state[0] - 4.0).hypot(st.true_state[1] - 4.0) <= 0.3);
    assert!(near_goal);
    let plans: Vec<_> = run.steps.iter().filter_map(|st| st.plan.as_ref()).collect();
    assert!(!plans.is_empty());
    assert!(plans
        .iter()
        .all(|p| p.chosen == "shortest_path" && p.iterations == 0));
    // The first path bends around an end of the wall: longer than the straight line.
    let first = &plans[0].trajectory;
    let length: f64 = first
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    let straight = (4.0 - first[0][0]).hypot(4.0 - first[0][1]);
    assert!(
        first.len() > 2 && length > straight + 0.1,
        "{length} vs {straight}"
    );
    // Full speed while far from the goal: one step covers u_max·dt = 0.2 m.
    let c = run.steps[0].control.as_ref().unwrap();
    assert!((c[0].hypot(c[1]) - 1.0).abs() < 1e-9, "{c:?}");
}
