//! The `slap` binary: bad scenario files exit with code 2 and one `error:` line naming the
//! file and the key, never a panic; `check` and `plan` succeed on a shipped scenario and
//! `plan.json` has the documented keys (docs/output-format.md).

use std::path::Path;
use std::process::{Command, Output};

use crate::common;
use common::temp_dir;

const CONVEX: &str = include_str!("../../scenarios/convex.toml");

fn slap(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slap"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

fn replace_once(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "`{from}` must occur once");
    text.replacen(from, to, 1)
}

/// Runs `slap <command> <file>` and checks the failure: exit code 2, exactly one line on
/// stderr, starting with `error:`, naming the file and the key, no panic.
fn assert_rejected(command: &str, file: &Path, key: &str) {
    let out = slap(&[command.as_ref(), file.as_os_str()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let label = format!("slap {command} {}", file.display());
    assert_eq!(out.status.code(), Some(2), "{label}: stderr {stderr}");
    assert!(!stderr.contains("panicked"), "{label}: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{label}: one line expected, got {stderr}");
    let line = lines[0];
    assert!(line.starts_with("error: "), "{label}: {line}");
    assert!(
        line.contains(&file.display().to_string()),
        "{label}: {line}"
    );
    assert!(line.contains(&format!("`{key}`")), "{label}: {line}");
    assert!(out.stdout.is_empty(), "{label}: stdout not empty");
}

#[test]
fn bad_files_exit_2_with_one_error_line() {
    let dir = temp_dir("bad");
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "missing_key.toml",
            replace_once(CONVEX, "u_max = 1.0", "").into_bytes(),
            "robot.u_max",
        ),
        (
            "missing_field.toml",
            replace_once(CONVEX, "particles = 500\n", "").into_bytes(),
            "belief.particles",
        ),
        (
            "unknown_key.toml",
            replace_once(CONVEX, "horizon = 60", "horizn = 60").into_bytes(),
            "planner.horizn",
        ),
        (
            "wrong_type.toml",
            replace_once(CONVEX, "dt = 0.1", "dt = \"0.1\"").into_bytes(),
            "dt",
        ),
        (
            "nan.toml",
            replace_once(
                CONVEX,
                "std = [0.12, 0.12]\n\n[goal]",
                "std = [0.12, nan]\n\n[goal]",
            )
            .into_bytes(),
            "belief.initial[1].std[1]",
        ),
        (
            "negative_dt.toml",
            replace_once(CONVEX, "dt = 0.1", "dt = -0.1").into_bytes(),
            "dt",
        ),
        (
            "zero_particles.toml",
            replace_once(CONVEX, "particles = 500", "particles = 0").into_bytes(),
            "belief.particles",
        ),
        (
            "weights.toml",
            replace_once(
                CONVEX,
                "weight = 0.5\nmean = [0.55",
                "weight = 0.4\nmean = [0.55",
            )
            .into_bytes(),
            "belief.initial",
        ),
        (
            "out_of_reach.toml",
            replace_once(CONVEX, "state = [2.0, 2.0]", "state = [50.0, 2.0]").into_bytes(),
            "planner.horizon",
        ),
        (
            "syntax.toml",
            replace_once(CONVEX, "start = [0.0, 0.0]", "start = [0.0, 0.0").into_bytes(),
            "<file>",
        ),
        ("empty.toml", Vec::new(), "name"),
        (
            "garbage.toml",
            vec![0xff, 0xfe, 0x00, 0x9c, 0x80, 0xc3],
            "<file>",
        ),
    ];
    for (name, bytes, key) in &cases {
        let file = dir.join(name);
        std::fs::write(&file, bytes).unwrap();
        assert_rejected("check", &file, key);
    }
    // The same errors come from the other commands, before any work is done.
    let out = dir.join("out");
    for command in ["plan", "run"] {
        let file = dir.join("unknown_key.toml");
        let o = slap(&[
            command.as_ref(),
            file.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{command}");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(stderr.starts_with("error: ") && stderr.contains("`planner.horizn`"));
    }
    assert!(!out.exists(), "nothing is written for an invalid scenario");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn missing_file_is_reported_without_panic() {
    let dir = temp_dir("missing");
    let file = dir.join("nope.toml");
    let out = slap(&["check".as_ref(), file.as_os_str()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("error: ") && stderr.contains("nope.toml"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn check_accepts_the_shipped_scenarios() {
    for file in ["scenarios/convex.toml", "scenarios/youbot_convex.toml"] {
        let out = slap(&["check".as_ref(), file.as_ref()]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{file}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains(": ok"), "{stdout}");
    }
}

/// Follows a dotted path (`cost.total`) into a JSON value.
fn at<'a>(v: &'a serde_json::Value, dotted: &str) -> Option<&'a serde_json::Value> {
    dotted.split('.').try_fold(v, |v, k| v.get(k))
}

#[test]
fn plan_writes_plan_json_with_the_documented_keys() {
    let dir = temp_dir("plan");
    let out = slap(&[
        "plan".as_ref(),
        "scenarios/convex.toml".as_ref(),
        "--out".as_ref(),
        dir.as_os_str(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join("plan.json")).unwrap();
    let plan: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in [
        "scenario",
        "seed",
        "status",
        "cost.total",
        "cost.info",
        "cost.effort",
        "cost.obstacle",
        "terminal_residual",
        "max_saturation_violation",
        "plan_time_ms",
        "controls",
        "map_trajectory",
        "chosen",
        "candidates",
        "instance",
        "instance.model",
        "instance.dt",
        "instance.horizon",
        "instance.x_hat",
        "instance.s0",
        "instance.moments",
        "instance.goal",
        "instance.saturation.kind",
        "instance.info_weight",
        "instance.effort_weight",
        "instance.landmarks",
        "instance.info_aggregation.kind",
        "instance.barrier",
        "instance.balls",
        "instance.particles",
        "instance.weights",
    ] {
        assert!(at(&plan, key).is_some(), "plan.json lacks `{key}`");
    }
    for key in ["cost.total", "cost.info", "cost.effort", "cost.obstacle"] {
        assert!(
            at(&plan, key)
                .and_then(|v| v.as_f64())
                .is_some_and(f64::is_finite),
            "`{key}` is not a finite number"
        );
    }
    let residual = plan["terminal_residual"].as_f64().unwrap();
    assert!(residual < 1e-8, "terminal residual {residual}");
    assert!(plan["max_saturation_violation"].as_f64().unwrap() <= 1e-9);
    let k = plan["instance"]["horizon"].as_u64().unwrap() as usize;
    assert_eq!(plan["controls"].as_array().unwrap().len(), k);
    assert_eq!(plan["map_trajectory"].as_array().unwrap().len(), k + 1);
    // The trajectory ends at the goal.
    let last = plan["map_trajectory"][k].as_array().unwrap();
    let goal = plan["instance"]["goal"].as_array().unwrap();
    for (a, b) in last.iter().zip(goal) {
        assert!((a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-6);
    }
    let chosen = plan["chosen"].as_u64().unwrap() as usize;
    let candidate = &plan["candidates"][chosen];
    for key in [
        "label",
        "signature",
        "initial_controls",
        "initial_trajectory",
        "initial_cost.total",
        "controls",
        "trajectory",
        "cost.total",
        "solve.status",
        "solve.outer_iterations",
        "solve.inner_iterations",
        "solve.solve_time_ms",
        "solve.multipliers",
        "solve.terminal_residual",
        "solve.max_saturation_violation",
        "enters_obstacle",
    ] {
        assert!(at(candidate, key).is_some(), "candidate lacks `{key}`");
    }
    assert_eq!(candidate["cost"], plan["cost"]);
    let n = plan["instance"]["particles"].as_array().unwrap().len();
    assert_eq!(n, 500);
    assert_eq!(plan["instance"]["weights"].as_array().unwrap().len(), n);
    assert!(dir.join("plan.svg").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs `slap args…` expecting exit code 2, nothing on stdout and one `error:` line that
/// contains every needle.
fn assert_refused(args: &[&std::ffi::OsStr], needles: &[&str]) {
    let out = slap(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    for n in needles {
        assert!(stderr.contains(n), "`{n}` not in {stderr}");
    }
    assert!(out.stdout.is_empty(), "{args:?}");
}

#[test]
fn existing_outputs_are_not_overwritten_without_force() {
    let dir = temp_dir("force");
    let os = |p: &Path| p.as_os_str().to_owned();
    // An existing directory holding only other files is fine.
    let plan_dir = dir.join("plan");
    std::fs::create_dir_all(&plan_dir).unwrap();
    std::fs::write(plan_dir.join("notes.txt"), "mine").unwrap();
    let plan = |extra: &[&str]| {
        let mut a = vec![os("plan".as_ref()), os(CONVEX_PATH.as_ref())];
        a.extend([os("--out".as_ref()), os(&plan_dir)]);
        a.extend(extra.iter().map(|e| os(e.as_ref())));
        a
    };
    let first = slap(&refs(&plan(&[])));
    assert_eq!(first.status.code(), Some(0));
    // A second plan into it is refused, and plan.json is left as it was.
    let before = std::fs::read(plan_dir.join("plan.json")).unwrap();
    std::fs::write(plan_dir.join("plan.json"), "earlier").unwrap();
    let name = plan_dir.display().to_string();
    assert_refused(&refs(&plan(&[])), &[&name, "`plan.json`", "--force"]);
    assert_eq!(
        std::fs::read_to_string(plan_dir.join("plan.json")).unwrap(),
        "earlier"
    );
    // With --force it is replaced (by the same plan as the first: same seed).
    assert_eq!(slap(&refs(&plan(&["--force"]))).status.code(), Some(0));
    let controls =
        |b: &[u8]| serde_json::from_slice::<serde_json::Value>(b).unwrap()["controls"].clone();
    let after = std::fs::read(plan_dir.join("plan.json")).unwrap();
    assert!(
        controls(&after) == controls(&before),
        "the forced plan differs"
    );
    assert_eq!(
        std::fs::read_to_string(plan_dir.join("notes.txt")).unwrap(),
        "mine"
    );

    // Every other command refuses a directory holding any file it would write, before any
    // work: a marker file stands for the earlier output.
    let cases: [(&str, &[&str], &str); 5] = [
        ("run", &["run", CONVEX_PATH], "uncertainty.png"),
        ("runhtml", &["run", CONVEX_PATH, "--html"], "run.html"),
        ("mc", &["mc", CONVEX_PATH, "--runs", "2"], "summary.json"),
        (
            "compare",
            &["compare", CONVEX_PATH, "--runs", "2"],
            "gaussian/runs.jsonl",
        ),
        ("merge", &["mc-merge", "scenarios"], "mc.png"),
    ];
    for (tag, args, marker) in cases {
        let d = dir.join(tag);
        let file = d.join(marker);
        std::fs::create_dir_all(file.parent().unwrap()).unwrap();
        std::fs::write(&file, "earlier").unwrap();
        let mut a: Vec<std::ffi::OsString> = args.iter().map(|s| os(s.as_ref())).collect();
        a.extend([os("--out".as_ref()), os(&d)]);
        let hint = if tag == "mc" { "--resume" } else { "--force" };
        assert_refused(&refs(&a), &[&d.display().to_string(), marker, hint]);
        let count = walk(&d);
        assert_eq!(count, 1, "{tag}: nothing else was written");
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "earlier");
    }

    // `demo` a second time is refused naming the directory and --force; with --force it runs.
    let scenarios = dir.join("scenarios");
    std::fs::create_dir_all(&scenarios).unwrap();
    let short = replace_once(CONVEX, "max_steps = 300", "max_steps = 3");
    std::fs::write(scenarios.join("short.toml"), short).unwrap();
    let demo_out = dir.join("demo");
    let demo = |extra: &[&str]| {
        let mut a = vec![
            os("demo".as_ref()),
            os("--scenarios".as_ref()),
            os(&scenarios),
        ];
        a.extend([os("--out".as_ref()), os(&demo_out)]);
        a.extend(extra.iter().map(|e| os(e.as_ref())));
        a
    };
    let o = slap(&refs(&demo(&[])));
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let run_json = demo_out.join("short").join("run.json");
    let first_run = std::fs::read(&run_json).unwrap();
    let short_dir = demo_out.join("short").display().to_string();
    assert_refused(&refs(&demo(&[])), &[&short_dir, "`run.json`", "--force"]);
    let o = slap(&refs(&demo(&["--force"])));
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Same seed, same run (the record carries no wall-clock field outside the plan times).
    let strip = |b: &[u8]| {
        let mut v: serde_json::Value = serde_json::from_slice(b).unwrap();
        for s in v["steps"].as_array_mut().unwrap() {
            if s["plan"].is_object() {
                s["plan"]["plan_time_ms"] = serde_json::Value::Null;
            }
        }
        v["summary"]["plan_time_ms"] = serde_json::Value::Null;
        v
    };
    assert_eq!(strip(&std::fs::read(&run_json).unwrap()), strip(&first_run));
    std::fs::remove_dir_all(&dir).unwrap();
}

const CONVEX_PATH: &str = "scenarios/convex.toml";

fn refs(a: &[std::ffi::OsString]) -> Vec<&std::ffi::OsStr> {
    a.iter().map(|s| s.as_os_str()).collect()
}

/// Number of files under `dir`, recursively.
fn walk(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p)
            } else {
                1
            }
        })
        .sum()
}
