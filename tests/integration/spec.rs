//! Scenarios in code: the spec round-trips through TOML (every shipped file and generated
//! specs), the constructors give valid scenarios, and user-registered models and sensors
//! are validated like the shipped ones (including the finite-difference conformance check).

use nalgebra::DMatrix;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use slap::model::{MotionModel, RangeBearing, Saturation, Sensor};
use slap::scenario::spec::{
    BallSpec, BarrierSpec, ComponentSpec, LandmarkSpec, MotionKindSpec, MotionSpec, ObstacleSpec,
    RobotSpec, Scalar, SensorKind, SolverSpec, TrackerSpec,
};
use slap::scenario::{parse, Plugins, ScenarioSpec};
use slap::Error;
use std::path::Path;
use std::sync::Arc;

fn reparse(spec: &ScenarioSpec) -> ScenarioSpec {
    let text = spec.to_toml().expect("writes");
    parse(&text, Path::new("roundtrip.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

#[test]
fn every_shipped_scenario_round_trips_through_toml() {
    let mut n = 0;
    for entry in std::fs::read_dir("scenarios").unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            let spec = parse(&text, &path).unwrap();
            assert_eq!(reparse(&spec), spec, "{}", path.display());
            n += 1;
        }
    }
    assert!(n >= 9, "found {n} scenarios");
}

#[test]
fn constructors_give_valid_scenarios_that_run() {
    let mut spec = ScenarioSpec::point_robot("built", [0.0, 0.0], [1.5, 1.0]);
    spec.landmarks.push(LandmarkSpec {
        position: [1.8, -0.4],
    });
    spec.obstacles.push(ObstacleSpec::polygon(vec![
        [0.6, 0.2],
        [0.9, 0.2],
        [0.9, 0.6],
        [0.6, 0.6],
    ]));
    spec.max_steps = 60;
    let sc = spec.validate().unwrap();
    assert_eq!(sc.landmarks, vec![[1.8, -0.4]]);
    assert_eq!(sc.planner.effort_weight, vec![1.0, 1.0], "V = I by default");
    // 2 × the straight-line time at 1 m/s and dt = 0.1 s.
    assert_eq!(sc.planner.horizon, 37);
    let run = slap::sim::run(&sc, 1).unwrap();
    assert_eq!(run.summary.collisions, 0);
    assert!(run.summary.steps > 5, "{:?}", run.summary);

    let yb = ScenarioSpec::mecanum("youbot", [0.0, 0.0, 0.0], [1.0, 0.5], 10.0);
    let sc = yb.validate().unwrap();
    assert_eq!(sc.robot.model.name(), "mecanum");
    assert_eq!(sc.robot.balls.len(), 2);
    assert_eq!(reparse(&yb), yb);
}

#[test]
fn a_spec_error_from_code_names_the_key() {
    let mut spec = ScenarioSpec::point_robot("bad", [0.0, 0.0], [1.0, 0.0]);
    spec.goal.radius = -1.0;
    match spec.validate() {
        Err(Error::Scenario { key, file, .. }) => {
            assert_eq!(key, "goal.radius");
            assert!(file.to_string_lossy().contains("built in code"));
        }
        other => panic!("{other:?}"),
    }
}

/// The unicycle of `examples/unicycle.rs`, as a model a scenario file names.
#[derive(Debug)]
struct Unicycle {
    limit: f64,
    wrong_jacobian: bool,
}

impl MotionModel for Unicycle {
    fn name(&self) -> &str {
        "unicycle"
    }
    fn state_dim(&self) -> usize {
        3
    }
    fn control_dim(&self) -> usize {
        2
    }
    fn noise_dim(&self) -> usize {
        3
    }
    fn step(&self, x: &[f64], u: &[f64], dt: f64, next: &mut [f64]) {
        let (s, c) = x[2].sin_cos();
        next[0] = x[0] + u[0] * c * dt;
        next[1] = x[1] + u[0] * s * dt;
        next[2] = slap::model::wrap_angle(x[2] + u[1] * dt);
    }
    fn jacobians(&self, x: &[f64], u: &[f64], dt: f64, a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) {
        let (s, c) = x[2].sin_cos();
        a.fill_with_identity();
        if !self.wrong_jacobian {
            a[(0, 2)] = -u[0] * s * dt;
            a[(1, 2)] = u[0] * c * dt;
        }
        b.fill(0.0);
        b[(0, 0)] = c * dt;
        b[(1, 0)] = s * dt;
        b[(2, 1)] = dt;
    }
    fn noise_gain(&self, _x: &[f64], g: &mut DMatrix<f64>) {
        g.fill(0.0);
        for i in 0..3 {
            g[(i, i)] = 0.02;
        }
    }
    fn saturation(&self) -> Saturation {
        Saturation::Box { limit: self.limit }
    }
    fn max_planar_speed(&self) -> Option<f64> {
        Some(self.limit)
    }
    fn heading_index(&self) -> Option<usize> {
        Some(2)
    }
}

fn unicycle_plugins(wrong_jacobian: bool) -> Plugins {
    Plugins::new().with_model("unicycle", move |robot: &RobotSpec| {
        let limit = robot
            .params
            .as_ref()
            .and_then(|p| p.get("limit"))
            .and_then(|v| v.as_float())
            .ok_or("needs `limit` (m/s and rad/s) in [robot.params]")?;
        Ok(Arc::new(Unicycle {
            limit,
            wrong_jacobian,
        }) as Arc<dyn MotionModel>)
    })
}

const UNICYCLE: &str = r#"
name = "unicycle"
dt = 0.1
max_steps = 80
[robot]
model = "unicycle"
start = [0.0, 0.0, 0.0]
process_noise = 0.02
params = { limit = 1.0 }
[belief]
particles = 200
[[belief.initial]]
mean = [0.0, 0.0, 0.0]
std = [0.1, 0.1, 0.05]
[goal]
state = [1.5, 0.8]
radius = 0.2
probability = 0.8
[sensor]
range = { sigma0 = 0.01, kappa = 0.02 }
bearing = { sigma0 = 0.01, kappa = 0.02 }
[[landmarks]]
position = [1.5, -0.5]
[planner]
horizon = 30
info_weight = 1.0
"#;

#[test]
fn a_registered_model_runs_from_a_scenario_file() {
    let path = Path::new("unicycle.toml");
    let spec = parse(UNICYCLE, path).unwrap();
    let sc = slap::scenario::validate_with(&spec, path, &unicycle_plugins(false)).unwrap();
    assert_eq!(sc.robot.model.name(), "unicycle");
    assert_eq!(sc.planner.effort_weight.len(), 2);
    let run = slap::sim::run(&sc, 3).unwrap();
    let last = run.steps.last().unwrap();
    let d = (last.true_state[0] - 1.5).hypot(last.true_state[1] - 0.8);
    assert!(d < 0.4, "ends {d:.3} m from the goal: {:?}", run.summary);
    // Without the registration the name is unknown, with a hint at the registry.
    let e = slap::scenario::validate(&spec, path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`robot.model`") && e.contains("Plugins"), "{e}");
}

#[test]
fn a_registered_model_with_wrong_jacobians_is_refused() {
    let path = Path::new("unicycle.toml");
    let spec = parse(UNICYCLE, path).unwrap();
    let e = slap::scenario::validate_with(&spec, path, &unicycle_plugins(true))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`robot.model`") && e.contains("finite differences"),
        "{e}"
    );
    // A factory error names `robot.params`.
    let mut spec = spec;
    spec.robot.params = None;
    let e = slap::scenario::validate_with(&spec, path, &unicycle_plugins(false))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`robot.params`") && e.contains("needs `limit`"),
        "{e}"
    );
    // A reachability check uses the registered model's own speed bound: 0.05 m/s cannot
    // cover 1.7 m in 30 steps of 0.1 s.
    let mut slow = parse(UNICYCLE, path).unwrap();
    let mut params = slap::toml::Table::new();
    params.insert("limit".into(), 0.05.into());
    slow.robot.params = Some(params);
    let e = slap::scenario::validate_with(&slow, path, &unicycle_plugins(false))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`planner.horizon`") && e.contains("0.0500 m/s"),
        "{e}"
    );
}

/// A range-bearing sensor wrapped as a user's own kind, optionally with a broken Jacobian.
struct Wrapped {
    inner: RangeBearing,
    broken: bool,
}

impl Sensor for Wrapped {
    fn name(&self) -> &str {
        "wrapped"
    }
    fn landmarks(&self) -> Vec<[f64; 2]> {
        self.inner.landmarks()
    }
    fn dim_z(&self) -> usize {
        self.inner.dim_z()
    }
    fn observe(&self, x: &[f64], z: &mut [f64]) {
        self.inner.observe(x, z)
    }
    fn jacobian(&self, x: &[f64], h: &mut DMatrix<f64>) {
        self.inner.jacobian(x, h);
        if self.broken {
            h[(0, 0)] *= 2.0;
        }
    }
    fn noise_std(&self, x: &[f64], std: &mut [f64]) {
        self.inner.noise_std(x, std)
    }
    fn residual(&self, z: &[f64], zhat: &[f64], out: &mut [f64]) {
        self.inner.residual(z, zhat, out)
    }
    fn info_cost(&self, x: &[f64], s: &DMatrix<f64>, grad: Option<&mut [f64]>) -> f64 {
        self.inner.info_cost(x, s, grad)
    }
}

fn wrapped_plugins(broken: bool) -> Plugins {
    Plugins::new().with_sensor("wrapped", move |cx| {
        let sigma = cx
            .spec
            .params
            .as_ref()
            .and_then(|p| p.get("sigma0"))
            .and_then(|v| v.as_float())
            .ok_or("needs `sigma0`")?;
        let noise = slap::model::NoiseGrowth {
            sigma0: sigma,
            kappa: 0.05,
        };
        Ok(Arc::new(Wrapped {
            inner: RangeBearing {
                landmarks: cx.landmarks.to_vec(),
                range: noise,
                bearing: noise,
                max_range: None,
                heading_index: cx.heading_index,
                aggregation: slap::model::InfoAggregation::Sum,
            },
            broken,
        }) as Arc<dyn Sensor>)
    })
}

#[test]
fn a_registered_sensor_runs_and_a_broken_one_is_refused() {
    let text = std::fs::read_to_string("scenarios/convex.toml").unwrap();
    let path = Path::new("scenarios/convex.toml");
    let mut spec = parse(&text, path).unwrap();
    let mut params = slap::toml::Table::new();
    params.insert("sigma0".into(), 0.01.into());
    spec.sensor.kind = SensorKind::Custom("wrapped".into());
    spec.sensor.range = None;
    spec.sensor.bearing = None;
    spec.sensor.params = Some(params);
    spec.max_steps = 5;
    let sc = slap::scenario::validate_with(&spec, path, &wrapped_plugins(false)).unwrap();
    assert_eq!(sc.sensor.name(), "wrapped");
    assert_eq!(sc.landmarks.len(), 2);
    assert_eq!(slap::sim::run(&sc, 1).unwrap().steps.len(), 6);
    let e = slap::scenario::validate_with(&spec, path, &wrapped_plugins(true))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`sensor.kind`") && e.contains("observation Jacobian"),
        "{e}"
    );
    let e = slap::scenario::validate(&spec, path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown sensor \"wrapped\""), "{e}");
}

// ---- generated specs ----------------------------------------------------------------

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -5.0..5.0f64,
        Just(0.0),
        Just(1.0),
        Just(-0.5),
        Just(1e-7),
        Just(123456.789)
    ]
}

fn opt<T: std::fmt::Debug + Clone>(
    s: impl Strategy<Value = T>,
) -> impl Strategy<Value = Option<T>> {
    prop::option::of(s)
}

fn xy() -> impl Strategy<Value = [f64; 2]> {
    (finite(), finite()).prop_map(|(x, y)| [x, y])
}

fn robot() -> impl Strategy<Value = RobotSpec> {
    (
        prop::bool::ANY,
        prop::collection::vec(finite(), 2..4),
        prop_oneof![
            finite().prop_map(Scalar::One),
            prop::collection::vec(finite(), 2..4).prop_map(Scalar::Each)
        ],
        opt(finite()),
        opt(finite()),
        opt(prop::collection::vec(
            (finite(), finite()).prop_map(|(offset, radius)| BallSpec { offset, radius }),
            0..3,
        )),
        opt(xy()),
    )
        .prop_map(|(mecanum, start, noise, a, b, balls, footprint)| {
            let mut r = if mecanum {
                RobotSpec::mecanum(start, a.unwrap_or(5.0))
            } else {
                RobotSpec::holonomic2d(start, a.unwrap_or(1.0))
            };
            r.process_noise = noise;
            if mecanum {
                r.wheel_radius = b;
                r.balls = balls;
                r.footprint = footprint;
            } else {
                r.radius = b;
            }
            r
        })
}

fn obstacle() -> impl Strategy<Value = ObstacleSpec> {
    (
        opt("[a-z][a-z0-9_ ]{0,8}"),
        prop::collection::vec(xy(), 0..6),
        opt((0u8..3, xy(), finite(), opt(finite()))),
        opt(finite()),
    )
        .prop_map(|(name, polygon, motion, appears_at)| ObstacleSpec {
            name,
            polygon,
            motion: motion.map(|(kind, v, r, rate)| MotionSpec {
                kind: [
                    MotionKindSpec::ConstantVelocity,
                    MotionKindSpec::Spiral,
                    MotionKindSpec::Path,
                ][kind as usize],
                velocity: (kind == 0).then_some(v),
                turn_rate: rate,
                centre: (kind == 1).then_some(v),
                radius: (kind == 1).then_some(r),
                radial_rate: None,
                angular_rate: (kind == 1).then_some(r),
                phase: rate,
                waypoints: (kind == 2).then(|| vec![[0.0, v[0], v[1]], [1.0, r, r]]),
            }),
            appears_at,
        })
}

fn spec() -> impl Strategy<Value = ScenarioSpec> {
    (
        (
            "[a-z][a-z0-9_-]{0,12}",
            0u64..1000,
            finite(),
            1usize..500,
            robot(),
        ),
        (
            prop::collection::vec(
                (
                    finite(),
                    prop::collection::vec(finite(), 2..4),
                    prop::bool::ANY,
                ),
                1..3,
            ),
            opt(finite()),
            opt(prop::sample::select(vec![
                slap::scenario::spec::EstimatorKind::Map,
                slap::scenario::spec::EstimatorKind::Mean,
            ])),
            opt([xy(), xy()]),
        ),
        (
            prop::collection::vec(xy(), 0..4),
            prop::collection::vec(obstacle(), 0..3),
            opt(finite()),
            opt(finite()),
            1usize..100,
            opt(prop::collection::vec(finite(), 1..5)),
        ),
        (
            opt((opt(finite()), opt(1usize..20), opt(finite()))),
            opt((opt(finite()), opt(1usize..50))),
            opt((opt(finite()), opt(finite()))),
            opt(1usize..1000),
        ),
    )
        .prop_map(
            |(
                (name, seed, dt, max_steps, robot),
                (components, threshold, estimator, region),
                (landmarks, obstacles, max_range, hysteresis, horizon, effort),
                (barrier, solver, tracker, max_particles),
            )| {
                let mut s = ScenarioSpec::point_robot(&name, [0.0, 0.0], [1.0, 1.0]);
                s.seed = seed;
                s.dt = dt;
                s.max_steps = max_steps;
                s.robot = robot;
                s.belief.initial = components
                    .into_iter()
                    .map(|(w, v, uniform)| {
                        if uniform {
                            ComponentSpec::uniform(w, v.clone(), v)
                        } else {
                            ComponentSpec::gaussian(w, v.clone(), v)
                        }
                    })
                    .collect();
                s.belief.resample_threshold = threshold;
                s.belief.estimator = estimator;
                s.belief.injection_region = region;
                s.landmarks = landmarks
                    .into_iter()
                    .map(|position| LandmarkSpec { position })
                    .collect();
                s.obstacles = obstacles;
                s.sensor.max_range = max_range;
                s.planner.hysteresis = hysteresis;
                s.planner.horizon = horizon;
                s.planner.effort_weight = effort;
                s.planner.barrier = barrier.map(|(m, axis_points, eps)| BarrierSpec {
                    m,
                    axis_points,
                    eps,
                    ..Default::default()
                });
                s.planner.solver = solver.map(|(tolerance, lbfgs_memory)| SolverSpec {
                    tolerance,
                    lbfgs_memory,
                    ..Default::default()
                });
                s.tracker = tracker.map(|(position_noise, angle_noise)| TrackerSpec {
                    position_noise,
                    angle_noise,
                    ..Default::default()
                });
                s.output.max_particles = max_particles;
                s
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: RngSeed::Fixed(0x5ca1_ab1e),
        cases: 256,
        ..ProptestConfig::default()
    })]

    /// parse(write(s)) == s for any spec, valid or not (validation is a separate step).
    #[test]
    fn generated_specs_round_trip(s in spec()) {
        prop_assert_eq!(reparse(&s), s);
    }
}
