//! `slap mc` and `slap mc-merge`: a Monte Carlo split into two shards and merged gives the
//! same `summary.json` as the whole Monte Carlo at once (apart from timing and provenance),
//! whatever the thread count; seeds follow the documented derivation; merges of overlapping
//! or foreign slices are refused.

use serde_json::Value;
use slap::eval::{run_seed, PlannerChoice};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const CONVEX: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/convex.toml");
const RUNS: usize = 6;

fn temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or_default();
    let dir = std::env::temp_dir().join(format!("slap-mc-{tag}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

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
    for key in ["final_error", "path_length", "effort", "steps"] {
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
