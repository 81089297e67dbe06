//! `slap serve` end to end: a client process plays the environment (the simulated world of
//! `slap::sim::Environment`) and drives the controller through the JSON-lines protocol of
//! docs/protocol.md. The loop reaches the goal, gives the trajectory of `slap run` bit for
//! bit (the protocol carries every f64 exactly), and malformed lines get error responses
//! while the process keeps serving.

use serde_json::{json, Value};
use slap::sim::Environment;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

struct Client {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    hello: Value,
}

impl Client {
    fn start(scenario: &str) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_slap"))
            .args(["serve", scenario])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stdin = child.stdin.take().unwrap();
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        stdout.read_line(&mut line).unwrap();
        let hello: Value = serde_json::from_str(&line).unwrap();
        Self {
            child,
            stdin,
            stdout,
            hello,
        }
    }

    /// Sends raw bytes as one line and returns the response line.
    fn raw(&mut self, bytes: &[u8]) -> Value {
        self.stdin.write_all(bytes).unwrap();
        self.stdin.write_all(b"\n").unwrap();
        self.stdin.flush().unwrap();
        let mut line = String::new();
        let n = self.stdout.read_line(&mut line).unwrap();
        assert!(n > 0, "slap serve closed its output");
        serde_json::from_str(&line).unwrap()
    }

    fn send(&mut self, request: &Value) -> Value {
        self.raw(request.to_string().as_bytes())
    }

    /// The result of a request that must succeed.
    fn ok(&mut self, request: Value) -> Value {
        let reply = self.send(&request);
        assert!(reply.get("error").is_none(), "{request} -> {reply}");
        reply["result"].clone()
    }

    fn finish(mut self) {
        drop(self.stdin);
        let status = self.child.wait().unwrap();
        assert!(status.success(), "slap serve exited with {status}");
        let mut rest = String::new();
        std::io::Read::read_to_string(&mut self.stdout, &mut rest).unwrap();
        assert!(rest.is_empty(), "unexpected output at the end: {rest}");
    }
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// The closed loop of tests/integration/controller.rs with the controller behind `slap serve`: returns
/// the true states and the controls.
fn served_loop(path: &str, seed: u64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let sc = slap::scenario::load(Path::new(path)).unwrap();
    let mut client = Client::start(path);
    assert_eq!(client.hello["hello"]["version"], 1);
    let reset = client.ok(json!({"id": 0, "op": "reset", "seed": seed}));
    assert_eq!(reset["seed"], seed);
    let mut env = Environment::new(&sc, seed).unwrap();
    let (mut states, mut controls) = (vec![], vec![]);
    for t in 0.. {
        let now = t as f64 * sc.dt;
        let mut events = Vec::new();
        states.push(env.state().to_vec());
        if sc.world.is_dynamic() {
            let detections: Vec<Value> = env
                .detect_obstacles(t, now, &mut events)
                .iter()
                .map(|d| match d {
                    Some(m) => json!({"centre": m.centre, "angle": m.angle}),
                    None => Value::Null,
                })
                .collect();
            client.ok(json!({"op": "observe_obstacles", "t": now, "detections": detections}));
        }
        let status = client.ok(json!({"op": "status", "t": now}));
        if status["status"]["kind"] == "reached" || t >= sc.max_steps {
            break;
        }
        let decision = client.ok(json!({"id": t, "op": "act", "t": now}));
        let u = numbers(&decision["control"]);
        env.apply(t, &u).unwrap();
        env.kidnap(t, &mut events);
        let readings = env.sense(t, &mut events).unwrap();
        client.ok(json!({
            "op": "observe",
            "control": u,
            "z": readings.z,
            "mask": readings.mask,
        }));
        controls.push(u);
    }
    client.finish();
    (states, controls)
}

#[test]
fn a_loop_through_slap_serve_is_slap_run_bit_for_bit() {
    // Static obstacles with homotopy classes; moving obstacles with a track-loss fault of
    // the environment; no obstacles.
    for path in [
        "scenarios/convex.toml",
        "scenarios/comparison.toml",
        "scenarios/faults_tracking.toml",
    ] {
        let sc = slap::scenario::load(Path::new(path)).unwrap();
        let seed = 2;
        let run = slap::sim::run(&sc, seed).unwrap();
        let (states, controls) = served_loop(path, seed);
        let run_states: Vec<Vec<f64>> = run.steps.iter().map(|s| s.true_state.clone()).collect();
        let run_controls: Vec<Vec<f64>> =
            run.steps.iter().filter_map(|s| s.control.clone()).collect();
        assert_eq!(states, run_states, "{path}");
        assert_eq!(controls, run_controls, "{path}");
        if path.ends_with("convex.toml") {
            assert!(run.summary.success, "{path}: {:?}", run.summary.stop_reason);
            let last = states.last().unwrap();
            let d = (last[0] - sc.goal.state[0]).hypot(last[1] - sc.goal.state[1]);
            assert!(d <= sc.goal.radius, "{path}: {d} m from the goal");
        }
    }
}

#[test]
fn malformed_requests_get_error_responses_and_the_process_keeps_serving() {
    let mut client = Client::start("scenarios/appear.toml");
    let dim_z = client.hello["hello"]["scenario"]["sensor"]["dim_z"]
        .as_u64()
        .unwrap() as usize;
    let n_obstacles = client.hello["hello"]["scenario"]["obstacles"]
        .as_array()
        .unwrap()
        .len();
    let good_z = vec![1.0; dim_z];
    // Before `reset`: no controller.
    let early = client.raw(br#"{"id": "a", "op": "act", "t": 0}"#);
    assert_eq!(early["error"]["code"], "not_ready", "{early}");
    assert_eq!(early["id"], "a");
    client.ok(json!({"op": "reset", "seed": 3}));
    let long = format!(r#"{{"op": "status", "pad": "{}"}}"#, "x".repeat(1 << 21));
    let z_text =
        |v: &str| format!(r#"{{"op": "observe", "control": [0, 0], "z": [{v}, 1, 1, 1]}}"#);
    let cases: Vec<(Vec<u8>, &str, Option<&str>)> = vec![
        (b"this is not json".to_vec(), "parse", None),
        (b"{\"op\": \"act\", \"t\": 0".to_vec(), "parse", None),
        (vec![0xff, 0xfe, b'{', b'}'], "parse", None),
        (b"[1, 2, 3]".to_vec(), "invalid_request", None),
        (b"{\"t\": 0}".to_vec(), "invalid_request", Some("op")),
        (b"{\"op\": 7}".to_vec(), "invalid_request", Some("op")),
        (
            b"{\"op\": \"teleport\"}".to_vec(),
            "unknown_request",
            Some("op"),
        ),
        (b"{\"op\": \"act\"}".to_vec(), "invalid_request", Some("t")),
        (
            b"{\"op\": \"act\", \"t\": \"now\"}".to_vec(),
            "invalid_request",
            Some("t"),
        ),
        (
            b"{\"op\": \"act\", \"t\": -1}".to_vec(),
            "invalid_input",
            Some("t"),
        ),
        (
            b"{\"op\": \"act\", \"t\": 0, \"speed\": 2}".to_vec(),
            "invalid_request",
            Some("speed"),
        ),
        (z_text("NaN").into_bytes(), "parse", None),
        (z_text("Infinity").into_bytes(), "parse", None),
        (z_text("1e999").into_bytes(), "parse", None),
        (
            z_text("\"far\"").into_bytes(),
            "invalid_request",
            Some("z[0]"),
        ),
        (
            json!({"op": "observe", "control": [0.0, 0.0], "z": [1.0]})
                .to_string()
                .into_bytes(),
            "invalid_input",
            Some("z"),
        ),
        (
            json!({"op": "observe", "control": [0.0], "z": good_z})
                .to_string()
                .into_bytes(),
            "invalid_input",
            Some("control"),
        ),
        (
            json!({"op": "observe", "control": [0.0, 0.0], "z": good_z, "mask": [true]})
                .to_string()
                .into_bytes(),
            "invalid_input",
            Some("mask"),
        ),
        (
            json!({"op": "observe", "z": good_z})
                .to_string()
                .into_bytes(),
            "invalid_request",
            Some("control"),
        ),
        (
            json!({"op": "observe_obstacles", "t": 0.0, "detections": []})
                .to_string()
                .into_bytes(),
            "invalid_input",
            Some("detections"),
        ),
        (
            json!({"op": "observe_obstacles", "t": 0.0,
                   "detections": vec![json!({"centre": [1.0]}); n_obstacles]})
            .to_string()
            .into_bytes(),
            "invalid_request",
            Some("detections[0].centre"),
        ),
        (
            b"{\"op\": \"belief\", \"max\": 0}".to_vec(),
            "invalid_input",
            Some("max"),
        ),
        (
            b"{\"op\": \"belief\", \"max\": -4}".to_vec(),
            "invalid_request",
            Some("max"),
        ),
        (
            b"{\"op\": \"reset\", \"seed\": 1.5}".to_vec(),
            "invalid_request",
            Some("seed"),
        ),
        (long.into_bytes(), "too_large", None),
    ];
    assert!(cases.len() >= 10);
    for (i, (line, code, key)) in cases.iter().enumerate() {
        let reply = client.raw(line);
        let shown = String::from_utf8_lossy(&line[..line.len().min(120)]).to_string();
        assert_eq!(
            reply["error"]["code"], *code,
            "case {i}: {shown} -> {reply}"
        );
        if let Some(key) = key {
            assert_eq!(reply["error"]["key"], *key, "case {i}: {shown} -> {reply}");
        }
        assert!(reply["error"]["message"]
            .as_str()
            .is_some_and(|m| !m.is_empty()));
        // Still serving, and the controller is unharmed.
        let status = client.ok(json!({"op": "status"}));
        assert_eq!(status["status"]["kind"], "running", "case {i}");
    }
    // Blank lines are skipped without a response; the next request is answered.
    client.stdin.write_all(b"\n   \n").unwrap();
    let decision = client.ok(json!({"id": 99, "op": "act", "t": 0.0}));
    assert_eq!(decision["control"].as_array().unwrap().len(), 2);
    client.finish();
}
