//! `slap._slap`: the Python binding of slap's controller (re-exported by the `slap`
//! package, `python/slap/__init__.py`).
//!
//! A thin layer over the library: [`slap::controller::Controller`] does the work, and
//! [`slap::protocol::wire`] turns what Python passes into the controller's inputs and its
//! answers into replies — the same checks and the same messages as `slap serve`. Replies
//! are dicts; arrays of numbers in them are numpy `float64` arrays (a list of equal-length
//! number lists is a 2-D array).

use numpy::{PyArray1, PyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyList, PyString};
use serde::Serialize;
use serde_json::Value;
use slap::controller::{Agent, Controller as RustController};
use slap::protocol::wire::{
    self, BeliefReply, DecisionReply, Detection, ErrorCode, ObservedReply, ScenarioInfo,
    StatusReply, WireError,
};
use slap::scenario::{self, Scenario as RustScenario, ScenarioSpec};
use std::path::{Path, PathBuf};

create_exception!(
    slap,
    ScenarioError,
    PyValueError,
    "A scenario that does not validate: `key` names the offending key (dotted, \
     `belief.initial[1].std`), `file` the file."
);
create_exception!(
    slap,
    InputError,
    PyValueError,
    "Arguments that do not fit the scenario (sizes, NaN, negative times, a detection of a map \
     obstacle): `key` names the offending one (`z[3]`, `detections[1].centre`), `code` is \
     the protocol's error code."
);
create_exception!(
    slap,
    SlapError,
    PyRuntimeError,
    "A failure of the controller (goal unreachable, solver failure, non-finite values): \
     `code` is the protocol's error code (`goal_unreachable`, `solver`, `non_finite`, \
     `failed`)."
);

/// The Python exception of a library error: scenario problems as [`ScenarioError`], file
/// errors as `OSError`, the rest through the protocol's error codes.
fn error(py: Python<'_>, e: slap::Error) -> PyErr {
    match e {
        slap::Error::Scenario { file, key, message } => {
            let text = slap::Error::Scenario {
                file: file.clone(),
                key: key.clone(),
                message: message.clone(),
            }
            .to_string();
            let err = ScenarioError::new_err(text);
            let v = err.value(py);
            let _ = v.setattr("key", key);
            let _ = v.setattr("file", file.display().to_string());
            let _ = v.setattr("message", message);
            let _ = v.setattr("code", "invalid_input");
            err
        }
        slap::Error::Io { .. } => PyOSError::new_err(e.to_string()),
        other => wire_error(py, WireError::from(other)),
    }
}

/// The Python exception of a protocol-level error: bad input as [`InputError`], the rest as
/// [`SlapError`]; `key`, `code` and `message` as attributes.
fn wire_error(py: Python<'_>, e: WireError) -> PyErr {
    let text = e.to_string();
    let err = match e.code {
        ErrorCode::InvalidInput | ErrorCode::InvalidRequest => InputError::new_err(text),
        _ => SlapError::new_err(text),
    };
    let v = err.value(py);
    let code = serde_json::to_value(e.code)
        .ok()
        .and_then(|c| c.as_str().map(str::to_string))
        .unwrap_or_default();
    let _ = v.setattr("key", e.key);
    let _ = v.setattr("code", code);
    let _ = v.setattr("message", e.message);
    err
}

/// `value` as a Python object; with `arrays`, numeric arrays become numpy arrays.
fn to_py<'py>(py: Python<'py>, value: &Value, arrays: bool) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            if arrays {
                if let Some(v) = numbers(items) {
                    return Ok(PyArray1::from_vec(py, v).into_any());
                }
                let rows: Option<Vec<Vec<f64>>> = items
                    .iter()
                    .map(|r| r.as_array().and_then(|r| numbers(r)))
                    .collect();
                if let Some(rows) = rows.filter(|r| !r.is_empty()) {
                    if rows.iter().all(|r| r.len() == rows[0].len()) {
                        return Ok(PyArray2::from_vec2(py, &rows)?.into_any());
                    }
                }
            }
            let list = PyList::empty(py);
            for item in items {
                list.append(to_py(py, item, arrays)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, to_py(py, v, arrays)?)?;
            }
            dict.into_any()
        }
    })
}

/// `message` without serde_json's ` at line L column C`, which points into the JSON text
/// made from the dict, not into anything the user wrote.
fn without_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) if message[i..].contains(" column ") => message[..i].to_string(),
        _ => message.to_string(),
    }
}

/// The entries of a non-empty array that holds only numbers.
fn numbers(items: &[Value]) -> Option<Vec<f64>> {
    if items.is_empty() {
        return None;
    }
    items.iter().map(Value::as_f64).collect()
}

/// `reply` as a Python dict (numpy arrays for numbers).
fn reply<'py, T: Serialize>(
    py: Python<'py>,
    reply: &T,
    arrays: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(reply)
        .map_err(|e| SlapError::new_err(format!("cannot convert the reply: {e}")))?;
    to_py(py, &value, arrays)
}

/// A validated scenario: the robot and sensor models, the prior, the goal, the obstacles
/// and the planner settings a controller is built from.
#[pyclass(module = "slap", name = "Scenario", frozen)]
struct Scenario {
    inner: RustScenario,
}

#[pymethods]
impl Scenario {
    /// Reads and validates the scenario file at `path`.
    ///
    /// Raises `ScenarioError` (a `ValueError`) naming the key, `OSError` if the file cannot
    /// be read.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        scenario::load(&path)
            .map(|inner| Self { inner })
            .map_err(|e| error(py, e))
    }

    /// Parses and validates scenario TOML text; `name` stands for the file in messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn from_toml(py: Python<'_>, text: &str, name: &str) -> PyResult<Self> {
        scenario::from_toml(text, Path::new(name))
            .map(|inner| Self { inner })
            .map_err(|e| error(py, e))
    }

    /// Validates a scenario given as a dict with the TOML file's layout (tables as dicts,
    /// arrays as lists); `name` stands for the file in messages.
    #[staticmethod]
    #[pyo3(signature = (spec, name = "<dict>"))]
    fn from_dict(py: Python<'_>, spec: &Bound<'_, PyAny>, name: &str) -> PyResult<Self> {
        let kwargs = PyDict::new(py);
        kwargs.set_item("allow_nan", false)?;
        let text: String = py
            .import("json")?
            .call_method("dumps", (spec,), Some(&kwargs))
            .and_then(|t| t.extract())
            .map_err(|e| {
                error(
                    py,
                    slap::Error::Scenario {
                        file: PathBuf::from(name),
                        key: "<dict>".into(),
                        message: format!("not a JSON-like dict of the scenario's tables: {e}"),
                    },
                )
            })?;
        let file = Path::new(name);
        let mut de = serde_json::Deserializer::from_str(&text);
        let spec: ScenarioSpec = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let key = e.path().to_string();
            error(
                py,
                slap::Error::Scenario {
                    file: file.to_path_buf(),
                    key: if key == "." { "<dict>".into() } else { key },
                    message: without_position(&e.into_inner().to_string()),
                },
            )
        })?;
        scenario::validate(&spec, file)
            .map(|inner| Self { inner })
            .map_err(|e| error(py, e))
    }

    /// What a client needs to know of the scenario (the protocol's `hello.scenario`): name,
    /// `dt` (s), `max_steps`, `seed`, model, `state_dim`, `control_dim`, `heading_index`,
    /// sensor (`name`, `dim_z`, `landmarks`), goal (`state`, `radius`, `probability`),
    /// obstacles (`name`, `map`, `polygon`) and `dynamic`.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        reply(py, &ScenarioInfo::new(&self.inner), true)
    }

    /// Scenario name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }

    /// The scenario's step limit.
    #[getter]
    fn max_steps(&self) -> usize {
        self.inner.max_steps
    }

    /// The scenario's seed (a controller built without a seed uses it).
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// `n_x`.
    #[getter]
    fn state_dim(&self) -> usize {
        self.inner.robot.model.state_dim()
    }

    /// `n_u`: entries of a control.
    #[getter]
    fn control_dim(&self) -> usize {
        self.inner.robot.model.control_dim()
    }

    /// Reading slots of the sensor: entries of `z` in `Controller.observe`.
    #[getter]
    fn dim_z(&self) -> usize {
        self.inner.sensor.dim_z()
    }

    /// The robot's start in the scenario file (the simulated truth's start; a controller
    /// starts from the prior, not from this).
    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.robot.start.clone())
    }

    /// Landmark positions (m), one row each.
    #[getter]
    fn landmarks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let rows: Vec<Vec<f64>> = self.inner.landmarks.iter().map(|l| l.to_vec()).collect();
        if rows.is_empty() {
            return Ok(numpy::PyArray2::<f64>::zeros(py, [0, 2], false).into_any());
        }
        Ok(PyArray2::from_vec2(py, &rows)?.into_any())
    }

    /// Goal state.
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.goal.state.clone())
    }

    /// Radius of the goal region (m).
    #[getter]
    fn goal_radius(&self) -> f64 {
        self.inner.goal.radius
    }

    /// The mission is reached when the goal probability exceeds this.
    #[getter]
    fn goal_probability(&self) -> f64 {
        self.inner.goal.probability
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, model={:?}, dt={}, dim_z={})",
            self.inner.name,
            self.inner.robot.model.name(),
            self.inner.dt,
            self.inner.sensor.dim_z()
        )
    }
}

/// One obstacle detection from Python: `None`, a dict `{"centre": [x, y], "angle": a}` or a
/// sequence `(x, y)` / `(x, y, angle)`.
fn detection(i: usize, d: &Bound<'_, PyAny>) -> PyResult<Option<Detection>> {
    let bad = |what: String| {
        Python::attach(|py| wire_error(py, WireError::input(format!("detections[{i}]"), what)))
    };
    if d.is_none() {
        return Ok(None);
    }
    if let Ok(dict) = d.cast::<PyDict>() {
        let mut centre = None;
        let mut angle = 0.0;
        for (k, v) in dict.iter() {
            match k.extract::<String>()?.as_str() {
                "centre" => {
                    centre =
                        Some(v.extract::<[f64; 2]>().map_err(|_| {
                            bad("`centre` must be two numbers [x, y] (m)".to_string())
                        })?)
                }
                "angle" => {
                    angle = v
                        .extract::<f64>()
                        .map_err(|_| bad("`angle` must be a number (rad)".to_string()))?
                }
                other => {
                    return Err(bad(format!(
                        "unknown field `{other}`; a detection has `centre` and `angle`"
                    )))
                }
            }
        }
        let centre = centre.ok_or_else(|| bad("missing `centre`".to_string()))?;
        return Ok(Some(Detection { centre, angle }));
    }
    match d.extract::<Vec<f64>>() {
        Ok(v) if v.len() == 2 || v.len() == 3 => Ok(Some(Detection {
            centre: [v[0], v[1]],
            angle: v.get(2).copied().unwrap_or(0.0),
        })),
        _ => Err(bad(
            "a detection is None, {\"centre\": [x, y], \"angle\": a} or (x, y[, angle])"
                .to_string(),
        )),
    }
}

/// The agent: a particle belief, the planner with its warm start, the obstacle tracker and
/// the homotopy schedule, built from a scenario and a seed — never from the true state.
///
/// Every `dt` seconds: `act(t)` gives the control to apply; apply it to your plant, read
/// your sensor, and hand both back with `observe(control, z)`. With moving obstacles, pass
/// their detections to `observe_obstacles(t, detections)` before `act(t)`.
#[pyclass(module = "slap", name = "Controller")]
struct Controller {
    inner: RustController,
    /// The time of the last `act` or `observe_obstacles` (s): `status()` without `t` uses it.
    now: f64,
}

#[pymethods]
impl Controller {
    /// A controller of `scenario` with the random streams of `seed` (the scenario's seed if
    /// omitted).
    #[new]
    #[pyo3(signature = (scenario, seed = None))]
    fn new(py: Python<'_>, scenario: &Bound<'_, Scenario>, seed: Option<u64>) -> PyResult<Self> {
        let sc = &scenario.get().inner;
        let seed = seed.unwrap_or(sc.seed);
        RustController::new(sc, seed)
            .map(|inner| Self { inner, now: 0.0 })
            .map_err(|e| error(py, e))
    }

    /// The decision at time `t` (s since the start, finite, not negative): a dict with
    /// `control` (numpy, apply it now), `hold` (why the robot is held still, or None),
    /// `plan` (horizon, status, `trajectory` as a (K+1, n_x) array, cost terms, chosen
    /// candidate, candidates, iterations, times; None without a plan), `plan_time_ms`,
    /// `unconverged` and `events`.
    ///
    /// Raises `InputError` for a bad `t`, `SlapError` for a planner failure that is not
    /// tolerated.
    fn act<'py>(&mut self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyAny>> {
        let t = wire::time("t", t).map_err(|e| wire_error(py, e))?;
        let inner = &mut self.inner;
        let decision = py.detach(|| inner.act(t)).map_err(|e| error(py, e))?;
        self.now = t;
        reply(py, &DecisionReply::from(decision), true)
    }

    /// The filter update with the control applied since the last decision (`n_u` numbers)
    /// and the readings received after it: `z` has one entry per reading slot of the sensor
    /// (`Scenario.dim_z`; for `range_bearing`, slots `2k`, `2k + 1` are the range (m) and
    /// bearing (rad) of landmark `k`); None, or `mask[k]` false, marks a slot not received.
    /// Returns a dict with `filter` (ESS, resampled, depleted, injected, log evidence,
    /// min χ²), `events`, `estimate` and `goal_probability` after the update.
    ///
    /// Raises `InputError` naming `control`, `z`, `mask` or `z[k]`.
    #[pyo3(signature = (control, z, mask = None))]
    fn observe<'py>(
        &mut self,
        py: Python<'py>,
        control: Vec<f64>,
        z: Vec<Option<f64>>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let sc = self.inner.scenario();
        let u = wire::control(sc.robot.model.as_ref(), &control).map_err(|e| wire_error(py, e))?;
        let readings = wire::readings(sc.sensor.dim_z(), &z, mask.as_deref())
            .map_err(|e| wire_error(py, e))?;
        let inner = &mut self.inner;
        let observed = py
            .detach(|| inner.observe(&u, &readings))
            .map_err(|e| error(py, e))?;
        reply(py, &ObservedReply::new(observed, &self.inner), true)
    }

    /// The tracker update at time `t` (s) with obstacle detections, one entry per obstacle
    /// of the scenario (`Scenario.info()["obstacles"]`): None when not detected (always for
    /// a map obstacle), else `{"centre": [x, y], "angle": a}` or `(x, y[, angle])` — the
    /// centroid (m) and the orientation (rad) relative to the polygon as written. Returns a
    /// dict with `events` and `tracked_centres`.
    ///
    /// Raises `InputError` naming `detections` or `detections[i]…`.
    fn observe_obstacles<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        detections: Vec<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let t = wire::time("t", t).map_err(|e| wire_error(py, e))?;
        let parsed = detections
            .iter()
            .enumerate()
            .map(|(i, d)| detection(i, d))
            .collect::<PyResult<Vec<_>>>()?;
        let measurements =
            wire::detections(self.inner.scenario(), &parsed).map_err(|e| wire_error(py, e))?;
        let events = self
            .inner
            .observe_obstacles(t, &measurements)
            .map_err(|e| error(py, e))?;
        self.now = t;
        let out = PyDict::new(py);
        out.set_item("events", events)?;
        let centres: Vec<Option<Vec<f64>>> = self
            .inner
            .tracked_centres()
            .into_iter()
            .map(|c| c.map(|c| c.to_vec()))
            .collect();
        out.set_item("tracked_centres", centres)?;
        Ok(out.into_any())
    }

    /// The point estimate `x̂` (the scenario's estimator), as a numpy array.
    fn estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.estimate())
    }

    /// `P(b, r, x_g)`: the belief's probability of being inside the goal region.
    fn goal_probability(&self) -> f64 {
        self.inner.goal_probability()
    }

    /// Trace of the belief's position covariance (m²).
    fn position_variance(&self) -> f64 {
        self.inner.position_variance()
    }

    /// Where the mission stands at time `t` (s; the time of the last `act` or
    /// `observe_obstacles` if omitted): a dict with `status` (`{"kind": "running"}`,
    /// `reached` with `goal_probability`, `blocked` with `obstacle`, `unreachable` with
    /// `reason`), `goal_probability`, `estimate` and `position_variance`.
    #[pyo3(signature = (t = None))]
    fn status<'py>(&self, py: Python<'py>, t: Option<f64>) -> PyResult<Bound<'py, PyAny>> {
        let t = match t {
            Some(t) => wire::time("t", t).map_err(|e| wire_error(py, e))?,
            None => self.now,
        };
        reply(py, &StatusReply::new(&self.inner, t), true)
    }

    /// The belief `b_t`: `{"kind": "particles", "states": (N, n_x) array, "weights": (N,)
    /// array, "total": N}` (with `max`, every `⌈N / max⌉`-th particle), or for a Gaussian
    /// belief `{"kind": "gaussian", "mean", "covariance"}`.
    #[pyo3(signature = (max = None))]
    fn belief<'py>(&self, py: Python<'py>, max: Option<usize>) -> PyResult<Bound<'py, PyAny>> {
        if max == Some(0) {
            return Err(wire_error(
                py,
                WireError::input("max", "must be at least 1 (omit it for every particle)"),
            ));
        }
        reply(py, &BeliefReply::new(&self.inner, max), true)
    }

    fn __repr__(&self) -> String {
        format!(
            "Controller(scenario={:?}, goal_probability={:.3})",
            self.inner.scenario().name,
            self.inner.goal_probability()
        )
    }
}

/// The simulated closed loop of `scenario` (a `Scenario` or a path) with `seed` (the
/// scenario's if omitted) — what `slap run` runs — returning the run record as a dict with
/// the layout of `run.json` (`docs/output-format.md`; plain lists, no numpy).
#[pyfunction]
#[pyo3(signature = (scenario, seed = None))]
fn run<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    seed: Option<u64>,
) -> PyResult<Bound<'py, PyAny>> {
    let loaded;
    let sc = match scenario.cast::<Scenario>() {
        Ok(s) => &s.get().inner,
        Err(_) => {
            let path: PathBuf = scenario.extract()?;
            loaded = scenario::load(&path).map_err(|e| error(py, e))?;
            &loaded
        }
    };
    let seed = seed.unwrap_or(sc.seed);
    let record = py
        .detach(|| slap::sim::run(sc, seed))
        .map_err(|e| error(py, e))?;
    reply(py, &record, false)
}

#[pymodule]
fn _slap(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<Scenario>()?;
    m.add_class::<Controller>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("SlapError", py.get_type::<SlapError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("PROTOCOL_VERSION", slap::protocol::PROTOCOL_VERSION)?;
    Ok(())
}
