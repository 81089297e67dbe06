//! `slap mc` and `slap mc-merge`: a Monte Carlo split into two shards and merged gives the
//! same `summary.json` as the whole Monte Carlo at once (apart from timing and provenance),
//! whatever the thread count; seeds follow the documented derivation; merges of overlapping
//! or foreign slices are refused.

use serde_json::Value;
use slap::eval::{run_seed, PlannerChoice};
use std::path::Path;
use std::process::{Command, Output, Stdio};

use crate::common;
use common::temp_dir;

const CONVEX: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/convex.toml");
const RUNS: usize = 6;

fn slap() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slap"))
}

fn mc(out: &Path, extra: &[&str]) -> Command {
    let mut c = slap();
    c.args(["mc", CONVEX, "--runs", &RUNS.to_string(), "--out"])
        .arg(out)
        .args(extra);
    c
}

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn results_only(mut v: Value) -> Value {
    let o = v.as_object_mut().unwrap();
    assert!(o.remove("timing").is_some() && o.remove("provenance").is_some());
    v
}

fn lines(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("runs.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn shards_merged_equal_the_whole_monte_carlo() {
    let root = temp_dir("shards");
    let (whole, s0, s1, merged) = (
        root.join("whole"),
        root.join("s0"),
        root.join("s1"),
        root.join("merged"),
    );
    ok(mc(&whole, &["--jobs", "2"]).output().unwrap());
    // The two shards at the same time, one thread each.
    let spawn = |dir: &Path, shard: &str| {
        mc(dir, &["--jobs", "1", "--shard", shard])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(&s0, "0/2"), spawn(&s1, "1/2"));
    ok(a.wait_with_output().unwrap());
    ok(b.wait_with_output().unwrap());
    let merge = ok(slap()
        .arg("mc-merge")
        .arg(&s1)
        .arg(&s0)
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap());
    assert!(String::from_utf8_lossy(&merge.stdout).contains("success rate"));

    let full = json(&whole.join("summary.json"));
    assert_eq!(
        results_only(full.clone()),
        results_only(json(&merged.join("summary.json")))
    );
    // A shard's summary covers its slice only.
    let shard = json(&s0.join("summary.json"));
    assert_eq!(shard["runs"], 3);
    assert_eq!(shard["runs_missing"], 3);
    assert_eq!(shard["provenance"]["settings"]["shard"], "0/2");
    assert_ne!(results_only(shard), results_only(full.clone()));

    // Documented keys and provenance.
    assert_eq!(full["runs"], RUNS);
    assert_eq!(full["planner"], "slap");
    assert_eq!(full["success_rate"]["n"], RUNS);
    let w = full["success_rate"]["wilson95"].as_array().unwrap();
    let rate = full["success_rate"]["rate"].as_f64().unwrap();
    assert!(w[0].as_f64().unwrap() <= rate && rate <= w[1].as_f64().unwrap());
    for key in ["estimation_error", "path_length", "effort", "steps"] {
        assert_eq!(full[key]["n"], RUNS, "{key}");
        assert!(full[key]["ci95"].is_array(), "{key}");
    }
    assert!(full["timing"]["plan_time_ms"]["p95"].as_f64().unwrap() > 0.0);
    for key in ["version", "git_revision", "host", "date"] {
        assert!(full["provenance"][key].is_string(), "{key}");
    }
    assert_eq!(full["provenance"]["settings"]["jobs"], 2);
    for f in ["summary.md", "mc.svg", "mc.png"] {
        assert!(merged.join(f).is_file(), "{f}");
    }

    // runs.jsonl: one line per run with the derived seed; shards hold their slices.
    let mut seen: Vec<u64> = lines(&whole)
        .iter()
        .map(|l| {
            let i = l["index"].as_u64().unwrap();
            assert_eq!(l["seed"].as_u64().unwrap(), run_seed(1, i as usize));
            assert!(l["summary"]["success"].is_boolean());
            i
        })
        .collect();
    seen.sort();
    assert_eq!(seen, (0..RUNS as u64).collect::<Vec<_>>());
    assert!(lines(&s1)
        .iter()
        .all(|l| l["index"].as_u64().unwrap() % 2 == 1));
    let merged_order: Vec<u64> = lines(&merged)
        .iter()
        .map(|l| l["index"].as_u64().unwrap())
        .collect();
    assert_eq!(merged_order, (0..RUNS as u64).collect::<Vec<_>>());

    // Overlapping slices, and runs of another experiment, are refused (exit code 2).
    let refused = |dirs: &[&Path], needle: &str| {
        let out = slap()
            .arg("mc-merge")
            .args(dirs)
            .arg("--out")
            .arg(root.join("refused"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "{err}");
    };
    refused(&[&s0, &s0], "not disjoint");
    refused(&[&whole, &s1], "not disjoint");
    let foreign = root.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    let text = std::fs::read_to_string(s1.join("runs.jsonl")).unwrap();
    std::fs::write(
        foreign.join("runs.jsonl"),
        text.replace("\"planner\":\"slap\"", "\"planner\":\"no-info\""),
    )
    .unwrap();
    refused(&[&s0, &foreign], "another experiment");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn bad_mc_arguments_exit_2() {
    for args in [
        vec!["--shard", "2/2"],
        vec!["--planner", "ekf"],
        vec!["--jobs", "0"],
    ] {
        let out = slap()
            .args(["mc", CONVEX, "--runs", "2", "--out"])
            .arg(temp_dir("bad"))
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
}

#[test]
fn no_info_planner_switches_the_information_cost_off() {
    let sc = slap::scenario::load(Path::new(CONVEX)).unwrap();
    assert!(sc.planner.info_weight > 0.0);
    assert_eq!(PlannerChoice::NoInfo.apply(&sc).planner.info_weight, 0.0);
    assert_eq!(
        PlannerChoice::Slap.apply(&sc).planner.info_weight,
        sc.planner.info_weight
    );
}

/// Runs `args` expecting exit code 2 and one `error:` line containing every needle.
fn refused_with(mut c: Command, needles: &[&str]) {
    let out = c.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: "), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in {err}");
    }
}

#[test]
fn an_interrupted_monte_carlo_resumes_to_the_same_summary() {
    let root = temp_dir("resume");
    let (whole, cut) = (root.join("whole"), root.join("cut"));
    ok(mc(&whole, &["--jobs", "2"]).output().unwrap());
    let text = std::fs::read_to_string(whole.join("runs.jsonl")).unwrap();
    let full: Vec<&str> = text.lines().collect();
    assert_eq!(full.len(), RUNS);
    // A kill after three runs, in the middle of writing the fourth line.
    let half = &full[3][..full[3].len() / 2];
    let interrupted = format!("{}\n{}\n{}\n{half}", full[0], full[1], full[2]);
    std::fs::create_dir_all(&cut).unwrap();
    std::fs::write(cut.join("runs.jsonl"), &interrupted).unwrap();

    // Without --resume the directory is not touched.
    refused_with(
        mc(&cut, &[]),
        &[
            &cut.display().to_string(),
            "runs.jsonl",
            "--resume",
            "--force",
        ],
    );
    // Runs of another experiment or slice, and damaged files, are refused.
    refused_with(
        mc(&cut, &["--resume", "--planner", "no-info"]),
        &["cannot resume", "planner slap, not no-info"],
    );
    let mut five = slap();
    five.args(["mc", CONVEX, "--runs", "5", "--resume", "--out"])
        .arg(&cut);
    refused_with(five, &["another experiment", "--runs 6, not 5"]);
    let first: Value = serde_json::from_str(full[0]).unwrap();
    let other_slice = if first["index"].as_u64().unwrap() % 2 == 0 {
        "1/2"
    } else {
        "0/2"
    };
    refused_with(
        mc(&cut, &["--resume", "--shard", other_slice]),
        &["line 1", "not in shard"],
    );
    let edited = root.join("edited.toml");
    std::fs::write(
        &edited,
        format!("{}\n# edited\n", std::fs::read_to_string(CONVEX).unwrap()),
    )
    .unwrap();
    let mut foreign = slap();
    foreign
        .arg("mc")
        .arg(&edited)
        .args(["--runs", "6", "--resume", "--out"])
        .arg(&cut);
    refused_with(
        foreign,
        &["another experiment", "scenario convex (fnv1a64:"],
    );
    let damaged = root.join("damaged");
    std::fs::create_dir_all(&damaged).unwrap();
    for (bad, needle) in [
        (
            format!("{}\n{{\"index\": 2, \"se\n{}\n", full[0], full[1]),
            "line 2: cannot resume",
        ),
        (format!("{}\n{}\n", full[0], full[0]), "appears twice"),
    ] {
        std::fs::write(damaged.join("runs.jsonl"), bad).unwrap();
        refused_with(mc(&damaged, &["--resume"]), &[needle]);
    }
    // `--force` and `--resume` exclude each other (a usage error).
    let both = mc(&cut, &["--resume", "--force"]).output().unwrap();
    assert_eq!(both.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(cut.join("runs.jsonl")).unwrap(),
        interrupted,
        "a refused resume leaves runs.jsonl as it was"
    );

    // The resume drops the half line, runs the three missing runs and gives the same summary.
    let out = ok(mc(&cut, &["--resume", "--jobs", "1"]).output().unwrap());
    assert!(String::from_utf8_lossy(&out.stdout).contains("resumed          3 runs"));
    let resumed = json(&cut.join("summary.json"));
    assert_eq!(resumed["provenance"]["settings"]["resumed"], 3);
    let reference = json(&whole.join("summary.json"));
    assert_eq!(reference["provenance"]["settings"]["resumed"], 0);
    assert_eq!(results_only(resumed), results_only(reference.clone()));
    let after = std::fs::read_to_string(cut.join("runs.jsonl")).unwrap();
    let after: Vec<&str> = after.lines().collect();
    assert_eq!(after.len(), RUNS);
    assert_eq!(&after[..3], &full[..3], "kept lines are kept byte for byte");
    let by_index = |ls: &[&str]| {
        let mut v: Vec<Value> = ls
            .iter()
            .map(|l| {
                let mut v: Value = serde_json::from_str(l).unwrap();
                v.as_object_mut().unwrap().remove("run_time_ms");
                v["plan_times_ms"] = Value::Null;
                v["summary"]["plan_time_ms"] = Value::Null;
                v
            })
            .collect();
        v.sort_by_key(|v| v["index"].as_u64());
        v
    };
    assert_eq!(by_index(&after), by_index(&full));
    // Resuming a finished Monte Carlo runs nothing and gives the same summary again.
    let again = ok(mc(&cut, &["--resume"]).output().unwrap());
    assert!(String::from_utf8_lossy(&again.stdout).contains("resumed          6 runs"));
    let again = json(&cut.join("summary.json"));
    assert_eq!(again["timing"]["plans"], reference["timing"]["plans"]);
    assert_eq!(results_only(again), results_only(reference));
    let _ = std::fs::remove_dir_all(&root);
}
