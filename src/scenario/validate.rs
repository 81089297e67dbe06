//! Value checks of a parsed scenario and its conversion into runtime types.

use super::plugins::{Plugins, SensorContext};
use super::spec::{
    AggregationKind, BarrierSpec, ComponentKindSpec, ComponentSpec, EstimatorKind, GoalSpec,
    ModelKind, NoiseSpec, PlannerSpec, RobotSpec, Scalar, ScenarioSpec, SensorKind, SensorSpec,
    SolverSpec, TrackerSpec,
};
use super::{BeliefConfig, Goal, Robot, Scenario};
use crate::belief::{Component, ComponentKind, Estimator, FilterSettings, InitialBelief};
use crate::model::Footprint;
use crate::model::{
    Association, Holonomic2d, InfoAggregation, Landmark, LandmarkSensor, Mecanum, MecanumGeometry,
    MotionModel, NoiseGrowth, RangeBearing, ReadingKind, Saturation, Sensor, Visibility,
    MAX_LANDMARK_SENSOR_STATE,
};
use crate::planner::{BarrierSettings, BodyBall, PlannerSettings, SolverSettings};
use crate::world::TrackerSettings;
use crate::{Error, Result};
use nalgebra::DMatrix;
use std::path::Path;
use std::sync::Arc;

/// Largest particle count accepted (memory and time); raise it in code if needed. Also
/// bounds `output.max_particles`.
pub const MAX_PARTICLES: usize = 200_000;
/// Largest horizon accepted (steps).
pub const MAX_HORIZON: usize = 5_000;
/// Largest closed-loop step count accepted.
pub const MAX_STEPS: usize = 100_000;
/// Largest number of landmarks accepted.
pub const MAX_LANDMARKS: usize = 1_000;
/// Largest number of homotopy classes accepted (one optimisation each per plan).
pub const MAX_HOMOTOPY_CLASSES: usize = 32;
/// Largest `planner.threads` accepted (a plan optimises at most `MAX_HOMOTOPY_CLASSES + 1`
/// candidates, one per thread).
pub const MAX_PLAN_THREADS: usize = 64;
/// Largest `planner.barrier.axis_points` and `planner.barrier.line_samples` accepted.
pub const MAX_BARRIER_POINTS: usize = 1_000;
/// Largest `planner.solver.max_outer_iterations` accepted.
pub const MAX_OUTER_ITERATIONS: usize = 10_000;
/// Largest `planner.solver.max_inner_iterations` accepted.
pub const MAX_INNER_ITERATIONS: usize = 1_000_000;
/// Largest `planner.solver.lbfgs_memory` accepted.
pub const MAX_LBFGS_MEMORY: usize = 100;
/// Largest `planner.margin.levels` accepted: every level is a cover of every obstacle,
/// computed when the scenario is loaded.
pub const MAX_MARGIN_LEVELS: usize = 16;
/// Largest `planner.margin.newton_iterations` accepted.
pub const MAX_MARGIN_NEWTON_ITERATIONS: usize = 10_000;
/// Largest `planner.margin.max` accepted (m).
pub const MAX_MARGIN: f64 = 10.0;
/// Largest `planner.clearance.sigmas` accepted.
pub const MAX_CLEARANCE_SIGMAS: f64 = 100.0;
/// Largest `planner.clearance.weight` accepted (a larger one dwarfs every other cost term
/// and the Newton model's conditioning with it).
pub const MAX_CLEARANCE_WEIGHT: f64 = 1e9;

/// Largest vertex count of one obstacle polygon accepted (the convex hull and the MVEE
/// run on it; inflation multiplies it by `inflate_k`).
pub const MAX_POLYGON_VERTICES: usize = 1_000;
/// Largest magnitude of any position in a scenario (m): start, goal, prior, landmarks,
/// obstacle vertices and motions. A world kilometres wide makes the barrier ellipses so
/// ill-conditioned that the planner's cost is no longer finite (found by tests/integration/fuzz.rs).
pub const MAX_COORDINATE: f64 = 1.0e4;
/// Largest barrier exponent `planner.barrier.q` accepted: beyond it `exp(−v^q)` and its
/// derivative overflow to NaN near the ellipse boundary (found by tests/integration/fuzz.rs; q = 1000
/// gave a NaN gradient).
pub const MAX_BARRIER_Q: f64 = 100.0;

/// A resource bound: its value and the name of its constant, for the message.
type Limit = (usize, &'static str);

struct Check<'a> {
    file: &'a Path,
}

impl Check<'_> {
    fn fail<T>(&self, key: impl Into<String>, message: impl Into<String>) -> Result<T> {
        Err(Error::Scenario {
            file: self.file.to_path_buf(),
            key: key.into(),
            message: message.into(),
        })
    }
    fn finite(&self, key: &str, v: f64) -> Result<f64> {
        if v.is_finite() {
            Ok(v)
        } else {
            self.fail(key, format!("must be a finite number, got {v}"))
        }
    }
    fn positive(&self, key: &str, v: f64) -> Result<f64> {
        self.finite(key, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            self.fail(key, format!("must be positive, got {v}"))
        }
    }
    /// `v` itself when it is at most `max` (`unit` follows `max` in the message, e.g. " m").
    fn at_most(&self, key: &str, v: f64, max: f64, unit: &str) -> Result<f64> {
        if v > max {
            self.fail(key, format!("must not exceed {max}{unit}, got {v}"))
        } else {
            Ok(v)
        }
    }
    fn non_negative(&self, key: &str, v: f64) -> Result<f64> {
        self.finite(key, v)?;
        if v >= 0.0 {
            Ok(v)
        } else {
            self.fail(key, format!("must be ≥ 0, got {v}"))
        }
    }
    /// A fraction in `[0, 1)` (a probability that must leave room for its complement).
    fn fraction_below_one(&self, key: &str, v: f64) -> Result<f64> {
        self.non_negative(key, v)?;
        if v < 1.0 {
            Ok(v)
        } else {
            self.fail(key, format!("must lie in [0, 1), got {v}"))
        }
    }
    fn vector(&self, key: &str, v: &[f64], len: usize) -> Result<Vec<f64>> {
        if v.len() != len {
            return self.fail(key, format!("must have {len} entries, got {}", v.len()));
        }
        for (i, x) in v.iter().enumerate() {
            self.finite(&format!("{key}[{i}]"), *x)?;
        }
        Ok(v.to_vec())
    }
    fn count(&self, key: &str, v: usize, min: usize, (max, name): Limit) -> Result<usize> {
        if v < min {
            return self.fail(key, format!("must be at least {min}, got {v}"));
        }
        if v > max {
            return self.fail(
                key,
                format!(
                    "{v} exceeds the limit {max} (a resource bound: the compile-time constant slap::scenario::{name}; raise it in src/scenario/validate.rs and rebuild if you need more)"
                ),
            );
        }
        Ok(v)
    }
    /// A position component: finite and within [`MAX_COORDINATE`].
    fn coordinate(&self, key: &str, v: f64) -> Result<f64> {
        self.finite(key, v)?;
        if v.abs() > MAX_COORDINATE {
            return self.fail(
                key,
                format!(
                    "{v} m lies beyond ±{MAX_COORDINATE} m (the compile-time constant slap::scenario::MAX_COORDINATE; scale the world down or raise it in src/scenario/validate.rs)"
                ),
            );
        }
        Ok(v)
    }
    /// Every position in the spec within [`MAX_COORDINATE`], and polygon sizes within
    /// [`MAX_POLYGON_VERTICES`] (the values are checked otherwise where they are used).
    fn extents(&self, spec: &ScenarioSpec) -> Result<()> {
        let xy = |key: &str, p: &[f64]| -> Result<()> {
            for (j, v) in p.iter().take(2).enumerate() {
                self.coordinate(&format!("{key}[{j}]"), *v)?;
            }
            Ok(())
        };
        xy("robot.start", &spec.robot.start)?;
        xy("goal.state", &spec.goal.state)?;
        for (i, c) in spec.belief.initial.iter().enumerate() {
            for (f, v) in [("mean", &c.mean), ("low", &c.low), ("high", &c.high)] {
                if let Some(v) = v {
                    xy(&format!("belief.initial[{i}].{f}"), v)?;
                }
            }
        }
        for (i, l) in spec.landmarks.iter().enumerate() {
            xy(&format!("landmarks[{i}].position"), &l.position)?;
        }
        for (i, o) in spec.obstacles.iter().enumerate() {
            let key = format!("obstacles[{i}].polygon");
            if o.polygon.len() > MAX_POLYGON_VERTICES {
                return self.fail(
                    key,
                    format!(
                        "{} vertices exceed the limit {MAX_POLYGON_VERTICES} (a resource bound: the compile-time constant slap::scenario::MAX_POLYGON_VERTICES; raise it in src/scenario/validate.rs and rebuild if you need more)",
                        o.polygon.len()
                    ),
                );
            }
            for (j, p) in o.polygon.iter().enumerate() {
                xy(&format!("{key}[{j}]"), p)?;
            }
            if let Some(m) = &o.motion {
                if let Some(c) = m.centre {
                    xy(&format!("obstacles[{i}].motion.centre"), &c)?;
                }
                if let Some(r) = m.radius {
                    self.coordinate(&format!("obstacles[{i}].motion.radius"), r)?;
                }
                for (j, w) in m.waypoints.iter().flatten().enumerate() {
                    for (k, v) in w.iter().enumerate().skip(1) {
                        let key = format!("obstacles[{i}].motion.waypoints[{j}][{k}]");
                        self.coordinate(&key, *v)?;
                    }
                }
            }
        }
        Ok(())
    }
    fn noise(&self, key: &str, n: &NoiseSpec) -> Result<NoiseGrowth> {
        Ok(NoiseGrowth {
            sigma0: self.positive(&format!("{key}.sigma0"), n.sigma0)?,
            kappa: self.non_negative(&format!("{key}.kappa"), n.kappa)?,
        })
    }
}

/// Checks every value of `spec` and builds the runtime [`Scenario`] with the shipped models
/// and sensors only ([`validate_with`] with [`Plugins::default`]).
///
/// # Errors
/// [`Error::Scenario`] naming `file`, the dotted key and the problem.
pub fn validate(spec: &ScenarioSpec, file: &Path) -> Result<Scenario> {
    validate_with(spec, file, &Plugins::default())
}

/// Checks every value of `spec` and builds the runtime [`Scenario`]; models and sensors that
/// are not shipped are looked up by name in `plugins` (and held against finite differences
/// at the start state, [`crate::model::check`]).
///
/// # Errors
/// [`Error::Scenario`] naming `file`, the dotted key and the problem.
pub fn validate_with(spec: &ScenarioSpec, file: &Path, plugins: &Plugins) -> Result<Scenario> {
    let c = Check { file };
    let dt = c.positive("dt", spec.dt)?;
    let max_steps = c.count("max_steps", spec.max_steps, 1, (MAX_STEPS, "MAX_STEPS"))?;
    check_name(&c, &spec.name)?;
    c.extents(spec)?;
    let robot = robot(&c, &spec.robot, dt, plugins)?;
    let model = robot.model.as_ref();
    let (nx, nu) = (model.state_dim(), model.control_dim());
    let belief = belief(&c, spec, &robot.start)?;
    let goal = goal(&c, &spec.goal, nx)?;
    let sensor = sensor(&c, spec, model, plugins)?;
    let planner = planner(&c, &spec.planner, nu)?;
    reachable(
        &c,
        model,
        &belief.initial,
        &robot.start,
        &goal.state,
        &planner,
        dt,
    )?;
    let max_output_particles = c.count(
        "output.max_particles",
        spec.output.max_particles.unwrap_or(200),
        1,
        (MAX_PARTICLES, "MAX_PARTICLES"),
    )?;
    let tracker = tracker(&c, spec.tracker.as_ref())?;
    let obstacles = super::obstacles::setup(
        spec,
        file,
        model,
        &robot.balls,
        &robot.footprint,
        &robot.start,
        &goal.state,
        planner.barrier.axis_points,
        &planner.margin,
    )?;
    let landmarks = sensor.landmarks();
    let faults = super::faults::FaultSettings::validate(
        spec.faults.as_ref(),
        file,
        dt,
        nx,
        landmarks.len(),
        &obstacles.world,
    )?;
    let modes = modes(&c, spec.modes.as_ref())?;
    Ok(Scenario {
        modes,
        name: spec.name.clone(),
        source: file.to_path_buf(),
        seed: spec.seed,
        dt,
        max_steps,
        robot,
        belief,
        goal,
        sensor,
        landmarks,
        planner,
        max_output_particles,
        world: obstacles.world,
        barrier_frames: obstacles.barrier_frames,
        tracker,
        homotopy_ellipses: obstacles.homotopy_ellipses,
        ellipse_owner: obstacles.ellipse_owner,
        margin_layers: obstacles.margin_layers,
        faults,
    })
}

/// `[modes]`: the mode-aware planner's weights.
fn modes(c: &Check, m: Option<&super::spec::ModesSpec>) -> Result<super::ModeSettings> {
    let d = super::ModeSettings::default();
    let Some(m) = m else { return Ok(d) };
    Ok(super::ModeSettings {
        disambiguation_weight: c.non_negative(
            "modes.disambiguation_weight",
            m.disambiguation_weight.unwrap_or(d.disambiguation_weight),
        )?,
        waypoint_standoff: c.positive(
            "modes.waypoint_standoff",
            m.waypoint_standoff.unwrap_or(d.waypoint_standoff),
        )?,
    })
}

/// A scenario name is a label: it names the output directory `out/<name>/`, so it must not
/// be able to point anywhere else.
fn check_name(c: &Check, name: &str) -> Result<()> {
    if name.trim().is_empty() {
        return c.fail("name", "must not be empty");
    }
    let bad = name
        .chars()
        .find(|ch| matches!(ch, '/' | '\\' | ':') || ch.is_control());
    if let Some(ch) = bad {
        return c.fail(
            "name",
            format!(
                "{name:?} contains {ch:?}: a name is a label that names the output directory \
                 out/<name>/, not a path (use letters, digits, `-`, `_`, `.`, spaces)"
            ),
        );
    }
    if name.starts_with('.') || name != name.trim() {
        return c.fail(
            "name",
            format!(
                "{name:?} must not start with `.` or begin or end with a space (it names the \
                 output directory out/<name>/)"
            ),
        );
    }
    Ok(())
}

/// `process_noise`: one number for every component, or one per component.
fn process_noise(c: &Check, spec: &Scalar, nx: usize) -> Result<Vec<f64>> {
    Ok(match spec {
        Scalar::One(v) => vec![c.non_negative("robot.process_noise", *v)?; nx],
        Scalar::Each(v) => {
            let v = c.vector("robot.process_noise", v, nx)?;
            for (i, x) in v.iter().enumerate() {
                c.non_negative(&format!("robot.process_noise[{i}]"), *x)?;
            }
            v
        }
    })
}

/// Keys of `[robot]` that belong to another model are errors: a key that would be ignored
/// is never accepted silently.
fn refuse_keys(c: &Check, present: &[(&str, bool)], owner: &str) -> Result<()> {
    match present.iter().find(|(_, p)| *p) {
        Some((key, _)) => c.fail(format!("robot.{key}"), format!("only applies to {owner}")),
        None => Ok(()),
    }
}

/// `[robot]`.
fn robot(c: &Check, r: &RobotSpec, dt: f64, plugins: &Plugins) -> Result<Robot> {
    let mecanum_keys = [
        ("omega_max", r.omega_max.is_some()),
        ("wheel_radius", r.wheel_radius.is_some()),
        ("half_length", r.half_length.is_some()),
        ("half_width", r.half_width.is_some()),
        ("balls", r.balls.is_some()),
        ("footprint", r.footprint.is_some()),
    ];
    let (model, balls, footprint): (Arc<dyn MotionModel>, Vec<BodyBall>, Footprint) = match &r.model
    {
        ModelKind::Holonomic2d => {
            refuse_keys(c, &mecanum_keys, "model = \"mecanum\"")?;
            refuse_keys(c, &[("params", r.params.is_some())], "a registered model")?;
            let noise = process_noise(c, &r.process_noise, 2)?;
            let Some(u_max) = r.u_max else {
                return c.fail(
                    "robot.u_max",
                    "missing: the speed bound (m/s) of the point robot",
                );
            };
            let u_max = c.positive("robot.u_max", u_max)?;
            let (balls, footprint) = disc(c, r.radius)?;
            (
                Arc::new(Holonomic2d {
                    process_noise: [noise[0], noise[1]],
                    u_max,
                }),
                balls,
                footprint,
            )
        }
        ModelKind::Mecanum => {
            refuse_keys(
                c,
                &[("u_max", r.u_max.is_some()), ("radius", r.radius.is_some())],
                "model = \"holonomic2d\"",
            )?;
            refuse_keys(c, &[("params", r.params.is_some())], "a registered model")?;
            mecanum(c, r)?
        }
        ModelKind::Custom(name) => {
            refuse_keys(c, &mecanum_keys, "model = \"mecanum\"")?;
            let Some(factory) = plugins.model(name) else {
                let hint = ["holonomic2d", "mecanum"]
                    .into_iter()
                    .find(|m| m.eq_ignore_ascii_case(name))
                    .map_or_else(String::new, |m| format!(" (did you mean {m:?}?)"));
                return c.fail(
                    "robot.model",
                    format!(
                        "unknown model {name:?}{hint}: the shipped models are \"holonomic2d\" \
                         and \"mecanum\"{}",
                        plugins.model_names_hint()
                    ),
                );
            };
            let model = factory(r).map_err(|message| Error::Scenario {
                file: c.file.to_path_buf(),
                key: "robot.params".into(),
                message: format!("model {name:?}: {message}"),
            })?;
            let (balls, footprint) = disc(c, r.radius)?;
            (model, balls, footprint)
        }
    };
    let start = c.vector("robot.start", &r.start, model.state_dim())?;
    if let ModelKind::Custom(name) = &r.model {
        conforming_model(c, name, model.as_ref(), &start, dt)?;
    }
    Ok(Robot {
        model,
        start,
        start_from_prior: r.start_from_prior.unwrap_or(false),
        balls,
        footprint,
    })
}

/// A disc body of `radius` (default 0, a point): one barrier ball, a disc footprint.
fn disc(c: &Check, radius: Option<f64>) -> Result<(Vec<BodyBall>, Footprint)> {
    let radius = c.non_negative("robot.radius", radius.unwrap_or(0.0))?;
    Ok((
        vec![BodyBall {
            offset: 0.0,
            radius,
        }],
        Footprint::Disc { radius },
    ))
}

/// The mecanum base of `[robot]`.
fn mecanum(c: &Check, r: &RobotSpec) -> Result<(Arc<dyn MotionModel>, Vec<BodyBall>, Footprint)> {
    let noise = process_noise(c, &r.process_noise, 3)?;
    let y = MecanumGeometry::YOUBOT;
    let geometry = MecanumGeometry {
        wheel_radius: c.positive(
            "robot.wheel_radius",
            r.wheel_radius.unwrap_or(y.wheel_radius),
        )?,
        half_length: c.positive("robot.half_length", r.half_length.unwrap_or(y.half_length))?,
        half_width: c.positive("robot.half_width", r.half_width.unwrap_or(y.half_width))?,
    };
    let Some(omega_max) = r.omega_max else {
        return c.fail(
            "robot.omega_max",
            "missing: the wheel-speed bound (rad/s) of the mecanum base",
        );
    };
    let omega_max = c.positive("robot.omega_max", omega_max)?;
    let [length, width] = r.footprint.unwrap_or([0.58, 0.38]);
    let length = c.positive("robot.footprint[0]", length)?;
    let width = c.positive("robot.footprint[1]", width)?;
    let balls = match &r.balls {
        Some(b) if b.is_empty() => return c.fail("robot.balls", "must list at least one ball"),
        Some(b) => {
            let mut out = Vec::with_capacity(b.len());
            for (i, ball) in b.iter().enumerate() {
                out.push(BodyBall {
                    offset: c.finite(&format!("robot.balls[{i}].offset"), ball.offset)?,
                    radius: c.positive(&format!("robot.balls[{i}].radius"), ball.radius)?,
                });
            }
            out
        }
        // Two balls on the long axis that together cover the footprint.
        None => {
            let off = length / 4.0;
            let rad = off.hypot(width / 2.0);
            vec![
                BodyBall {
                    offset: off,
                    radius: rad,
                },
                BodyBall {
                    offset: -off,
                    radius: rad,
                },
            ]
        }
    };
    Ok((
        Arc::new(Mecanum {
            geometry,
            process_noise: [noise[0], noise[1], noise[2]],
            omega_max,
        }),
        balls,
        Footprint::Rectangle { length, width },
    ))
}

/// Largest relative disagreement between a registered model's or sensor's derivatives and
/// central finite differences that validation accepts.
pub const PLUGIN_DERIVATIVE_TOLERANCE: f64 = 1e-5;

/// A registered motion model held against finite differences at the start state, with a
/// control at half the saturation bound (so that heading-dependent terms are exercised).
fn conforming_model(
    c: &Check,
    name: &str,
    model: &dyn MotionModel,
    start: &[f64],
    dt: f64,
) -> Result<()> {
    let nu = model.control_dim();
    if model.state_dim() < 2 || nu == 0 || model.noise_dim() == 0 {
        return c.fail(
            "robot.model",
            format!(
                "model {name:?} has state dimension {}, control dimension {nu} and noise \
                 dimension {}: slap needs at least 2 state components (the planar position \
                 first) and one control and one noise component",
                model.state_dim(),
                model.noise_dim()
            ),
        );
    }
    let half = match model.saturation() {
        Saturation::Ball { radius } => 0.5 * radius / (nu as f64).sqrt(),
        Saturation::Box { limit } => 0.5 * limit,
    };
    let u: Vec<f64> = (0..nu)
        .map(|j| if j % 2 == 0 { half } else { -half })
        .collect();
    let err = crate::model::check::check_motion_jacobians(model, start, &u, dt);
    if err.is_nan() || err > PLUGIN_DERIVATIVE_TOLERANCE {
        return c.fail(
            "robot.model",
            format!(
                "model {name:?}: its Jacobians differ from central finite differences by \
                 {err:.3e} (relative) at the start state with u = {u:?}; the planner needs exact \
                 Jacobians (slap::model::check::check_motion_jacobians)"
            ),
        );
    }
    Ok(())
}

/// A registered sensor held against finite differences at the start state.
fn conforming_sensor(c: &Check, name: &str, sensor: &dyn Sensor, start: &[f64]) -> Result<()> {
    let n = start.len();
    let err = crate::model::check::check_sensor_jacobian(sensor, start);
    let s = DMatrix::from_fn(n, n, |i, j| if i == j { 0.01 } else { 0.002 });
    let info = crate::model::check::check_info_gradient(sensor, start, &s);
    for (what, err) in [
        ("observation Jacobian", err),
        ("information-cost gradient", info),
    ] {
        if err.is_nan() || err > PLUGIN_DERIVATIVE_TOLERANCE {
            return c.fail(
                "sensor.kind",
                format!(
                    "sensor {name:?}: its {what} differs from central finite differences by \
                     {err:.3e} (relative) at the start state (slap::model::check)"
                ),
            );
        }
    }
    Ok(())
}

/// `[belief]` and its prior.
fn belief(c: &Check, spec: &ScenarioSpec, start: &[f64]) -> Result<BeliefConfig> {
    let b = &spec.belief;
    let nx = start.len();
    let particles = c.count(
        "belief.particles",
        b.particles,
        1,
        (MAX_PARTICLES, "MAX_PARTICLES"),
    )?;
    let initial = prior(c, &b.initial, nx)?;
    let resample_threshold = b.resample_threshold.unwrap_or(0.5);
    c.finite("belief.resample_threshold", resample_threshold)?;
    if !(0.0..=1.0).contains(&resample_threshold) {
        return c.fail(
            "belief.resample_threshold",
            format!("must lie in [0, 1], got {resample_threshold}"),
        );
    }
    let outlier_probability = c.fraction_below_one(
        "belief.outlier_probability",
        b.outlier_probability.unwrap_or(0.0),
    )?;
    let roughening = c.non_negative("belief.roughening", b.roughening.unwrap_or(0.0))?;
    let regularization = c.non_negative(
        "belief.regularization",
        b.regularization
            .unwrap_or(FilterSettings::default().regularization),
    )?;
    let injection_fraction = c.fraction_below_one(
        "belief.injection_fraction",
        b.injection_fraction.unwrap_or(0.0),
    )?;
    let injection_region = match b.injection_region {
        Some(region) => injection_region(c, region)?,
        None => {
            // The start, the goal and the landmarks, grown by 1 m (positions are checked
            // to be finite and within MAX_COORDINATE; a short goal is refused later).
            let xy = |v: &[f64]| v.get(..2).map(|p| [p[0], p[1]]);
            let points = xy(start)
                .into_iter()
                .chain(xy(&spec.goal.state))
                .chain(spec.landmarks.iter().map(|l| l.position));
            let mut region = [[f64::INFINITY; 2], [f64::NEG_INFINITY; 2]];
            for p in points {
                for j in 0..2 {
                    region[0][j] = region[0][j].min(p[j] - 1.0);
                    region[1][j] = region[1][j].max(p[j] + 1.0);
                }
            }
            region
        }
    };
    let estimator = match b.estimator {
        None | Some(EstimatorKind::Map) => Estimator::Map,
        Some(EstimatorKind::Mean) => Estimator::Mean,
    };
    let mode_radius = c.positive("belief.mode_radius", b.mode_radius.unwrap_or(0.3))?;
    Ok(BeliefConfig {
        particles,
        initial,
        mode_radius,
        filter: FilterSettings {
            resample_threshold,
            outlier_probability,
            roughening,
            regularization,
            injection_fraction,
            injection_region,
        },
        estimator,
    })
}

/// `belief.injection_region`.
fn injection_region(c: &Check, region: [[f64; 2]; 2]) -> Result<[[f64; 2]; 2]> {
    for (i, corner) in region.iter().enumerate() {
        for (j, v) in corner.iter().enumerate() {
            c.coordinate(&format!("belief.injection_region[{i}][{j}]"), *v)?;
        }
    }
    if !(region[0][0] < region[1][0] && region[0][1] < region[1][1]) {
        return c.fail(
            "belief.injection_region",
            format!(
                "must be [[x_min, y_min], [x_max, y_max]] with x_min < x_max and \
                 y_min < y_max, got {region:?}"
            ),
        );
    }
    Ok(region)
}

/// `[[belief.initial]]`: the mixture prior.
fn prior(c: &Check, spec: &[ComponentSpec], nx: usize) -> Result<InitialBelief> {
    if spec.is_empty() {
        return c.fail("belief.initial", "needs at least one component");
    }
    let mut components = Vec::with_capacity(spec.len());
    for (i, comp) in spec.iter().enumerate() {
        components.push(component(c, i, comp, nx)?);
    }
    let wsum: f64 = components.iter().map(|c| c.weight).sum();
    if (wsum - 1.0).abs() > 1e-9 {
        return c.fail(
            "belief.initial",
            format!("component weights must sum to 1, they sum to {wsum}"),
        );
    }
    let initial = InitialBelief { components };
    if let Err(e) = initial.validate(nx) {
        return c.fail("belief.initial", e.to_string());
    }
    Ok(initial)
}

/// `belief.initial[i]`.
fn component(c: &Check, i: usize, comp: &ComponentSpec, nx: usize) -> Result<Component> {
    let key = |f: &str| format!("belief.initial[{i}].{f}");
    let weight = c.positive(&key("weight"), comp.weight)?;
    let kind = match comp.kind {
        ComponentKindSpec::Gaussian => {
            for (f, present) in [("low", comp.low.is_some()), ("high", comp.high.is_some())] {
                if present {
                    return c.fail(key(f), "only applies to kind = \"uniform\"");
                }
            }
            let (Some(mean), Some(std)) = (&comp.mean, &comp.std) else {
                let f = if comp.mean.is_none() { "mean" } else { "std" };
                return c.fail(
                    key(f),
                    "missing: a Gaussian component needs `mean` and `std`",
                );
            };
            let mean = c.vector(&key("mean"), mean, nx)?;
            let std = c.vector(&key("std"), std, nx)?;
            for (j, s) in std.iter().enumerate() {
                c.positive(&format!("{}[{j}]", key("std")), *s)?;
            }
            ComponentKind::Gaussian { mean, std }
        }
        ComponentKindSpec::Uniform => {
            for (f, present) in [("mean", comp.mean.is_some()), ("std", comp.std.is_some())] {
                if present {
                    return c.fail(key(f), "only applies to kind = \"gaussian\"");
                }
            }
            let (Some(low), Some(high)) = (&comp.low, &comp.high) else {
                let f = if comp.low.is_none() { "low" } else { "high" };
                return c.fail(
                    key(f),
                    "missing: a uniform component needs `low` and `high`",
                );
            };
            let low = c.vector(&key("low"), low, nx)?;
            let high = c.vector(&key("high"), high, nx)?;
            for j in 0..nx {
                if low[j] >= high[j] {
                    return c.fail(
                        format!("{}[{j}]", key("high")),
                        format!("{} must exceed low[{j}] = {}", high[j], low[j]),
                    );
                }
            }
            ComponentKind::Uniform { low, high }
        }
    };
    Ok(Component { weight, kind })
}

/// `[goal]`.
fn goal(c: &Check, g: &GoalSpec, nx: usize) -> Result<Goal> {
    if g.state.len() < 2 || g.state.len() > nx {
        let want = if nx == 2 {
            "2 entries (the position)".to_string()
        } else {
            format!("2 to {nx} entries (the position, optionally the heading)")
        };
        return c.fail(
            "goal.state",
            format!("must have {want}, got {}", g.state.len()),
        );
    }
    let state = c.vector("goal.state", &g.state, g.state.len())?;
    let radius = c.positive("goal.radius", g.radius)?;
    let probability = c.finite("goal.probability", g.probability)?;
    if !(probability > 0.0 && probability < 1.0) {
        return c.fail(
            "goal.probability",
            format!("must lie strictly between 0 and 1, got {probability}"),
        );
    }
    let settle_rise = match g.settle_rise {
        None => crate::scenario::DEFAULT_SETTLE_RISE,
        Some(v) => {
            let v = c.finite("goal.settle_rise", v)?;
            if !(0.0..=1.0).contains(&v) {
                return c.fail(
                    "goal.settle_rise",
                    format!("must lie in [0, 1] (1 is the paper's goal test), got {v}"),
                );
            }
            v
        }
    };
    Ok(Goal {
        state,
        radius,
        probability,
        settle_rise,
    })
}

/// `[sensor]` and `[[landmarks]]`.
fn sensor(
    c: &Check,
    spec: &ScenarioSpec,
    model: &dyn MotionModel,
    plugins: &Plugins,
) -> Result<Arc<dyn Sensor>> {
    let s = &spec.sensor;
    c.count(
        "landmarks",
        spec.landmarks.len(),
        0,
        (MAX_LANDMARKS, "MAX_LANDMARKS"),
    )?;
    let mut landmarks = Vec::with_capacity(spec.landmarks.len());
    for (i, l) in spec.landmarks.iter().enumerate() {
        let p = c.vector(&format!("landmarks[{i}].position"), &l.position, 2)?;
        landmarks.push(Landmark {
            position: [p[0], p[1]],
        });
    }
    let max_range = match s.max_range {
        Some(v) => Some(c.positive("sensor.max_range", v)?),
        None => None,
    };
    if let SensorKind::Custom(name) = &s.kind {
        return custom_sensor(c, spec, model, plugins, name, &landmarks);
    }
    if s.params.is_some() {
        return c.fail("sensor.params", "only applies to a registered sensor kind");
    }
    if !matches!(s.kind, SensorKind::RangeBearing)
        && spec.faults.as_ref().is_some_and(|f| !f.dropout.is_empty())
    {
        return c.fail(
            "faults.dropout",
            format!(
                "landmark dropout applies to the range_bearing sensor only, not {:?}",
                String::from(s.kind.clone())
            ),
        );
    }
    let visibility = Visibility {
        max_range,
        field_of_view: field_of_view(c, s.field_of_view, model)?,
    };
    let aggregation = info_aggregation(c, s)?;
    let heading_index = model.heading_index();
    if model.state_dim() > MAX_LANDMARK_SENSOR_STATE {
        return c.fail(
            "sensor.kind",
            format!(
                "the shipped sensors support states of at most {MAX_LANDMARK_SENSOR_STATE} \
                 components, the model has {}",
                model.state_dim()
            ),
        );
    }
    let readings = sensor_readings(c, s)?;
    let association = match s.kind {
        SensorKind::Unlabelled => {
            if max_range.is_none() {
                return c.fail(
                    "sensor.max_range",
                    "missing: unlabelled landmarks need a range limit (the clutter density \
                     is uniform over [0, max_range])",
                );
            }
            let p = s.detection_probability.unwrap_or(0.9);
            c.positive("sensor.detection_probability", p)?;
            if p >= 1.0 {
                return c.fail(
                    "sensor.detection_probability",
                    format!(
                        "must lie in (0, 1), got {p} (a certain detection would make one \
                         particle that should see one more landmark impossible)"
                    ),
                );
            }
            Association::Unlabelled {
                detection_probability: p,
            }
        }
        _ => {
            if s.detection_probability.is_some() {
                return c.fail(
                    "sensor.detection_probability",
                    "only applies to kind = \"unlabelled\"",
                );
            }
            Association::Labelled
        }
    };
    if let (ReadingKind::RangeBearing { range, bearing }, Association::Labelled, None) =
        (readings, association, visibility.field_of_view)
    {
        // The paper's sensor (the IPOPT reference of `slap plan` rebuilds it).
        return Ok(Arc::new(RangeBearing {
            landmarks,
            range,
            bearing,
            max_range,
            heading_index,
            aggregation,
        }));
    }
    Ok(Arc::new(LandmarkSensor {
        landmarks,
        readings,
        visibility,
        heading_index,
        aggregation,
        association,
    }))
}

/// `sensor.info_aggregation` and `sensor.softmin_temperature` (every shipped kind).
fn info_aggregation(c: &Check, s: &SensorSpec) -> Result<InfoAggregation> {
    Ok(match s.info_aggregation {
        AggregationKind::Sum => {
            if s.softmin_temperature.is_some() {
                return c.fail(
                    "sensor.softmin_temperature",
                    "only applies to info_aggregation = \"softmin\"",
                );
            }
            InfoAggregation::Sum
        }
        AggregationKind::Softmin => InfoAggregation::Softmin {
            temperature: c.positive(
                "sensor.softmin_temperature",
                s.softmin_temperature.unwrap_or(0.1),
            )?,
        },
    })
}

/// `sensor.field_of_view` (rad): in (0, 2π], on a model with a heading.
fn field_of_view(c: &Check, fov: Option<f64>, model: &dyn MotionModel) -> Result<Option<f64>> {
    let Some(f) = fov else { return Ok(None) };
    let f = c.positive("sensor.field_of_view", f)?;
    if f > std::f64::consts::TAU {
        return c.fail(
            "sensor.field_of_view",
            format!("is the full opening angle in radians, at most 2π, got {f}"),
        );
    }
    if model.heading_index().is_none() {
        return c.fail(
            "sensor.field_of_view",
            format!(
                "needs a robot model with a heading (it is centred on it); {} has none",
                model.name()
            ),
        );
    }
    Ok(Some(f))
}

/// The reading components of a shipped kind: `range` and `bearing` are required where the
/// kind has them and refused where it has not.
fn sensor_readings(c: &Check, s: &SensorSpec) -> Result<ReadingKind> {
    let kind = String::from(s.kind.clone());
    let noise = |key: &str, n: &Option<NoiseSpec>| match n {
        Some(n) => c.noise(key, n),
        None => c.fail(
            key,
            format!("missing: `{{ sigma0 = .., kappa = .. }}` of the {kind} sensor"),
        ),
    };
    let refuse = |key: &str, n: &Option<NoiseSpec>| match n {
        Some(_) => c.fail(
            key,
            format!("does not apply: the {kind} sensor has no such reading"),
        ),
        None => Ok(()),
    };
    Ok(match s.kind {
        SensorKind::RangeOnly => {
            refuse("sensor.bearing", &s.bearing)?;
            ReadingKind::Range {
                range: noise("sensor.range", &s.range)?,
            }
        }
        SensorKind::BearingOnly => {
            refuse("sensor.range", &s.range)?;
            ReadingKind::Bearing {
                bearing: noise("sensor.bearing", &s.bearing)?,
            }
        }
        _ => ReadingKind::RangeBearing {
            range: noise("sensor.range", &s.range)?,
            bearing: noise("sensor.bearing", &s.bearing)?,
        },
    })
}

/// A sensor registered in `plugins`, built by its factory and held against finite
/// differences.
fn custom_sensor(
    c: &Check,
    spec: &ScenarioSpec,
    model: &dyn MotionModel,
    plugins: &Plugins,
    name: &str,
    landmarks: &[Landmark],
) -> Result<Arc<dyn Sensor>> {
    let s = &spec.sensor;
    if s.field_of_view.is_some() {
        return c.fail(
            "sensor.field_of_view",
            "only applies to the shipped sensor kinds (a registered sensor's own keys go in \
             [sensor.params])",
        );
    }
    let Some(factory) = plugins.sensor(name) else {
        return c.fail(
            "sensor.kind",
            format!(
                "unknown sensor {name:?}: the shipped sensors are {}{}",
                SensorKind::SHIPPED.map(|k| format!("{k:?}")).join(", "),
                plugins.sensor_names_hint()
            ),
        );
    };
    let context = SensorContext {
        spec: s,
        landmarks,
        heading_index: model.heading_index(),
        state_dim: model.state_dim(),
    };
    let sensor = factory(&context).map_err(|message| Error::Scenario {
        file: c.file.to_path_buf(),
        key: "sensor.params".into(),
        message: format!("sensor {name:?}: {message}"),
    })?;
    let start = c.vector("robot.start", &spec.robot.start, model.state_dim())?;
    conforming_sensor(c, name, sensor.as_ref(), &start)?;
    Ok(sensor)
}

/// `[planner]` with `[planner.barrier]` and `[planner.solver]`.
fn planner(c: &Check, p: &PlannerSpec, nu: usize) -> Result<PlannerSettings> {
    let mut planner = PlannerSettings::new(nu);
    planner.horizon = c.count(
        "planner.horizon",
        p.horizon,
        1,
        (MAX_HORIZON, "MAX_HORIZON"),
    )?;
    let min_horizon = p
        .min_horizon
        .unwrap_or(planner.min_horizon.min(planner.horizon));
    if min_horizon < 1 {
        return c.fail(
            "planner.min_horizon",
            format!("must be at least 1, got {min_horizon}"),
        );
    }
    if min_horizon > planner.horizon {
        return c.fail(
            "planner.min_horizon",
            format!(
                "must not exceed planner.horizon = {}, got {min_horizon}",
                planner.horizon
            ),
        );
    }
    planner.min_horizon = min_horizon;
    planner.horizon_mode = p.horizon_mode;
    planner.info_weight = c.non_negative("planner.info_weight", p.info_weight)?;
    if let Some(w) = &p.effort_weight {
        planner.effort_weight = c.vector("planner.effort_weight", w, nu)?;
    }
    for (i, v) in planner.effort_weight.iter().enumerate() {
        c.positive(&format!("planner.effort_weight[{i}]"), *v)?;
    }
    if let Some(k) = p.homotopy_classes {
        planner.homotopy_classes = c.count(
            "planner.homotopy_classes",
            k,
            1,
            (MAX_HOMOTOPY_CLASSES, "MAX_HOMOTOPY_CLASSES"),
        )?;
    }
    if let Some(h) = p.hysteresis {
        let h = c.positive("planner.hysteresis", h)?;
        if h > 1.0 {
            return c.fail("planner.hysteresis", format!("must lie in (0, 1], got {h}"));
        }
        planner.hysteresis = h;
    }
    if let Some(n) = p.max_held_steps {
        planner.max_held_steps =
            c.count("planner.max_held_steps", n, 1, (MAX_STEPS, "MAX_STEPS"))?;
    }
    if let Some(n) = p.localise_detours {
        planner.localise_detours =
            c.count("planner.localise_detours", n, 0, (MAX_STEPS, "MAX_STEPS"))?;
    }
    if let Some(m) = p.localise_margin {
        planner.localise_margin = c.fraction_below_one("planner.localise_margin", m)?;
    }
    if let Some(b) = p.certainty_check {
        planner.certainty_check = b;
    }
    if let Some(b) = p.park_cloud {
        planner.park_cloud = b;
    }
    if let Some(t) = p.goal_tolerance {
        planner.goal_tolerance = c.positive("planner.goal_tolerance", t)?;
    }
    planner.time_budget_ms = match p.time_budget_ms {
        Some(b) if b == f64::INFINITY => None,
        Some(b) if b.is_nan() || b <= 0.0 => {
            return c.fail(
                "planner.time_budget_ms",
                format!("must be positive (or inf for none), got {b}"),
            );
        }
        Some(b) => Some(b),
        None => None,
    };
    if let Some(n) = p.threads {
        planner.threads = Some(c.count(
            "planner.threads",
            n,
            1,
            (MAX_PLAN_THREADS, "MAX_PLAN_THREADS"),
        )?);
    }
    if let Some(a) = p.arrival_slack {
        if !(a.is_finite() && a >= 1.0) {
            return c.fail(
                "planner.arrival_slack",
                format!("must be a finite number ≥ 1 (times the straight line's time), got {a}"),
            );
        }
        planner.arrival_slack = Some(a);
    }
    if let Some(w) = p.cloud_guard {
        if !(w > 0.0 && w < 1.0) {
            return c.fail(
                "planner.cloud_guard",
                format!("must lie in (0, 1) (a share of the particles' weight), got {w}"),
            );
        }
        planner.cloud_guard = Some(w);
    }
    if let Some(s) = p.cloud_guard_spread {
        if s.is_nan() || s < 0.0 {
            return c.fail(
                "planner.cloud_guard_spread",
                format!("must be ≥ 0 (m, the belief's spread above which the cloud guard is on; 0 for always, inf for never), got {s}"),
            );
        }
        planner.cloud_guard_spread = s;
    }
    planner.barrier = barrier(c, &p.barrier.clone().unwrap_or_default())?;
    planner.solver = solver(c, &p.solver.clone().unwrap_or_default())?;
    planner.margin = margin(c, &p.margin.clone().unwrap_or_default())?;
    planner.clearance = clearance(c, &p.clearance.clone().unwrap_or_default())?;
    Ok(planner)
}

/// A largest margin or clearance (m, `planner.margin.max`, `planner.clearance.max`): positive
/// and at most [`MAX_MARGIN`].
fn largest_margin(c: &Check, key: &str, v: f64) -> Result<f64> {
    c.at_most(key, c.positive(key, v)?, MAX_MARGIN, " m")
}

/// `[planner.clearance]`.
fn clearance(
    c: &Check,
    cs: &super::spec::ClearanceSpec,
) -> Result<crate::planner::ClearanceSettings> {
    let d = crate::planner::ClearanceSettings::default();
    let max = largest_margin(c, "planner.clearance.max", cs.max.unwrap_or(d.max))?;
    let key = "planner.clearance.sigmas";
    let sigmas = c.non_negative(key, cs.sigmas.unwrap_or(d.sigmas))?;
    let sigmas = c.at_most(key, sigmas, MAX_CLEARANCE_SIGMAS, "")?;
    let key = "planner.clearance.weight";
    let weight = c.non_negative(key, cs.weight.unwrap_or(d.weight))?;
    let weight = c.at_most(key, weight, MAX_CLEARANCE_WEIGHT, "")?;
    Ok(crate::planner::ClearanceSettings {
        sigmas,
        weight,
        max,
    })
}

/// `[planner.margin]`.
fn margin(c: &Check, ms: &super::spec::MarginSpec) -> Result<crate::planner::MarginSettings> {
    let d = crate::planner::MarginSettings::default();
    let max = largest_margin(c, "planner.margin.max", ms.max.unwrap_or(d.max))?;
    Ok(crate::planner::MarginSettings {
        sigmas: c.non_negative("planner.margin.sigmas", ms.sigmas.unwrap_or(d.sigmas))?,
        max,
        levels: c.count(
            "planner.margin.levels",
            ms.levels.unwrap_or(d.levels),
            1,
            (MAX_MARGIN_LEVELS, "MAX_MARGIN_LEVELS"),
        )?,
        newton_iterations: c.count(
            "planner.margin.newton_iterations",
            ms.newton_iterations.unwrap_or(d.newton_iterations),
            1,
            (MAX_MARGIN_NEWTON_ITERATIONS, "MAX_MARGIN_NEWTON_ITERATIONS"),
        )?,
    })
}

/// `[planner.barrier]`.
fn barrier(c: &Check, bs: &BarrierSpec) -> Result<BarrierSettings> {
    let d = BarrierSettings::default();
    Ok(BarrierSettings {
        weight: c.non_negative("planner.barrier.M", bs.m.unwrap_or(d.weight))?,
        q: {
            let q = c.finite("planner.barrier.q", bs.q.unwrap_or(d.q))?;
            if !(1.0..=MAX_BARRIER_Q).contains(&q) {
                return c.fail(
                    "planner.barrier.q",
                    format!("must lie in [1, {MAX_BARRIER_Q}], got {q}"),
                );
            }
            q
        },
        axis_points: c.count(
            "planner.barrier.axis_points",
            bs.axis_points.unwrap_or(d.axis_points),
            1,
            (MAX_BARRIER_POINTS, "MAX_BARRIER_POINTS"),
        )?,
        line_samples: c.count(
            "planner.barrier.line_samples",
            bs.line_samples.unwrap_or(d.line_samples),
            1,
            (MAX_BARRIER_POINTS, "MAX_BARRIER_POINTS"),
        )?,
        eps: c.positive("planner.barrier.eps", bs.eps.unwrap_or(d.eps))?,
        axis_weight: c.non_negative(
            "planner.barrier.axis_weight",
            bs.axis_weight.unwrap_or(d.axis_weight),
        )?,
        reach: match bs.reach {
            Some(r) => Some(c.positive("planner.barrier.reach", r)?),
            None => d.reach,
        },
    })
}

/// `[planner.solver]`.
fn solver(c: &Check, ss: &SolverSpec) -> Result<SolverSettings> {
    let sd = SolverSettings::default();
    Ok(SolverSettings {
        tolerance: c.positive(
            "planner.solver.tolerance",
            ss.tolerance.unwrap_or(sd.tolerance),
        )?,
        constraint_tolerance: c.positive(
            "planner.solver.constraint_tolerance",
            ss.constraint_tolerance.unwrap_or(sd.constraint_tolerance),
        )?,
        max_outer_iterations: c.count(
            "planner.solver.max_outer_iterations",
            ss.max_outer_iterations.unwrap_or(sd.max_outer_iterations),
            1,
            (MAX_OUTER_ITERATIONS, "MAX_OUTER_ITERATIONS"),
        )?,
        max_inner_iterations: c.count(
            "planner.solver.max_inner_iterations",
            ss.max_inner_iterations.unwrap_or(sd.max_inner_iterations),
            1,
            (MAX_INNER_ITERATIONS, "MAX_INNER_ITERATIONS"),
        )?,
        lbfgs_memory: c.count(
            "planner.solver.lbfgs_memory",
            ss.lbfgs_memory.unwrap_or(sd.lbfgs_memory),
            1,
            (MAX_LBFGS_MEMORY, "MAX_LBFGS_MEMORY"),
        )?,
        max_time_ms: match ss.max_time_ms {
            Some(v) => Some(c.positive("planner.solver.max_time_ms", v)?),
            None => None,
        },
        fallback_time_ms: match ss.fallback_time_ms {
            Some(v) => Some(c.positive("planner.solver.fallback_time_ms", v)?),
            None => sd.fallback_time_ms,
        },
        fallback_max_outer_iterations: c.count(
            "planner.solver.fallback_max_outer_iterations",
            ss.fallback_max_outer_iterations
                .unwrap_or(sd.fallback_max_outer_iterations),
            0,
            (MAX_OUTER_ITERATIONS, "MAX_OUTER_ITERATIONS"),
        )?,
        fallback_max_inner_iterations: c.count(
            "planner.solver.fallback_max_inner_iterations",
            ss.fallback_max_inner_iterations
                .unwrap_or(sd.fallback_max_inner_iterations),
            1,
            (MAX_INNER_ITERATIONS, "MAX_INNER_ITERATIONS"),
        )?,
        ..sd
    })
}

/// The goal must be reachable from every component of the prior within `K` steps.
fn reachable(
    c: &Check,
    model: &dyn MotionModel,
    initial: &InitialBelief,
    start: &[f64],
    goal: &[f64],
    planner: &PlannerSettings,
    dt: f64,
) -> Result<()> {
    let Some(vmax) = model.max_planar_speed() else {
        return Ok(());
    };
    let reach = planner.horizon as f64 * dt * vmax;
    let centres = initial
        .components
        .iter()
        .enumerate()
        .map(|(i, comp)| {
            let p = match &comp.kind {
                ComponentKind::Gaussian { mean, .. } => [mean[0], mean[1]],
                ComponentKind::Uniform { low, high } => {
                    [(low[0] + high[0]) / 2.0, (low[1] + high[1]) / 2.0]
                }
            };
            (format!("belief.initial[{i}]"), p)
        })
        .chain(std::iter::once((
            "robot.start".to_string(),
            [start[0], start[1]],
        )));
    for (what, p) in centres {
        let distance = (goal[0] - p[0]).hypot(goal[1] - p[1]);
        if distance > reach {
            return c.fail(
                "planner.horizon",
                format!(
                    "goal out of reach: {what} is {distance:.3} m from the goal but K·dt·v_max = {} · {dt} s · {vmax:.4} m/s = {reach:.3} m; raise planner.horizon or the speed bound",
                    planner.horizon
                ),
            );
        }
    }
    Ok(())
}

/// `[tracker]`.
fn tracker(c: &Check, spec: Option<&TrackerSpec>) -> Result<TrackerSettings> {
    let ts = spec.cloned().unwrap_or_default();
    let td = TrackerSettings::default();
    Ok(TrackerSettings {
        position_noise: c.positive(
            "tracker.position_noise",
            ts.position_noise.unwrap_or(td.position_noise),
        )?,
        process_noise: c.non_negative(
            "tracker.process_noise",
            ts.process_noise.unwrap_or(td.process_noise),
        )?,
        angle_noise: c.positive(
            "tracker.angle_noise",
            ts.angle_noise.unwrap_or(td.angle_noise),
        )?,
        angle_process_noise: c.non_negative(
            "tracker.angle_process_noise",
            ts.angle_process_noise.unwrap_or(td.angle_process_noise),
        )?,
        model: ts.model.unwrap_or(td.model),
        turn_rate_noise: c.non_negative(
            "tracker.turn_rate_noise",
            ts.turn_rate_noise.unwrap_or(td.turn_rate_noise),
        )?,
        switch_probability: {
            let key = "tracker.switch_probability";
            let p = c.positive(key, ts.switch_probability.unwrap_or(td.switch_probability))?;
            c.fraction_below_one(key, p)?
        },
    })
}
