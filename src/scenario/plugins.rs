//! User-defined motion models and sensors in scenario files.
//!
//! A scenario names its model (`robot.model`) and sensor (`sensor.kind`). Besides the
//! shipped ones, a program may register its own under a name, with a factory that builds
//! it from the file's `[robot]` (its `[robot.params]` table holds the model's own keys) or
//! `[sensor]` section; [`super::load_with`] and [`super::validate_with`] then validate the
//! scenario around it exactly as for a shipped model — reachability uses the registered
//! model's speed bound, and its Jacobians are held against central finite differences at the
//! start state ([`crate::model::check`]) before anything runs.
//!
//! ```
//! use slap::model::Holonomic2d;
//! use slap::scenario::{Plugins, ScenarioSpec};
//! use std::sync::Arc;
//!
//! // A "slow point" model: the point robot at a speed read from `[robot.params]`.
//! let plugins = Plugins::new().with_model("slow_point", |robot| {
//!     let speed = robot
//!         .params
//!         .as_ref()
//!         .and_then(|p| p.get("speed"))
//!         .and_then(|v| v.as_float())
//!         .ok_or("needs `speed` (m/s) in [robot.params]")?;
//!     Ok(Arc::new(Holonomic2d { process_noise: [0.01, 0.01], u_max: speed }))
//! });
//! let mut spec = ScenarioSpec::point_robot("slow", [0.0, 0.0], [1.0, 0.0]);
//! spec.robot.model = "slow_point".to_string().into();
//! spec.robot.u_max = None;
//! let mut params = slap::toml::Table::new();
//! params.insert("speed".into(), 0.5.into());
//! spec.robot.params = Some(params);
//! let scenario = spec.validate_with(&plugins)?;
//! assert_eq!(scenario.robot.model.max_planar_speed(), Some(0.5));
//! # Ok::<(), slap::Error>(())
//! ```

use super::spec::{RobotSpec, SensorSpec};
use crate::model::{Landmark, MotionModel, Sensor};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Builds a registered motion model from the scenario's `[robot]` section (the model's own
/// keys are in `robot.params`); an `Err` message is reported under the key `robot.params`.
pub type ModelFactory = dyn Fn(&RobotSpec) -> Result<Arc<dyn MotionModel>, String> + Send + Sync;

/// Builds a registered sensor; an `Err` message is reported under the key `sensor.params`.
pub type SensorFactory = dyn Fn(&SensorContext) -> Result<Arc<dyn Sensor>, String> + Send + Sync;

/// What a [`SensorFactory`] is given.
#[derive(Debug)]
pub struct SensorContext<'a> {
    /// The scenario's `[sensor]` section (its own keys in `params`).
    pub spec: &'a SensorSpec,
    /// The validated `[[landmarks]]`.
    pub landmarks: &'a [Landmark],
    /// Index of the robot model's heading component, if it has one (bearings are relative to
    /// it).
    pub heading_index: Option<usize>,
    /// `n_x` of the robot model.
    pub state_dim: usize,
}

/// Registered models and sensors, by the name a scenario file uses for them. The default
/// registers nothing (the shipped models and sensors need no registration).
#[derive(Clone, Default)]
pub struct Plugins {
    models: BTreeMap<String, Arc<ModelFactory>>,
    sensors: BTreeMap<String, Arc<SensorFactory>>,
}

impl std::fmt::Debug for Plugins {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plugins")
            .field("models", &self.models.keys().collect::<Vec<_>>())
            .field("sensors", &self.sensors.keys().collect::<Vec<_>>())
            .finish()
    }
}

impl Plugins {
    /// No registered models or sensors.
    pub fn new() -> Self {
        Self::default()
    }

    /// Registers a motion model under `name` (the value of `robot.model`). A shipped name
    /// (`holonomic2d`, `mecanum`) is never looked up here.
    #[must_use]
    pub fn with_model(
        mut self,
        name: &str,
        factory: impl Fn(&RobotSpec) -> Result<Arc<dyn MotionModel>, String> + Send + Sync + 'static,
    ) -> Self {
        self.models.insert(name.to_string(), Arc::new(factory));
        self
    }

    /// Registers a sensor under `name` (the value of `sensor.kind`). A shipped name
    /// (`range_bearing`) is never looked up here.
    #[must_use]
    pub fn with_sensor(
        mut self,
        name: &str,
        factory: impl Fn(&SensorContext) -> Result<Arc<dyn Sensor>, String> + Send + Sync + 'static,
    ) -> Self {
        self.sensors.insert(name.to_string(), Arc::new(factory));
        self
    }

    pub(super) fn model(&self, name: &str) -> Option<&ModelFactory> {
        self.models.get(name).map(|f| f.as_ref())
    }

    pub(super) fn sensor(&self, name: &str) -> Option<&SensorFactory> {
        self.sensors.get(name).map(|f| f.as_ref())
    }

    pub(super) fn model_names_hint(&self) -> String {
        names_hint(self.models.keys())
    }

    pub(super) fn sensor_names_hint(&self) -> String {
        names_hint(self.sensors.keys())
    }
}

fn names_hint<'a>(names: impl Iterator<Item = &'a String>) -> String {
    let names: Vec<String> = names.map(|n| format!("{n:?}")).collect();
    if names.is_empty() {
        "; others must be registered by the program that loads the scenario \
         (slap::scenario::Plugins)"
            .to_string()
    } else {
        format!("; registered: {}", names.join(", "))
    }
}
