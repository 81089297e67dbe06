//! Faults injected into the closed loop (`[faults]`, src/sim/faults.rs): each one is
//! recorded on its steps, counted in the summary, and the loop goes on (or stops with a
//! reason). Runs of the point robot on the convex scenario: ~0.1 s each in release.

use slap::scenario::{from_toml, Scenario};
use slap::sim::{run, RunRecord, StopReason};
use std::path::Path;

const CONVEX: &str = include_str!("../../scenarios/convex.toml");
const DYNAMIC: &str = include_str!("../../scenarios/dynamic.toml");

fn scenario(base: &str, belief_extra: &str, faults: &str) -> Scenario {
    let text = base.replacen("[belief]\n", &format!("[belief]\n{belief_extra}\n"), 1);
    from_toml(
        &format!("{text}\n[faults]\n{faults}"),
        Path::new("faults.toml"),
    )
    .unwrap()
}

fn with_event(r: &RunRecord, what: &str) -> Vec<usize> {
    r.steps
        .iter()
        .filter(|s| s.events.iter().any(|e| e.contains(what)))
        .map(|s| s.step)
        .collect()
}

fn error(r: &RunRecord, t: usize) -> f64 {
    let s = &r.steps[t];
    (s.true_state[0] - s.estimate[0]).hypot(s.true_state[1] - s.estimate[1])
}

#[test]
fn dropout_of_every_landmark_withholds_every_reading() {
    // dt = 0.1: steps 5..15.
    let sc = scenario(CONVEX, "", "[[faults.dropout]]\nstart = 0.5\nend = 1.5\n");
    let r = run(&sc, 3).unwrap();
    assert_eq!(
        with_event(&r, "sensor dropout"),
        (5..15).collect::<Vec<_>>()
    );
    assert_eq!(r.summary.faults.dropout_steps, 10);
    // No reading reweights: the weights only change by resampling, which makes them
    // uniform (ESS = N), so the ESS either stays or jumps to N.
    let n = sc.belief.particles as f64;
    for t in 6..15 {
        let (a, b) = (
            r.steps[t - 1].filter.unwrap().ess,
            r.steps[t].filter.unwrap().ess,
        );
        assert!(
            (b - a).abs() < 1e-9 * n || (b - n).abs() < 1e-9 * n,
            "step {t}: {a} → {b}"
        );
    }
    // And the clean run's ESS does move in that window (the test can fail).
    let clean = run(&scenario(CONVEX, "", ""), 3).unwrap();
    assert!((6..15).any(|t| {
        let (a, b) = (
            clean.steps[t - 1].filter.unwrap().ess,
            clean.steps[t].filter.unwrap().ess,
        );
        (b - a).abs() > 1.0 && (b - n).abs() > 1.0
    }));
    assert!(r.steps.len() > 15, "the loop went on after the dropout");
    // One landmark only: the other's readings still arrive.
    let one = run(
        &scenario(
            CONVEX,
            "",
            "[[faults.dropout]]\nstart = 0.5\nend = 1.5\nlandmarks = [1]\n",
        ),
        3,
    )
    .unwrap();
    assert!(one.steps[7]
        .events
        .iter()
        .any(|e| e.contains("landmarks [1]")));
}

#[test]
fn outliers_are_counted_and_the_robust_filter_does_not_collapse() {
    let f = "[faults.outliers]\nprobability = 0.3\nmax_range = 5.0\n";
    let robust = run(&scenario(CONVEX, "outlier_probability = 0.3", f), 2).unwrap();
    let plain = run(&scenario(CONVEX, "", f), 2).unwrap();
    let counted: usize = robust
        .steps
        .iter()
        .flat_map(|s| &s.events)
        .filter_map(|e| e.strip_prefix("fault: "))
        .filter_map(|e| e.split(' ').next()?.parse::<usize>().ok())
        .sum();
    assert_eq!(counted, robust.summary.faults.outlier_readings);
    assert!(robust.summary.faults.outlier_readings > 20);
    let mean_err =
        |r: &RunRecord| (0..r.steps.len()).map(|t| error(r, t)).sum::<f64>() / r.steps.len() as f64;
    let (e_robust, e_plain) = (mean_err(&robust), mean_err(&plain));
    println!(
        "mean estimation error with 30% outliers: robust {e_robust:.3} m, Gaussian {e_plain:.3} m"
    );
    assert!(
        e_robust < e_plain,
        "robust {e_robust} vs Gaussian {e_plain}"
    );
    assert!(e_robust < 0.2);
    // Same seed, same faults: bit-identical runs.
    let again = run(&scenario(CONVEX, "outlier_probability = 0.3", f), 2).unwrap();
    let path = |r: &RunRecord| -> Vec<(Vec<f64>, Vec<f64>)> {
        r.steps
            .iter()
            .map(|s| (s.true_state.clone(), s.estimate.clone()))
            .collect()
    };
    assert!(path(&robust) == path(&again) && robust.summary.faults == again.summary.faults);
}

#[test]
fn kidnapped_robot_is_recorded_and_the_filter_recovers() {
    let f = "[[faults.kidnap]]\nat = 1.0\noffset = [0.8, 0.6]\n";
    let r = run(&scenario(CONVEX, "roughening = 0.2", f), 1).unwrap();
    assert_eq!(with_event(&r, "kidnapped"), vec![10]);
    assert_eq!(r.summary.faults.kidnaps, 1);
    // The true state jumped by the offset (plus at most one step of motion and noise).
    let d = [
        r.steps[11].true_state[0] - r.steps[10].true_state[0],
        r.steps[11].true_state[1] - r.steps[10].true_state[1],
    ];
    assert!((d[0] - 0.8).hypot(d[1] - 0.6) < 0.15, "{d:?}");
    // Light-dark noise is ~0.2 m here: the jump is a few σ, not a depletion, and the filter
    // pulls the estimate back gradually.
    let (e11, e39) = (error(&r, 11), error(&r, 39));
    println!("kidnap (convex): error {e11:.3} m after the jump, {e39:.3} m 28 steps later");
    assert!(e11 > 0.8 && e39 < 0.75 * e11);
}

/// A kidnap the sensor is too sharp to absorb (κ = 0.0005: σ ≈ 2 cm at 1 m): the cloud
/// collapses onto the wrong place. Roughening alone does not bring it back; injecting 10 % of
/// the particles when no particle explains a reading does (`belief.injection_fraction`).
#[test]
fn kidnap_with_a_sharp_sensor_is_recovered_by_particle_injection() {
    let sharp = CONVEX.replace("kappa = 0.05 }", "kappa = 0.0005 }");
    let f = "[[faults.kidnap]]\nat = 1.0\noffset = [0.8, 0.6]\n";
    for seed in 1..=3 {
        let plain = run(&scenario(&sharp, "roughening = 0.2", f), seed).unwrap();
        let with = run(
            &scenario(&sharp, "roughening = 0.2\ninjection_fraction = 0.1", f),
            seed,
        )
        .unwrap();
        let injected = with_event(&with, "particles injected");
        println!(
            "sharp kidnap seed {seed}: estimation error {:.3} m without injection, {:.3} m with \
             ({} injection steps, first {:?})",
            plain.summary.estimation_error,
            with.summary.estimation_error,
            injected.len(),
            injected.first()
        );
        assert_eq!(plain.summary.injections, 0);
        assert!(!plain.summary.success && plain.summary.estimation_error > 0.2);
        // Injection starts at the first reading after the jump and ends once a particle
        // explains the readings again.
        assert_eq!(injected.first(), Some(&10), "seed {seed}");
        assert_eq!(with.summary.injections, injected.len());
        assert!(injected.len() <= 15, "seed {seed}: {injected:?}");
        let n = 500;
        for t in &injected {
            assert_eq!(with.steps[*t].filter.unwrap().injected, n / 10);
        }
        assert!(
            with.summary.success && with.summary.estimation_error < 0.1,
            "seed {seed}"
        );
    }
    // The clean run with injection on: a consistent filter (almost) never injects.
    let clean = run(&scenario(&sharp, "injection_fraction = 0.1", ""), 1).unwrap();
    println!(
        "sharp, no kidnap: {} injection steps",
        clean.summary.injections
    );
    assert!(clean.summary.injections <= 1 && clean.summary.success);
}

#[test]
fn forced_depletion_is_recorded_and_roughened() {
    let f = "[[faults.depletion]]\nat = 0.5\n";
    let r = run(&scenario(CONVEX, "roughening = 0.5", f), 1).unwrap();
    let kept = run(&scenario(CONVEX, "", f), 1).unwrap();
    assert_eq!(with_event(&r, "forced depletion"), vec![5]);
    assert_eq!(r.summary.faults.forced_depletions, 1);
    assert!(r.steps[5].filter.unwrap().depleted);
    assert!(r.summary.depletions >= 1);
    assert!(with_event(&r, "particles roughened").contains(&5));
    assert!(with_event(&kept, "particles kept").contains(&5));
    // Roughening spreads the cloud: more variance after the depleted update than without.
    assert!(r.steps[6].position_variance > kept.steps[6].position_variance * 1.03);
    assert!(r.steps.len() > 6);
}

#[test]
fn planner_failure_takes_the_safe_fallback_then_stops() {
    let r = run(
        &scenario(
            CONVEX,
            "",
            "[[faults.planner_failure]]\nstart = 0.3\nend = 0.6\n",
        ),
        1,
    )
    .unwrap();
    let failed = with_event(&r, "injected fault");
    assert_eq!(failed, vec![3, 4, 5]);
    assert_eq!(r.summary.faults.planner_failures, 3);
    for &t in &failed {
        let s = &r.steps[t];
        assert!(s.plan.is_none());
        assert_eq!(s.control.as_deref(), Some(&[0.0, 0.0][..]));
        assert!(s
            .events
            .iter()
            .any(|e| e.contains("safe fallback, zero control")));
    }
    assert!(
        r.steps[6].plan.is_some(),
        "planning resumes after the window"
    );
    // Longer than the fallback allows (5 in a row): the run stops with the reason.
    let r = run(
        &scenario(
            CONVEX,
            "",
            "[[faults.planner_failure]]\nstart = 0.3\nend = 2.0\n",
        ),
        1,
    )
    .unwrap();
    assert_eq!(r.summary.faults.planner_failures, 6);
    match &r.summary.stop_reason {
        StopReason::PlannerError { message } => {
            assert!(message.contains("injected fault"), "{message}")
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(r.summary.steps, 8);
}

#[test]
fn lost_track_coasts_and_is_counted() {
    // dt = 0.2: steps 5..11.
    let f = "[[faults.track_loss]]\nobstacle = \"object1\"\nstart = 1.0\nend = 2.2\n";
    let r = run(&scenario(DYNAMIC, "", f), 1).unwrap();
    let clean = run(&scenario(DYNAMIC, "", ""), 1).unwrap();
    assert_eq!(with_event(&r, "track loss"), (5..11).collect::<Vec<_>>());
    assert_eq!(r.summary.faults.track_loss_steps, 6);
    // While lost, object1's estimate moves on the constant-velocity prediction (it is
    // still there) and differs from the measured one; the other tracks are untouched.
    for t in 5..11 {
        let lost = r.steps[t].tracked_centres[0].unwrap();
        let seen = clean.steps[t].tracked_centres[0].unwrap();
        assert!(lost != seen, "step {t}");
        assert!(
            (lost[0] - seen[0]).hypot(lost[1] - seen[1]) < 0.3,
            "step {t}: {lost:?} vs {seen:?}"
        );
    }
    assert_eq!(r.steps[4].tracked_centres, clean.steps[4].tracked_centres);
}

#[test]
fn fault_sections_are_validated_with_file_and_key() {
    let cases: &[(&str, &str, &str, &str)] = &[
        (
            CONVEX,
            "[[faults.dropout]]\nstart = 1.0\nend = 0.5\n",
            "faults.dropout[0].end",
            "must exceed start",
        ),
        (
            CONVEX,
            "[[faults.dropout]]\nstart = -1.0\nend = 0.5\n",
            "faults.dropout[0].start",
            "finite time ≥ 0",
        ),
        (
            CONVEX,
            "[[faults.dropout]]\nstart = 0.0\nend = 0.5\nlandmarks = [2]\n",
            "faults.dropout[0].landmarks[0]",
            "landmark 2 does not exist",
        ),
        (
            CONVEX,
            "[[faults.dropout]]\nstart = 0.0\nend = 0.5\nlandmarks = []\n",
            "faults.dropout[0].landmarks",
            "at least one",
        ),
        (
            CONVEX,
            "[faults.outliers]\nprobability = 0.0\n",
            "faults.outliers.probability",
            "(0, 1]",
        ),
        (
            CONVEX,
            "[faults.outliers]\nprobability = 0.1\nmax_range = nan\n",
            "faults.outliers.max_range",
            "positive finite",
        ),
        (
            CONVEX,
            "[[faults.kidnap]]\nat = 1.0\noffset = [1.0]\n",
            "faults.kidnap[0].offset",
            "2 entries",
        ),
        (
            CONVEX,
            "[[faults.kidnap]]\nat = 1.0\noffset = [inf, 0.0]\n",
            "faults.kidnap[0].offset[0]",
            "finite",
        ),
        (
            CONVEX,
            "[[faults.depletion]]\nat = nan\n",
            "faults.depletion[0].at",
            "finite time",
        ),
        (
            CONVEX,
            "[[faults.track_loss]]\nobstacle = \"x\"\nstart = 0.0\nend = 1.0\n",
            "faults.track_loss[0].obstacle",
            "no obstacle is named `x` (the obstacles are: none)",
        ),
        (
            DYNAMIC,
            "[[faults.track_loss]]\nobstacle = \"objectX\"\nstart = 0.0\nend = 1.0\n",
            "faults.track_loss[0].obstacle",
            "object1, object2",
        ),
        (
            CONVEX,
            "[[faults.planner_failure]]\nstart = 0.5\nend = 0.5\n",
            "faults.planner_failure[0].end",
            "must exceed",
        ),
        (
            CONVEX,
            "[[faults.planner_failure]]\nstart = 0.5\n",
            "faults.planner_failure[0].end",
            "missing field",
        ),
        (
            CONVEX,
            "[faults.crash]\nat = 1.0\n",
            "faults.crash",
            "unknown field",
        ),
        (
            CONVEX,
            "[[faults.outliers]]\nprobability = 0.1\n",
            "faults.outliers",
            "expected a table",
        ),
    ];
    for (base, faults, key, message) in cases {
        let text = format!("{base}\n[faults]\n{faults}");
        match from_toml(&text, Path::new("f.toml")) {
            Err(slap::Error::Scenario {
                file,
                key: k,
                message: m,
            }) => {
                assert_eq!(file, Path::new("f.toml"));
                assert_eq!(&k, key, "{faults}: {m}");
                assert!(m.contains(message), "{faults}: {m}");
            }
            other => panic!("{faults}: {other:?}"),
        }
    }
    for (extra, key) in [
        ("outlier_probability = 1.0", "belief.outlier_probability"),
        ("roughening = -1.0", "belief.roughening"),
        ("injection_fraction = 1.0", "belief.injection_fraction"),
        ("injection_fraction = nan", "belief.injection_fraction"),
        (
            "injection_region = [[0.0, 0.0], [0.0, 1.0]]",
            "belief.injection_region",
        ),
        (
            "injection_region = [[0.0, 0.0], [inf, 1.0]]",
            "belief.injection_region[1][0]",
        ),
        (
            "injection_region = [[-2e4, 0.0], [1.0, 1.0]]",
            "belief.injection_region[0][0]",
        ),
    ] {
        let text = CONVEX.replacen("[belief]\n", &format!("[belief]\n{extra}\n"), 1);
        match from_toml(&text, Path::new("f.toml")) {
            Err(slap::Error::Scenario { key: k, .. }) => assert_eq!(k, key),
            other => panic!("{extra}: {other:?}"),
        }
    }
}

#[test]
fn shipped_fault_scenarios_exercise_every_fault() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let s = slap::scenario::load(&dir.join("faults_sensing.toml")).unwrap();
    let summary = run(&s, s.seed).unwrap().summary;
    let f = &summary.faults;
    assert!(f.dropout_steps > 0 && f.outlier_readings > 0 && f.kidnaps == 1);
    assert!(f.forced_depletions == 1 && f.planner_failures == 3);
    // The kidnap is absorbed by injection, and the run ends in the goal region.
    println!(
        "faults_sensing: {} steps, {} injection steps, estimation error {:.3} m, success {}",
        summary.steps, summary.injections, summary.estimation_error, summary.success
    );
    assert!(summary.injections > 0 && summary.success);
    let s = slap::scenario::load(&dir.join("faults_tracking.toml")).unwrap();
    assert!(run(&s, s.seed).unwrap().summary.faults.track_loss_steps > 0);
}
