//! Scenarios written in code: constructors with documented defaults for the user-facing
//! spec types, TOML output, and validation without a file.
//!
//! ```
//! use slap::scenario::spec::{LandmarkSpec, ObstacleSpec};
//! use slap::scenario::ScenarioSpec;
//!
//! let mut spec = ScenarioSpec::point_robot("in-code", [0.0, 0.0], [2.0, 2.0]);
//! spec.landmarks.push(LandmarkSpec { position: [2.6, 0.2] });
//! spec.obstacles.push(ObstacleSpec::polygon(vec![[0.8, 0.8], [1.2, 0.8], [1.2, 1.2], [0.8, 1.2]]));
//! spec.planner.info_weight = 5.0;
//! let text = spec.to_toml()?;               // what `slap run` would read
//! assert!(text.contains("[[landmarks]]"));
//! let scenario = spec.validate()?;          // the runtime scenario
//! assert_eq!(scenario.landmarks, vec![[2.6, 0.2]]);
//! # Ok::<(), slap::Error>(())
//! ```

use super::plugins::Plugins;
use super::spec::{
    BeliefSpec, ComponentKindSpec, ComponentSpec, GoalSpec, ModelKind, NoiseSpec, ObstacleSpec,
    OutputSpec, PlannerSpec, RobotSpec, Scalar, ScenarioSpec, SensorSpec,
};
use super::Scenario;
use crate::planner::HorizonMode;
use crate::{Error, Result};
use std::path::Path;

/// The name given to a scenario validated from code in error messages (there is no file).
pub const IN_CODE: &str = "<scenario built in code>";

impl ScenarioSpec {
    /// A complete point-robot scenario from `start` to `goal` with every other key at a
    /// documented default: `dt = 0.1` s, `max_steps = 300`, `u_max = 1` m/s, process noise
    /// 0.02 m/√s, a Gaussian prior at the start with σ = 0.1 m and 500 particles, the goal
    /// region 0.15 m with probability 0.9, the range-bearing sensor with
    /// `σ0 = 0.01, κ = 0.05` for both components and no landmarks, no obstacles, a
    /// shrinking horizon of [`ScenarioSpec::default_horizon`] steps, `λ_I = 1`, `V = I`.
    pub fn point_robot(name: &str, start: [f64; 2], goal: [f64; 2]) -> Self {
        let robot = RobotSpec::holonomic2d(start.to_vec(), 1.0);
        Self::new(name, robot, start.to_vec(), goal.to_vec(), 1.0)
    }

    /// A complete KUKA youBot scenario (`mecanum`, wheel-speed bound `omega_max` rad/s,
    /// youBot geometry and footprint) from `start = [x, y, θ]` to the goal position; the
    /// other defaults as [`ScenarioSpec::point_robot`], with a heading σ of 0.05 rad.
    pub fn mecanum(name: &str, start: [f64; 3], goal: [f64; 2], omega_max: f64) -> Self {
        let robot = RobotSpec::mecanum(start.to_vec(), omega_max);
        let speed = crate::model::MecanumGeometry::YOUBOT.wheel_radius * omega_max;
        Self::new(name, robot, start.to_vec(), goal.to_vec(), speed)
    }

    fn new(name: &str, robot: RobotSpec, start: Vec<f64>, goal: Vec<f64>, speed: f64) -> Self {
        let dt = 0.1;
        let mut std = vec![0.1; start.len()];
        if let Some(s) = std.get_mut(2) {
            *s = 0.05;
        }
        let distance = (goal[0] - start[0]).hypot(goal[1] - start[1]);
        Self {
            name: name.to_string(),
            seed: 1,
            dt,
            max_steps: 300,
            robot,
            belief: BeliefSpec::gaussian(start, std, 500),
            goal: GoalSpec {
                state: goal,
                radius: 0.15,
                probability: 0.9,
                settle_rise: None,
            },
            sensor: SensorSpec::range_bearing(0.01, 0.05),
            landmarks: Vec::new(),
            obstacles: Vec::new(),
            world: None,
            planner: PlannerSpec::with_horizon(Self::default_horizon(distance, speed, dt)),
            tracker: None,
            output: OutputSpec::default(),
            faults: None,
            modes: None,
        }
    }

    /// The horizon the constructors choose: twice the straight-line travel time at full
    /// speed, at least 20 steps.
    pub fn default_horizon(distance: f64, speed: f64, dt: f64) -> usize {
        let steps = (2.0 * distance / (speed * dt)).ceil();
        if steps.is_finite() && steps > 20.0 {
            steps.min(super::MAX_HORIZON as f64) as usize
        } else {
            20
        }
    }

    /// The scenario as a TOML file `slap` reads back into an equal spec.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] if a value cannot be written as TOML (a NaN is written as
    /// `nan`, which validation then refuses).
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::InvalidInput(format!("scenario as TOML: {e}")))
    }

    /// Validates the spec into a runtime [`Scenario`] (errors name `IN_CODE` (`<scenario built in code>`) as the file).
    ///
    /// # Errors
    /// [`Error::Scenario`] naming the key and the problem.
    pub fn validate(&self) -> Result<Scenario> {
        super::validate(self, Path::new(IN_CODE))
    }

    /// [`ScenarioSpec::validate`] with registered models and sensors.
    ///
    /// # Errors
    /// As [`ScenarioSpec::validate`].
    pub fn validate_with(&self, plugins: &Plugins) -> Result<Scenario> {
        super::validate_with(self, Path::new(IN_CODE), plugins)
    }
}

impl RobotSpec {
    /// The point robot at `start` with speed bound `u_max` (m/s), process noise 0.02 m/√s,
    /// a point body.
    pub fn holonomic2d(start: Vec<f64>, u_max: f64) -> Self {
        Self {
            u_max: Some(u_max),
            ..Self::empty(ModelKind::Holonomic2d, start)
        }
    }

    /// The youBot at `start = [x, y, θ]` with wheel-speed bound `omega_max` (rad/s), process
    /// noise 0.02 (m/√s, rad/√s), the youBot geometry, footprint and body balls.
    pub fn mecanum(start: Vec<f64>, omega_max: f64) -> Self {
        Self {
            omega_max: Some(omega_max),
            ..Self::empty(ModelKind::Mecanum, start)
        }
    }

    /// A registered model (`robot.model = name`, see [`Plugins`]) at `start` with its own
    /// `params`.
    pub fn custom(name: &str, start: Vec<f64>, params: toml::Table) -> Self {
        Self {
            params: Some(params),
            ..Self::empty(ModelKind::Custom(name.to_string()), start)
        }
    }

    fn empty(model: ModelKind, start: Vec<f64>) -> Self {
        Self {
            model,
            start,
            start_from_prior: None,
            process_noise: Scalar::One(0.02),
            u_max: None,
            radius: None,
            omega_max: None,
            wheel_radius: None,
            half_length: None,
            half_width: None,
            balls: None,
            footprint: None,
            params: None,
        }
    }
}

impl BeliefSpec {
    /// `particles` particles from one Gaussian `N(mean, diag std²)`; filter defaults.
    pub fn gaussian(mean: Vec<f64>, std: Vec<f64>, particles: usize) -> Self {
        Self::mixture(vec![ComponentSpec::gaussian(1.0, mean, std)], particles)
    }

    /// `particles` particles from a mixture; filter defaults.
    pub fn mixture(initial: Vec<ComponentSpec>, particles: usize) -> Self {
        Self {
            particles,
            initial,
            resample_threshold: None,
            estimator: None,
            outlier_probability: None,
            roughening: None,
            regularization: None,
            injection_fraction: None,
            injection_region: None,
            mode_radius: None,
        }
    }
}

impl ComponentSpec {
    /// A Gaussian mixture component.
    pub fn gaussian(weight: f64, mean: Vec<f64>, std: Vec<f64>) -> Self {
        Self {
            weight,
            kind: ComponentKindSpec::Gaussian,
            mean: Some(mean),
            std: Some(std),
            low: None,
            high: None,
        }
    }

    /// A uniform box component `[low, high)`.
    pub fn uniform(weight: f64, low: Vec<f64>, high: Vec<f64>) -> Self {
        Self {
            weight,
            kind: ComponentKindSpec::Uniform,
            mean: None,
            std: None,
            low: Some(low),
            high: Some(high),
        }
    }
}

impl SensorSpec {
    /// The range-bearing sensor with `σ0` and `κ` for both range and bearing, no
    /// `max_range`, the paper's information aggregation.
    pub fn range_bearing(sigma0: f64, kappa: f64) -> Self {
        let noise = NoiseSpec { sigma0, kappa };
        Self {
            kind: Default::default(),
            range: Some(noise),
            bearing: Some(noise),
            max_range: None,
            field_of_view: None,
            detection_probability: None,
            info_aggregation: Default::default(),
            softmin_temperature: None,
            params: None,
        }
    }
}

impl PlannerSpec {
    /// A shrinking horizon of `horizon` steps, `λ_I = 1`, every other key at its default.
    pub fn with_horizon(horizon: usize) -> Self {
        Self {
            horizon,
            min_horizon: None,
            horizon_mode: HorizonMode::Shrinking,
            info_weight: 1.0,
            effort_weight: None,
            homotopy_classes: None,
            hysteresis: None,
            max_held_steps: None,
            localise_detours: None,
            localise_margin: None,
            certainty_check: None,
            park_cloud: None,
            arrival_slack: None,
            cloud_guard: None,
            cloud_guard_spread: None,
            goal_tolerance: None,
            time_budget_ms: None,
            threads: None,
            barrier: None,
            solver: None,
            margin: None,
            clearance: None,
        }
    }
}

impl ObstacleSpec {
    /// A static obstacle with these vertices (m), named `obstacle_<i>` by its index.
    pub fn polygon(vertices: Vec<[f64; 2]>) -> Self {
        Self {
            name: None,
            polygon: vertices,
            motion: None,
            appears_at: None,
        }
    }
}
