//! The agent/environment boundary (issue 12): a loop written by hand around the
//! [`Controller`] — the way a user drives it from their own simulator or robot — gives the
//! same trajectory, bit for bit, as `slap run`; and the controller module imports nothing
//! of the simulated world, the records or the outputs.

use rayon::prelude::*;
use slap::controller::{Agent, Controller, Status};
use slap::scenario::Scenario;
use slap::sim::Environment;
use std::path::Path;

/// The closed loop written out by hand: returns the true states and controls.
fn by_hand(sc: &Scenario, seed: u64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut ctl = Controller::new(sc, seed).unwrap();
    let mut env = Environment::new(sc, seed).unwrap();
    let (mut states, mut controls) = (vec![], vec![]);
    for t in 0.. {
        let now = t as f64 * sc.dt;
        let mut events = Vec::new();
        states.push(env.state().to_vec());
        if sc.world.is_dynamic() {
            let detections = env.detect_obstacles(t, now, &mut events);
            ctl.observe_obstacles(now, &detections).unwrap();
        }
        let stop = matches!(
            ctl.status(now),
            Status::Reached { .. } | Status::Uncertain { .. } | Status::Unreachable { .. }
        );
        if stop || t >= sc.max_steps {
            break;
        }
        if let Some(e) = env.planner_failure(t) {
            ctl.inject_planner_failure(e);
        }
        let decision = match ctl.act(now) {
            Ok(d) => d,
            Err(_) => break,
        };
        let u = decision.control;
        if env.apply(t, &u).is_err() {
            break;
        }
        env.kidnap(t, &mut events);
        let readings = env.sense(t, &mut events).unwrap();
        if env.force_depletion(t, &mut events) {
            ctl.inject_depletion();
        }
        ctl.observe(&u, &readings).unwrap();
        controls.push(u);
    }
    (states, controls)
}

#[test]
fn a_hand_written_loop_around_the_controller_is_slap_run_bit_for_bit() {
    let mut files: Vec<_> = std::fs::read_dir("scenarios")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let cases: Vec<(&Path, u64)> = files
        .iter()
        .flat_map(|p| (1..=3).map(move |seed| (p.as_path(), seed)))
        .collect();
    // Every (scenario, seed) on its own: the runs are independent, so they share the cores.
    cases.par_iter().for_each(|&(path, seed)| {
        let sc = slap::scenario::load(path).unwrap();
        let run = slap::sim::run(&sc, seed).unwrap();
        let (states, controls) = by_hand(&sc, seed);
        let run_states: Vec<Vec<f64>> = run.steps.iter().map(|s| s.true_state.clone()).collect();
        let run_controls: Vec<Vec<f64>> =
            run.steps.iter().filter_map(|s| s.control.clone()).collect();
        // `==` on f64 vectors: bit for bit (no NaN can be recorded).
        assert_eq!(states, run_states, "{} seed {seed}", path.display());
        assert_eq!(controls, run_controls, "{} seed {seed}", path.display());
    });
    assert!(cases.len() >= 27, "{} runs compared", cases.len());
}

/// Modules of `src/` a file imports through `use crate::…` (also `crate::x::…` paths in
/// code), by their first path segment.
fn crate_imports(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in text.match_indices("crate::") {
        let rest = &text[i + "crate::".len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if !name.is_empty() {
            out.push(name);
        }
    }
    out
}

#[test]
fn the_controller_imports_no_truth_records_or_outputs() {
    let dir = Path::new("src/controller");
    let mut files = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        // Doc comments may name the simulation (links); code may not import it.
        let code: String = text
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        for m in crate_imports(&code) {
            assert!(
                !["sim", "output", "eval", "app", "bench"].contains(&m.as_str()),
                "{} imports crate::{m}: the controller must not see the simulated world, \
                 the records or the outputs",
                path.display()
            );
        }
        files += 1;
    }
    assert!(files >= 5);
    // The rule can fail: the same check on the simulation finds its import of the controller.
    let sim = std::fs::read_to_string("src/sim/simulate.rs").unwrap();
    assert!(crate_imports(&sim).contains(&"controller".to_string()));
}

/// The controller keeps `x̂` between updates (the loop asks for it several times a step): at
/// every step of a youBot run (the MAP estimator on 3-D particles) its estimate is the one
/// computed afresh from its belief, and it changes with the updates.
#[test]
fn the_kept_estimate_is_the_belief_s_own_after_every_update() {
    let sc = slap::scenario::load(Path::new("scenarios/youbot.toml")).unwrap();
    let mut ctl = Controller::new(&sc, 3).unwrap();
    let mut env = Environment::new(&sc, 3).unwrap();
    let fresh = |ctl: &Controller| {
        ctl.belief_state()
            .estimate(sc.robot.model.as_ref(), sc.belief.estimator)
    };
    let mut seen = Vec::new();
    for t in 0..8 {
        let now = t as f64 * sc.dt;
        assert_eq!(ctl.estimate(), fresh(&ctl), "step {t}, before the plan");
        let u = ctl.act(now).unwrap().control;
        env.apply(t, &u).unwrap();
        let readings = env.sense(t, &mut Vec::new()).unwrap();
        ctl.observe(&u, &readings).unwrap();
        let x = ctl.estimate();
        assert_eq!(x, fresh(&ctl), "step {t}, after the update");
        seen.push(x);
    }
    seen.dedup();
    assert!(
        seen.len() > 4,
        "the estimate should follow the robot: {seen:?}"
    );
}
