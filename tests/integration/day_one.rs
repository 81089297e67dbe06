//! What a new user meets on the first day (issue 11), one test per observation: the tests
//! need nothing outside the repository, a scenario name cannot write outside `out/`, output
//! targets are checked before any work, an unsolvable scenario is refused and one that
//! becomes stuck stops with a named outcome, suspicious values warn, the summary separates
//! the truth from the belief, and the library's plumbing (`?` on I/O, the re-exports) works.

use crate::common;

use common::{files_under, repo, slap, slap_in, temp_dir};
use slap::scenario::spec::{ComponentSpec, LandmarkSpec, ObstacleSpec};
use slap::scenario::ScenarioSpec;
use std::path::Path;
use std::time::Instant;

fn write(dir: &Path, name: &str, spec: &ScenarioSpec) -> String {
    let path = dir.join(name);
    std::fs::write(&path, spec.to_toml().unwrap()).unwrap();
    path.to_string_lossy().into_owned()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The founding checkout's folder beside the repository, spelt so that this file does not
/// contain the path it looks for.
const SHARED: &str = concat!("..", "/shared");

/// Observation 1: no test, benchmark or example reads outside the repository (the shared
/// vectors are in `tests/data/`), and the README links nothing outside it.
#[test]
fn nothing_reads_outside_the_repository() {
    let mut offenders = Vec::new();
    for dir in ["tests", "benches", "examples", "src", "scripts"] {
        for rel in files_under(&repo(dir)) {
            let path = repo(dir).join(&rel);
            let Ok(text) = std::fs::read_to_string(&path) else {
                continue;
            };
            if path.ends_with("day_one.rs") {
                continue;
            }
            for needle in [SHARED, concat!("/work", "/shared"), "\"/..\""] {
                if text.contains(needle) {
                    offenders.push(format!("{} contains {needle}", path.display()));
                }
            }
        }
    }
    let readme = std::fs::read_to_string(repo("README.md")).unwrap();
    if readme.contains(SHARED) {
        offenders.push(format!("README.md links {SHARED}"));
    }
    assert!(offenders.is_empty(), "{offenders:#?}");
    // The copied vectors are there, with their provenance.
    let note = std::fs::read_to_string(repo("tests/data/vectors/README.md")).unwrap();
    assert!(note.contains("Provenance"));
    // And CI runs the README's test command in a clone with nothing beside it.
    let command = readme
        .split_once("Run all tests")
        .and_then(|(_, rest)| rest.lines().find(|l| l.starts_with("    ")))
        .map(str::trim)
        .expect("README.md states the test command, indented, after \"Run all tests\"");
    let ci = std::fs::read_to_string(repo(".ci/run")).unwrap();
    assert!(ci.contains("git clone"));
    assert!(
        ci.lines().any(|l| l.trim() == command),
        ".ci/run does not run the README's test command `{command}` on a line of its own"
    );
}

/// Observation 2: a scenario name is a label, not a path.
#[test]
fn a_hostile_name_is_refused_and_nothing_is_written() {
    let cwd = temp_dir("hostile");
    for name in ["../escaped", "/tmp/abs", "a/b", "..", ".hidden", "c:\\x"] {
        let spec = ScenarioSpec::point_robot(name, [0.0, 0.0], [1.0, 0.0]);
        let file = write(&cwd, "s.toml", &spec);
        for cmd in ["check", "run"] {
            let o = slap_in(&cwd, &[cmd, &file]);
            assert_eq!(o.status.code(), Some(2), "{cmd} {name:?}: {}", stderr(&o));
            assert!(stderr(&o).contains("`name`"), "{}", stderr(&o));
        }
    }
    // Only the scenario file itself is there; nothing beside the temp dir either.
    assert_eq!(files_under(&cwd), vec![Path::new("s.toml").to_path_buf()]);
    assert!(!cwd.parent().unwrap().join("escaped").exists());
}

/// Observation 3: an output target that cannot be a directory is refused before any work.
#[test]
fn an_output_path_that_is_a_file_is_refused_at_once() {
    let dir = temp_dir("outfile");
    let file = dir.join("taken");
    std::fs::write(&file, b"keep me").unwrap();
    let nested = file.join("sub");
    for out in [&file, &nested] {
        for cmd in ["run", "plan"] {
            let t0 = Instant::now();
            let o = slap(&[
                cmd,
                "scenarios/comparison.toml",
                "--out",
                &out.to_string_lossy(),
            ]);
            assert_eq!(o.status.code(), Some(2), "{cmd}: {}", stderr(&o));
            assert!(stderr(&o).contains("not a directory"), "{}", stderr(&o));
            // No simulation ran: refused in far less than one closed loop takes.
            assert!(t0.elapsed().as_secs_f64() < 3.0, "{:?}", t0.elapsed());
        }
        let o = slap(&[
            "mc",
            "scenarios/convex.toml",
            "--runs",
            "2",
            "--out",
            &out.to_string_lossy(),
        ]);
        assert_eq!(o.status.code(), Some(2), "mc: {}", stderr(&o));
    }
    assert_eq!(std::fs::read(&file).unwrap(), b"keep me");
    // A directory where run.json goes is refused as well.
    let d = temp_dir("outdir");
    std::fs::create_dir_all(d.join("run.json")).unwrap();
    let o = slap(&[
        "run",
        "scenarios/convex.toml",
        "--out",
        &d.to_string_lossy(),
        "--force",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("is a directory"), "{}", stderr(&o));
}

/// Four thin walls around the goal (touching at the corners), optionally with a door gap
/// on the left that an obstacle closes at `door_at` seconds.
fn room(door_at: Option<f64>) -> ScenarioSpec {
    let mut s = ScenarioSpec::point_robot("room", [0.0, 0.0], [3.0, 0.0]);
    s.landmarks.push(LandmarkSpec {
        position: [3.0, 0.5],
    });
    let wall = |x0: f64, y0: f64, x1: f64, y1: f64, name: &str| ObstacleSpec {
        name: Some(name.into()),
        ..ObstacleSpec::polygon(vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    };
    s.obstacles = vec![
        wall(2.0, 0.95, 4.0, 1.05, "north"),
        wall(2.0, -1.05, 4.0, -0.95, "south"),
        wall(3.95, -1.0, 4.05, 1.0, "east"),
    ];
    match door_at {
        None => s.obstacles.push(wall(1.95, -1.0, 2.05, 1.0, "west")),
        Some(t) => {
            s.obstacles.push(wall(1.95, 0.4, 2.05, 1.0, "west_upper"));
            s.obstacles.push(wall(1.95, -1.0, 2.05, -0.4, "west_lower"));
            let mut door = wall(1.95, -0.45, 2.05, 0.45, "door");
            door.appears_at = Some(t);
            s.obstacles.push(door);
        }
    }
    s.planner.horizon = 60;
    s.max_steps = 400;
    s
}

/// Observation 4: a walled-off goal is refused by `check` (naming the walls); a goal that
/// becomes walled off during the run stops it as `stuck` long before `max_steps`.
#[test]
fn an_unsolvable_scenario_is_refused_and_a_stuck_run_stops_named() {
    let dir = temp_dir("room");
    let closed = write(&dir, "closed.toml", &room(None));
    let out = dir.join("o").to_string_lossy().into_owned();
    for args in [vec!["check", &closed], vec!["run", &closed, "--out", &out]] {
        let cmd = args[0];
        let o = slap(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {e}");
        assert!(
            e.contains("`obstacles`") && e.contains("cannot be reached"),
            "{e}"
        );
        for wall in ["north", "south", "east", "west"] {
            assert!(e.contains(&format!("`{wall}`")), "{wall}: {e}");
        }
    }
    // The open room is fine; a door that closes at t = 0.3 s gets the run stuck.
    let sc = room(Some(0.3)).validate().unwrap();
    slap::scenario::check_free_path(&sc).unwrap();
    let run = slap::sim::run(&sc, 1).unwrap();
    let s = &run.summary;
    match &s.stop_reason {
        slap::sim::StopReason::Stuck { steps, reason } => {
            assert_eq!(*steps, sc.planner.max_held_steps);
            assert!(reason.contains("no path in the free space"), "{reason}");
        }
        other => panic!("{other:?}: {s:?}"),
    }
    assert!(s.steps < 100, "{} steps", s.steps);
    assert!(!s.success && s.collisions == 0);
    assert!(
        (sc.planner.max_held_steps..sc.planner.max_held_steps + 5).contains(&s.no_plan_steps),
        "{s:?}"
    );
    assert_eq!(s.held_still_steps, s.no_plan_steps);
    // Held-still steps are not counted as unconverged plans.
    assert!(s.unconverged_plans < s.steps - s.held_still_steps + 1);
}

/// Observation 5: suspicious values are accepted with a warning naming the key and the
/// value; `--deny-warnings` refuses them; `run.json` records them.
#[test]
fn suspicious_values_warn_and_deny_warnings_refuses_them() {
    let dir = temp_dir("warn");
    let base = || {
        let mut s = ScenarioSpec::point_robot("warn", [0.0, 0.0], [1.5, 0.0]);
        s.landmarks.push(LandmarkSpec {
            position: [1.0, 1.0],
        });
        s
    };
    let mut cases: Vec<(&str, ScenarioSpec, &str, &str)> = Vec::new();
    let mut s = base();
    s.dt = 100.0;
    s.planner.horizon = 3;
    cases.push(("dt", s, "dt", "did you mean 0.1 s"));
    let mut s = base();
    s.sensor.bearing = Some(slap::scenario::spec::NoiseSpec {
        sigma0: 5.0,
        kappa: 0.05,
    });
    cases.push(("bearing", s, "sensor.bearing.sigma0", "286°"));
    let mut s = base();
    s.belief.particles = 1;
    cases.push(("particles", s, "belief.particles", "1 particle cannot"));
    let mut s = base();
    s.landmarks.clear();
    s.belief.initial = vec![
        ComponentSpec::gaussian(0.5, vec![0.0, 0.0], vec![0.1, 0.1]),
        ComponentSpec::gaussian(0.5, vec![0.0, 0.6], vec![0.1, 0.1]),
    ];
    cases.push(("modes", s, "belief.initial", "no reading can ever tell"));
    let mut s = base();
    s.obstacles.push(ObstacleSpec::polygon(vec![
        [0.8, 0.8],
        [1.2, 0.8],
        [1.2, 1.2],
        [0.8, 1.2],
    ]));
    cases.push((
        "landmark",
        s,
        "landmarks[0].position",
        "inside obstacle `obstacle_0`",
    ));
    for (tag, spec, key, text) in cases {
        let file = write(&dir, &format!("{tag}.toml"), &spec);
        let o = slap(&["check", &file]);
        assert_eq!(o.status.code(), Some(0), "{tag}: {}", stderr(&o));
        let out = stdout(&o);
        assert!(
            out.contains(&format!("warning: `{key}`")) && out.contains(text),
            "{tag}: {out}"
        );
        let o = slap(&["check", &file, "--deny-warnings"]);
        assert_eq!(o.status.code(), Some(2), "{tag}: {}", stdout(&o));
        assert!(stderr(&o).contains(&format!("`{key}`")), "{}", stderr(&o));
        let sc = spec.validate().unwrap();
        let w = slap::scenario::warnings(&sc);
        assert!(w.iter().any(|w| w.key == key), "{tag}: {w:?}");
    }
    // A clean scenario has none, and run.json carries the list.
    let sc = slap::scenario::load(&repo("scenarios/convex.toml")).unwrap();
    assert!(slap::scenario::warnings(&sc).is_empty());
    let mut s = base();
    s.belief.particles = 10;
    s.max_steps = 3;
    let run = slap::sim::run(&s.validate().unwrap(), 1).unwrap();
    let json = serde_json::to_value(&run).unwrap();
    assert_eq!(json["warnings"][0]["key"], "belief.particles");
}

/// Observation 6: the summary says what happened to the truth and to the belief apart: a
/// confidently wrong prior "arrives" by belief while the true robot is elsewhere.
#[test]
fn the_summary_separates_truth_from_belief() {
    let mut s = ScenarioSpec::point_robot("wrong_prior", [0.0, 0.0], [1.5, 0.0]);
    // The prior says the robot is 0.6 m north of where it is, and is sure of it; no landmark.
    s.belief.initial = vec![ComponentSpec::gaussian(
        1.0,
        vec![0.0, 0.6],
        vec![0.01, 0.01],
    )];
    s.robot.process_noise = slap::scenario::spec::Scalar::One(0.0);
    let dir = temp_dir("wrong");
    let file = write(&dir, "wrong.toml", &s);
    let out_dir = dir.join("out");
    let o = slap(&["run", &file, "--out", &out_dir.to_string_lossy()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("success          no (the true position is outside the goal region)"),
        "{text}"
    );
    assert!(text.contains("believed reached yes"), "{text}");
    assert!(text.contains("reached the goal no"), "{text}");
    let run: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("run.json")).unwrap()).unwrap();
    let sum = &run["summary"];
    assert_eq!(sum["success"], false);
    assert_eq!(sum["believed_reached"], true);
    assert_eq!(sum["reached_goal"], false);
    let d = sum["distance_to_goal"].as_f64().unwrap();
    let e = sum["estimation_error"].as_f64().unwrap();
    assert!((d - 0.6).abs() < 0.1 && (e - 0.6).abs() < 0.1, "{d} {e}");
    // The old names are gone.
    assert!(sum.get("final_error").is_none() && sum.get("final_in_goal").is_none());
}

/// Observation 7: the library's plumbing — `?` on a plain I/O error, the re-exported
/// `nalgebra` and `toml`.
#[test]
fn library_plumbing_works_with_question_marks_and_reexports() {
    fn read() -> slap::Result<Vec<u8>> {
        Ok(std::fs::read("/nonexistent/slap-file")?)
    }
    let e = read().unwrap_err();
    assert!(matches!(e, slap::Error::Io { .. }));
    assert!(!e.to_string().starts_with(':'), "{e}");
    let m: slap::nalgebra::DMatrix<f64> = slap::nalgebra::DMatrix::identity(2, 2);
    assert_eq!(m[(1, 1)], 1.0);
    let t: slap::toml::Table = "a = 1".parse().unwrap();
    assert_eq!(t["a"].as_integer(), Some(1));
}

/// Observation 8: the README lists every shipped scenario, and counts read in English.
#[test]
fn the_readme_lists_every_shipped_scenario_and_counts_are_english() {
    let readme = std::fs::read_to_string(repo("README.md")).unwrap();
    for rel in files_under(&repo("scenarios")) {
        let name = rel.to_string_lossy().into_owned();
        if name.ends_with(".toml") {
            assert!(
                readme.contains(&format!("`{name}`")),
                "README misses {name}"
            );
        }
    }
    let mut s = ScenarioSpec::point_robot("one", [0.0, 0.0], [1.0, 0.0]);
    s.belief.particles = 1;
    let dir = temp_dir("one");
    let file = write(&dir, "one.toml", &s);
    let out = stdout(&slap(&["check", &file]));
    assert!(
        out.contains("1 particle,") && !out.contains("1 particles"),
        "{out}"
    );
}
