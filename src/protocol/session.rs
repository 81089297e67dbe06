//! One protocol session: the controller of one scenario, driven one request line at a time.

use super::wire::{
    self, BeliefReply, DecisionReply, Detection, ErrorCode, ObservedReply, ScenarioInfo,
    StatusReply, WireError,
};
use super::{MAX_REQUEST_BYTES, PROTOCOL, PROTOCOL_VERSION, REQUESTS};
use crate::controller::{Agent, Controller};
use crate::scenario::Scenario;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// The controller of one scenario behind the line protocol of `docs/protocol.md`: every
/// request line gives exactly one response line, and no line a client sends ends the
/// session (errors are `{"error": …}` responses).
///
/// ```
/// use slap::protocol::Session;
///
/// let scenario = slap::scenario::load(std::path::Path::new("scenarios/convex.toml"))?;
/// use serde_json::Value;
///
/// let mut session = Session::new(scenario);
/// let hello: Value = serde_json::from_str(&session.hello())?;
/// assert_eq!(hello["hello"]["version"], 1);
/// let reply: Value = serde_json::from_str(&session.handle(r#"{"id": 1, "op": "act", "t": 0}"#))?;
/// assert_eq!(reply["error"]["code"], "not_ready"); // no controller before `reset`
/// assert_eq!(reply["id"], 1);
/// let reply: Value = serde_json::from_str(&session.handle(r#"{"op": "reset", "seed": 7}"#))?;
/// assert_eq!(reply["result"]["seed"], 7);
/// let reply: Value = serde_json::from_str(&session.handle(r#"{"op": "act", "t": 0}"#))?;
/// assert_eq!(reply["result"]["control"].as_array().map(Vec::len), Some(2));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Session {
    scenario: Scenario,
    controller: Option<Controller>,
    /// The time of the last `act` or `observe_obstacles` (s): `status` without `t` uses it.
    now: f64,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("scenario", &self.scenario.name)
            .field("ready", &self.controller.is_some())
            .field("now", &self.now)
            .finish()
    }
}

/// The first line of a session, and the reply to `hello`.
#[derive(Serialize)]
struct Hello<'a> {
    protocol: &'static str,
    version: u32,
    slap: &'static str,
    requests: &'static [&'static str],
    max_request_bytes: usize,
    scenario: &'a ScenarioInfo,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NoParams {}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ResetParams {
    seed: Option<u64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ActParams {
    t: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObserveParams {
    control: Vec<f64>,
    z: Vec<Option<f64>>,
    mask: Option<Vec<bool>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstaclesParams {
    t: f64,
    detections: Vec<Option<Detection>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BeliefParams {
    max: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StatusParams {
    t: Option<f64>,
}

/// The reply to `reset`.
#[derive(Serialize)]
struct ResetReply {
    seed: u64,
    #[serde(flatten)]
    status: StatusReply,
}

/// The reply to `observe_obstacles`.
#[derive(Serialize)]
struct ObstaclesReply {
    events: Vec<String>,
    tracked_centres: Vec<Option<[f64; 2]>>,
}

impl Session {
    /// A session of `scenario`; it has no controller until the first `reset`.
    pub fn new(scenario: Scenario) -> Self {
        Self {
            scenario,
            controller: None,
            now: 0.0,
        }
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The session's first line (no newline): protocol name and version, the requests it
    /// serves and what a client needs of the scenario.
    pub fn hello(&self) -> String {
        let info = ScenarioInfo::new(&self.scenario);
        line(&serde_json::json!({ "hello": hello(&info) }))
    }

    /// The response line (no newline) to one request line given as bytes: text that is not
    /// UTF-8 is a `parse` error.
    pub fn handle_bytes(&mut self, request: &[u8]) -> String {
        match std::str::from_utf8(request) {
            Ok(text) => self.handle(text),
            Err(e) => error_line(
                None,
                &WireError {
                    code: ErrorCode::Parse,
                    key: None,
                    message: format!("the line is not UTF-8 text: {e}"),
                },
            ),
        }
    }

    /// The response line (no newline) to one request line: `{"id": …, "result": …}` or
    /// `{"id": …, "error": {"code", "key", "message"}}` (`id` echoed when the request had
    /// one).
    pub fn handle(&mut self, request: &str) -> String {
        let (id, outcome) = match parse_request(request) {
            Ok((id, op, params)) => {
                let outcome = self.serve(&op, params);
                (id, outcome)
            }
            Err((id, e)) => (id, Err(e)),
        };
        match outcome {
            Ok(result) => {
                let mut reply = Map::new();
                if let Some(id) = id {
                    reply.insert("id".into(), id);
                }
                reply.insert("result".into(), result);
                line(&Value::Object(reply))
            }
            Err(e) => error_line(id, &e),
        }
    }

    /// Drops the controller (after a failure that may have left it half-updated): the next
    /// requests need a `reset`.
    pub fn forget_controller(&mut self) {
        self.controller = None;
    }

    fn controller(&mut self, op: &str) -> Result<&mut Controller, WireError> {
        self.controller.as_mut().ok_or_else(|| WireError {
            code: ErrorCode::NotReady,
            key: None,
            message: format!("`{op}` needs a controller: send `reset` first"),
        })
    }

    /// Serves one parsed request.
    fn serve(&mut self, op: &str, params: Map<String, Value>) -> Result<Value, WireError> {
        match op {
            "hello" => {
                let NoParams {} = params_of(op, params)?;
                let info = ScenarioInfo::new(&self.scenario);
                to_value(&hello(&info))
            }
            "reset" => {
                let p: ResetParams = params_of(op, params)?;
                let seed = p.seed.unwrap_or(self.scenario.seed);
                self.controller = None;
                let ctl = Controller::new(&self.scenario, seed)?;
                self.now = 0.0;
                let status = StatusReply::new(&ctl, 0.0);
                self.controller = Some(ctl);
                to_value(&ResetReply { seed, status })
            }
            "act" => {
                let p: ActParams = params_of(op, params)?;
                let t = wire::time("t", p.t)?;
                let ctl = self.controller(op)?;
                let decision = ctl.act(t)?;
                self.now = t;
                to_value(&DecisionReply::from(decision))
            }
            "observe" => {
                let p: ObserveParams = params_of(op, params)?;
                let model = self.scenario.robot.model.clone();
                let dim_z = self.scenario.sensor.dim_z();
                let u = wire::control(model.as_ref(), &p.control)?;
                let readings = wire::readings(dim_z, &p.z, p.mask.as_deref())?;
                let ctl = self.controller(op)?;
                let observed = ctl.observe(&u, &readings)?;
                to_value(&ObservedReply::new(observed, ctl))
            }
            "observe_obstacles" => {
                let p: ObstaclesParams = params_of(op, params)?;
                let t = wire::time("t", p.t)?;
                let detections = wire::detections(&self.scenario, &p.detections)?;
                let ctl = self.controller(op)?;
                let events = ctl.observe_obstacles(t, &detections)?;
                let tracked_centres = ctl.tracked_centres();
                self.now = t;
                to_value(&ObstaclesReply {
                    events,
                    tracked_centres,
                })
            }
            "belief" => {
                let p: BeliefParams = params_of(op, params)?;
                if p.max == Some(0) {
                    return Err(WireError {
                        code: ErrorCode::InvalidInput,
                        key: Some("max".into()),
                        message: "must be at least 1 (omit it for every particle)".into(),
                    });
                }
                let ctl = self.controller(op)?;
                to_value(&BeliefReply::new(ctl, p.max))
            }
            "status" => {
                let p: StatusParams = params_of(op, params)?;
                let t = match p.t {
                    Some(t) => wire::time("t", t)?,
                    None => self.now,
                };
                let ctl = self.controller(op)?;
                to_value(&StatusReply::new(ctl, t))
            }
            other => Err(WireError {
                code: ErrorCode::UnknownRequest,
                key: Some("op".into()),
                message: format!(
                    "unknown request `{other}`; protocol version {PROTOCOL_VERSION} serves {}",
                    REQUESTS.join(", ")
                ),
            }),
        }
    }
}

fn hello(info: &ScenarioInfo) -> Hello<'_> {
    Hello {
        protocol: PROTOCOL,
        version: PROTOCOL_VERSION,
        slap: env!("CARGO_PKG_VERSION"),
        requests: REQUESTS,
        max_request_bytes: MAX_REQUEST_BYTES,
        scenario: info,
    }
}

/// A request line split into its `id` (any JSON value, echoed), `op` and the other fields;
/// on failure the error and whatever `id` could be read.
#[allow(clippy::type_complexity)] // (id, op, params) or (id, error)
fn parse_request(
    request: &str,
) -> Result<(Option<Value>, String, Map<String, Value>), (Option<Value>, WireError)> {
    let invalid = |key: Option<&str>, message: String| WireError {
        code: ErrorCode::InvalidRequest,
        key: key.map(str::to_string),
        message,
    };
    let value: Value = serde_json::from_str(request).map_err(|e| {
        (
            None,
            WireError {
                code: ErrorCode::Parse,
                key: None,
                message: format!("not a JSON value: {e}"),
            },
        )
    })?;
    let Value::Object(mut fields) = value else {
        return Err((
            None,
            invalid(
                None,
                format!(
                    "a request is a JSON object with an `op` (one of {}), got {}",
                    REQUESTS.join(", "),
                    kind(&value)
                ),
            ),
        ));
    };
    let id = fields.remove("id");
    match fields.remove("op") {
        Some(Value::String(op)) => Ok((id, op, fields)),
        Some(other) => Err((
            id,
            invalid(
                Some("op"),
                format!("must be a request name in quotes, got {}", kind(&other)),
            ),
        )),
        None => Err((
            id,
            invalid(
                Some("op"),
                format!(
                    "missing: say which request (one of {})",
                    REQUESTS.join(", ")
                ),
            ),
        )),
    }
}

/// The typed parameters of `op`, or an `invalid_request` error naming the key.
fn params_of<T: DeserializeOwned>(op: &str, params: Map<String, Value>) -> Result<T, WireError> {
    serde_path_to_error::deserialize(Value::Object(params)).map_err(|e| {
        let path = e.path().to_string();
        let message = e.inner().to_string();
        let field = message
            .strip_prefix("missing field `")
            .or_else(|| message.strip_prefix("unknown field `"))
            .and_then(|rest| rest.split('`').next());
        let key = match (path.as_str(), field) {
            (".", Some(f)) => Some(f.to_string()),
            (".", None) => None,
            (p, Some(f)) if message.starts_with("missing") => Some(format!("{p}.{f}")),
            (p, _) => Some(p.to_string()),
        };
        WireError {
            code: ErrorCode::InvalidRequest,
            key,
            message: format!("`{op}`: {message}"),
        }
    })
}

/// What kind of JSON value `v` is, for messages.
fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn to_value<T: Serialize>(v: &T) -> Result<Value, WireError> {
    serde_json::to_value(v).map_err(|e| WireError {
        code: ErrorCode::Failed,
        key: None,
        message: format!("the reply could not be written as JSON: {e}"),
    })
}

/// `v` as one line of JSON.
fn line(v: &Value) -> String {
    // A `Value` always serialises (its map keys are strings).
    serde_json::to_string(v).unwrap_or_else(|e| {
        format!(r#"{{"error":{{"code":"failed","message":"unwritable reply: {e}"}}}}"#)
    })
}

/// The error response line.
pub(super) fn error_line(id: Option<Value>, e: &WireError) -> String {
    let mut reply = Map::new();
    if let Some(id) = id {
        reply.insert("id".into(), id);
    }
    reply.insert(
        "error".into(),
        serde_json::to_value(e).unwrap_or(Value::Null),
    );
    line(&Value::Object(reply))
}
