//! Obstacles end to end: bad obstacle input, two homotopy classes around one obstacle, and a
//! walled-in goal that gives a clear "no collision-free plan" outcome, never a plan through
//! an obstacle.

use slap::planner::PlanStatus;
use slap::scenario::{self, Scenario};
use slap::Error;
use std::path::Path;

fn scenario_text(goal: [f64; 2], obstacles: &str, horizon: usize) -> String {
    format!(
        r#"
name = "obstacle_test"
seed = 3
dt = 0.2
max_steps = 8
[robot]
model = "holonomic2d"
start = [0.0, 0.0]
process_noise = 0.01
u_max = 1.0
radius = 0.05
[belief]
particles = 100
[[belief.initial]]
weight = 1.0
mean = [0.0, 0.0]
std = [0.05, 0.05]
[goal]
state = [{}, {}]
radius = 0.15
probability = 0.9
[sensor]
range = {{ sigma0 = 0.01, kappa = 0.01 }}
bearing = {{ sigma0 = 0.01, kappa = 0.01 }}
[[landmarks]]
position = [1.0, -1.0]
{obstacles}
[planner]
horizon = {horizon}
info_weight = 0.0
effort_weight = [1.0, 1.0]
homotopy_classes = 2
"#,
        goal[0], goal[1]
    )
}

fn load(text: &str) -> Result<Scenario, Error> {
    scenario::from_toml(text, Path::new("obstacle_test.toml"))
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> String {
    format!("[[obstacles]]\npolygon = [[{x0}, {y0}], [{x1}, {y0}], [{x1}, {y1}], [{x0}, {y1}]]\n")
}

fn key_of(e: Error) -> String {
    match e {
        Error::Scenario { key, .. } => key,
        other => panic!("expected a scenario error, got {other}"),
    }
}

#[test]
fn self_intersecting_polygon_is_an_error_naming_the_obstacle() {
    let bow_tie = "[[obstacles]]\nname = \"bow\"\npolygon = [[1.0, 1.0], [2.0, 2.0], [2.0, 1.0], [1.0, 2.0]]\n";
    let e = load(&scenario_text([3.0, 3.0], bow_tie, 30)).unwrap_err();
    let msg = e.to_string();
    assert_eq!(key_of(e), "obstacles[0].polygon");
    assert!(msg.contains("bow") && msg.contains("intersect"), "{msg}");
}

#[test]
fn degenerate_polygon_is_an_error() {
    let line = "[[obstacles]]\npolygon = [[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]\n";
    assert_eq!(
        key_of(load(&scenario_text([3.0, 0.0], line, 30)).unwrap_err()),
        "obstacles[0].polygon"
    );
}

#[test]
fn obstacle_covering_the_start_is_an_error() {
    let e = load(&scenario_text([3.0, 3.0], &rect(-0.5, -0.5, 0.5, 0.5), 30)).unwrap_err();
    assert_eq!(key_of(e), "robot.start");
}

#[test]
fn goal_inside_an_obstacle_ellipse_is_an_error() {
    let e = load(&scenario_text([2.0, 2.0], &rect(1.8, 1.8, 2.3, 2.3), 30)).unwrap_err();
    let msg = e.to_string();
    assert_eq!(key_of(e), "goal.state");
    assert!(msg.contains("obstacle_0"), "{msg}");
}

#[test]
fn one_obstacle_gives_two_classes_on_opposite_sides() {
    let sc = load(&scenario_text([3.0, 0.0], &rect(1.2, -0.3, 1.8, 0.3), 30)).unwrap();
    let (plan, ..) = slap::controller::first_plan(&sc, 1).unwrap();
    assert_eq!(plan.candidates.len(), 2, "two homotopy classes");
    let side = |c: &slap::planner::Candidate| {
        // Signed lateral position where the path passes the obstacle (x = 1.5).
        let t = c
            .trajectory
            .iter()
            .min_by(|a, b| (a[0] - 1.5).abs().total_cmp(&(b[0] - 1.5).abs()))
            .unwrap();
        t[1]
    };
    let (a, b) = (side(&plan.candidates[0]), side(&plan.candidates[1]));
    assert!(
        a * b < 0.0 && a.abs() > 0.3 && b.abs() > 0.3,
        "sides {a} and {b}"
    );
    for c in &plan.candidates {
        assert!(!c.enters_obstacle, "{} enters an obstacle", c.label);
        assert!(c.solve.terminal_residual < 1e-8);
    }
    assert_eq!(plan.status, PlanStatus::Converged);
}

#[test]
fn walled_in_goal_is_a_clear_outcome_not_a_plan_through_a_wall() {
    // Four boxes enclose the goal at (3, 0).
    let ring = [
        rect(2.2, -0.9, 3.8, -0.6),
        rect(2.2, 0.6, 3.8, 0.9),
        rect(2.2, -0.6, 2.5, 0.6),
        rect(3.5, -0.6, 3.8, 0.6),
    ]
    .concat();
    let sc = load(&scenario_text([3.0, 0.0], &ring, 30)).unwrap();
    let (plan, ..) = slap::controller::first_plan(&sc, 1).unwrap();
    assert_eq!(plan.status, PlanStatus::NoCollisionFreePlan);
    // In the loop the robot stops rather than drive through: no collision, no success.
    let run = slap::sim::run(&sc, 1).unwrap();
    assert!(!run.summary.success);
    assert_eq!(run.summary.collisions, 0);
    assert!(run.steps.iter().any(|s| s
        .events
        .iter()
        .any(|e| e.contains("no collision-free plan"))));
}
