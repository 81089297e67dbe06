//! `slap run --mcap`: the MCAP log read back with the `mcap` crate's reader — channels and
//! schemas, message counts per topic against the run record, timestamps equal to the step
//! times, and message bodies that follow the Foxglove layouts.
#![cfg(feature = "mcap")]

use serde_json::Value;
use slap::output::mcap::{LogHeader, McapLog, TOPICS};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// Every message of an MCAP file: (topic, schema name, log time, publish time, JSON body).
fn read_back(bytes: &[u8]) -> Vec<(String, String, u64, u64, Value)> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let schema = m.channel.schema.as_ref().unwrap();
            assert_eq!(schema.encoding, "jsonschema");
            assert_eq!(m.channel.message_encoding, "json");
            let body: Value = serde_json::from_slice(&m.data).unwrap();
            (
                m.channel.topic.clone(),
                schema.name.clone(),
                m.log_time,
                m.publish_time,
                body,
            )
        })
        .collect()
}

/// The ways `v` breaks the JSON Schema `schema` (the keywords the log's schemas use:
/// `type`, `properties`, `required`, `items`), with where.
fn violations(v: &Value, schema: &Value, at: &str, out: &mut Vec<String>) {
    let type_ok = |t: &str| match t {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "number" => v.is_number(),
        "integer" => v.is_u64() || v.is_i64(),
        "boolean" => v.is_boolean(),
        "null" => v.is_null(),
        _ => false,
    };
    let ok = match &schema["type"] {
        Value::String(t) => type_ok(t),
        Value::Array(ts) => ts.iter().any(|t| t.as_str().is_some_and(type_ok)),
        _ => true,
    };
    if !ok {
        out.push(format!("{at}: {v} is not of type {}", schema["type"]));
        return;
    }
    if let Some(required) = schema["required"].as_array() {
        for k in required.iter().filter_map(Value::as_str) {
            if v.get(k).is_none() {
                out.push(format!("{at}: missing `{k}`"));
            }
        }
    }
    if let (Some(props), Some(obj)) = (schema["properties"].as_object(), v.as_object()) {
        for (k, sub) in props {
            if let Some(x) = obj.get(k) {
                violations(x, sub, &format!("{at}.{k}"), out);
            }
        }
        for k in obj.keys().filter(|k| !props.contains_key(*k)) {
            out.push(format!("{at}: `{k}` is not in the schema"));
        }
    }
    if let (Some(items), Some(arr)) = (schema.get("items"), v.as_array()) {
        for (i, x) in arr.iter().enumerate() {
            violations(x, items, &format!("{at}[{i}]"), out);
        }
    }
}

/// Checks every message of `bytes` against the JSON Schema of its channel.
fn assert_messages_follow_their_schemas(bytes: &[u8]) {
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        let schema: Value =
            serde_json::from_slice(&m.channel.schema.as_ref().unwrap().data).unwrap();
        let body: Value = serde_json::from_slice(&m.data).unwrap();
        violations(&body, &schema, &m.channel.topic, &mut out);
    }
    assert!(
        out.is_empty(),
        "{} violations, first: {:?}",
        out.len(),
        &out[..out.len().min(5)]
    );
}

fn ns(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

#[test]
fn slap_run_mcap_writes_a_log_that_reads_back_with_the_run_counts_and_times() {
    let dir = crate::common::temp_dir("mcap");
    let log = dir.join("comparison.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_slap"))
        .args([
            "run",
            "scenarios/comparison.toml",
            "--seed",
            "2",
            "--force",
            "--out",
        ])
        .arg(&dir)
        .arg("--mcap")
        .arg(&log)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("comparison.mcap"));
    // A second run without --force refuses to overwrite the log.
    let again = Command::new(env!("CARGO_BIN_EXE_slap"))
        .args(["run", "scenarios/comparison.toml", "--out"])
        .arg(dir.join("other"))
        .arg("--mcap")
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(2));
    let run: Value = serde_json::from_slice(&std::fs::read(dir.join("run.json")).unwrap()).unwrap();
    let steps = run["steps"].as_array().unwrap();
    let bytes = std::fs::read(&log).unwrap();
    assert!(!dir.join("comparison.mcap.partial").exists());

    // Channels and schemas, from the summary section.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut channels: BTreeMap<String, String> = BTreeMap::new();
    for c in summary.channels.values() {
        channels.insert(c.topic.clone(), c.schema.as_ref().unwrap().name.clone());
    }
    let expected: BTreeMap<String, String> = [
        ("/truth/pose", "foxglove.PoseInFrame"),
        ("/estimate/pose", "foxglove.PoseInFrame"),
        ("/belief/particles", "foxglove.PointCloud"),
        ("/plan/path", "foxglove.PosesInFrame"),
        ("/status", "slap.StepStatus"),
        ("/events", "foxglove.Log"),
        ("/world/landmarks", "foxglove.SceneUpdate"),
        ("/world/goal", "foxglove.SceneUpdate"),
        ("/world/obstacles", "foxglove.SceneUpdate"),
    ]
    .iter()
    .map(|(t, s)| (t.to_string(), s.to_string()))
    .collect();
    assert_eq!(channels, expected);
    assert_eq!(TOPICS.len(), expected.len());
    for s in summary.schemas.values() {
        let schema: Value = serde_json::from_slice(&s.data).unwrap();
        assert_eq!(schema["title"], s.name.as_str());
        assert_eq!(schema["type"], "object");
    }
    let meta = &summary.metadata_indexes;
    assert_eq!(meta.len(), 1);
    let m = mcap::read::metadata(&bytes, &meta[0]).unwrap();
    assert_eq!(m.metadata["scenario"], "comparison");
    assert_eq!(m.metadata["seed"], "2");

    assert_messages_follow_their_schemas(&bytes);

    // Message counts against the run record.
    let messages = read_back(&bytes);
    let count = |topic: &str| messages.iter().filter(|m| m.0 == topic).count();
    let planned = steps.iter().filter(|s| !s["plan"].is_null()).count();
    let events: usize = steps
        .iter()
        .map(|s| s["events"].as_array().unwrap().len())
        .sum();
    assert_eq!(count("/truth/pose"), steps.len());
    assert_eq!(count("/estimate/pose"), steps.len());
    assert_eq!(count("/belief/particles"), steps.len());
    assert_eq!(count("/status"), steps.len());
    assert_eq!(count("/plan/path"), planned);
    assert!(planned > 0 && planned == steps.len() - 1);
    assert_eq!(count("/events"), events);
    assert_eq!(count("/world/landmarks"), 1);
    assert_eq!(count("/world/goal"), 1);
    assert_eq!(count("/world/obstacles"), 1); // static obstacles: drawn once
    let stats = summary.stats.unwrap();
    assert_eq!(stats.message_count as usize, messages.len());

    // Timestamps: the step times, in order, on every per-step topic; log = publish = stamp.
    let dt = run["dt"].as_f64().unwrap();
    let truth: Vec<&(String, String, u64, u64, Value)> =
        messages.iter().filter(|m| m.0 == "/truth/pose").collect();
    for (k, (m, s)) in truth.iter().zip(steps).enumerate() {
        let t = s["time"].as_f64().unwrap();
        assert_eq!(t, k as f64 * dt);
        assert_eq!(m.2, ns(t), "step {k}");
        assert_eq!(m.3, m.2);
        let stamp = &m.4["timestamp"];
        let stamped =
            stamp["sec"].as_u64().unwrap() * 1_000_000_000 + stamp["nsec"].as_u64().unwrap();
        assert_eq!(stamped, m.2);
        // The pose is the record's true state.
        let p = &m.4["pose"]["position"];
        assert_eq!(
            p["x"].as_f64().unwrap(),
            s["true_state"][0].as_f64().unwrap()
        );
        assert_eq!(
            p["y"].as_f64().unwrap(),
            s["true_state"][1].as_f64().unwrap()
        );
        assert_eq!(m.4["frame_id"], "world");
    }
    assert_eq!(stats.message_start_time, 0);
    assert_eq!(
        stats.message_end_time,
        ns(steps.last().unwrap()["time"].as_f64().unwrap())
    );
    let mut last = 0;
    for m in &messages {
        assert!(m.2 >= last, "log times go back: {} after {last}", m.2);
        last = m.2;
    }

    // Bodies: the particle cloud decodes to the record's particles; the path is the plan.
    let first_cloud = &messages
        .iter()
        .find(|m| m.0 == "/belief/particles")
        .unwrap()
        .4;
    assert_eq!(first_cloud["point_stride"], 16);
    let data = base64_decode(first_cloud["data"].as_str().unwrap());
    let particles = steps[0]["particles"].as_array().unwrap();
    assert_eq!(data.len(), 16 * particles.len());
    let x0 = f64::from_le_bytes(data[0..8].try_into().unwrap());
    let y0 = f64::from_le_bytes(data[8..16].try_into().unwrap());
    assert_eq!(
        [x0, y0],
        [
            particles[0][0].as_f64().unwrap(),
            particles[0][1].as_f64().unwrap()
        ]
    );
    let path = &messages.iter().find(|m| m.0 == "/plan/path").unwrap().4;
    let traj = steps[0]["plan"]["trajectory"].as_array().unwrap();
    assert_eq!(path["poses"].as_array().unwrap().len(), traj.len());
    let obstacles = &messages
        .iter()
        .find(|m| m.0 == "/world/obstacles")
        .unwrap()
        .4;
    let n_obstacles = run["world"]["obstacles"].as_array().unwrap().len();
    let n_ellipses = run["world"]["barrier_ellipses"].as_array().unwrap().len();
    assert_eq!(
        obstacles["entities"].as_array().unwrap().len(),
        n_obstacles + n_ellipses
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_dynamic_world_draws_its_obstacles_every_step() {
    let sc = slap::scenario::load(Path::new("scenarios/faults_tracking.toml")).unwrap();
    let mut log = McapLog::new(
        std::io::Cursor::new(Vec::new()),
        Path::new("<memory>"),
        LogHeader::new(&sc, 1),
    )
    .unwrap();
    let run = slap::sim::run_observed(&sc, 1, &mut log).unwrap();
    let (stats, buf) = log.finish().unwrap();
    assert_eq!(stats.steps, run.steps.len());
    assert_messages_follow_their_schemas(buf.get_ref());
    let messages = read_back(buf.get_ref());
    assert_eq!(messages.len() as u64, stats.messages);
    let scenes: Vec<_> = messages
        .iter()
        .filter(|m| m.0 == "/world/obstacles")
        .collect();
    assert_eq!(scenes.len(), run.steps.len()); // no map obstacle: none at time 0
    for (scene, s) in scenes.iter().zip(&run.steps) {
        assert_eq!(scene.2, ns(s.time));
        let present = s.obstacles.iter().filter(|p| !p.is_empty()).count();
        assert_eq!(scene.4["entities"].as_array().unwrap().len(), present);
    }
}

fn base64_decode(s: &str) -> Vec<u8> {
    let value = |c: u8| -> u32 {
        match c {
            b'A'..=b'Z' => (c - b'A') as u32,
            b'a'..=b'z' => (c - b'a' + 26) as u32,
            b'0'..=b'9' => (c - b'0' + 52) as u32,
            b'+' => 62,
            b'/' => 63,
            _ => panic!("not base64: {c}"),
        }
    };
    let mut out = Vec::new();
    for chunk in s.as_bytes().chunks(4) {
        let pad = chunk.iter().filter(|&&c| c == b'=').count();
        let mut n = 0u32;
        for &c in chunk {
            n = (n << 6) | if c == b'=' { 0 } else { value(c) };
        }
        let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&bytes[..3 - pad]);
    }
    out
}

/// The property names of each Foxglove message type the log uses, as Foxglove's published
/// JSON Schemas list them (foxglove/foxglove-sdk, `schemas/jsonschema/`, read at
/// ca8a1ce). Kept here, apart from the writer's schemas, so a renamed or missing field in
/// the log fails this test.
const FOXGLOVE_FIELDS: &[(&str, &[&str])] = &[
    ("foxglove.PoseInFrame", &["timestamp", "frame_id", "pose"]),
    ("foxglove.PosesInFrame", &["timestamp", "frame_id", "poses"]),
    (
        "foxglove.PointCloud",
        &[
            "timestamp",
            "frame_id",
            "pose",
            "point_stride",
            "fields",
            "data",
        ],
    ),
    ("foxglove.PackedElementField", &["name", "offset", "type"]),
    ("foxglove.Pose", &["position", "orientation"]),
    ("foxglove.Vector3", &["x", "y", "z"]),
    ("foxglove.Point3", &["x", "y", "z"]),
    ("foxglove.Quaternion", &["x", "y", "z", "w"]),
    ("foxglove.Color", &["r", "g", "b", "a"]),
    (
        "foxglove.Log",
        &["timestamp", "level", "message", "name", "file", "line"],
    ),
    ("foxglove.SceneUpdate", &["deletions", "entities"]),
    (
        "foxglove.SceneEntity",
        &[
            "timestamp",
            "frame_id",
            "id",
            "lifetime",
            "frame_locked",
            "metadata",
            "arrows",
            "cubes",
            "spheres",
            "cylinders",
            "lines",
            "triangles",
            "texts",
            "models",
        ],
    ),
    (
        "foxglove.LinePrimitive",
        &[
            "type",
            "pose",
            "thickness",
            "scale_invariant",
            "points",
            "color",
            "colors",
            "indices",
        ],
    ),
    ("foxglove.SpherePrimitive", &["pose", "size", "color"]),
    (
        "foxglove.TextPrimitive",
        &[
            "pose",
            "billboard",
            "font_size",
            "scale_invariant",
            "color",
            "text",
        ],
    ),
];

/// Every object schema titled `foxglove.*` inside `schema`, with its property names.
fn foxglove_objects(schema: &Value, out: &mut Vec<(String, Vec<String>)>) {
    match schema {
        Value::Object(map) => {
            if let (Some(title), Some(props)) = (
                map.get("title").and_then(Value::as_str),
                map.get("properties").and_then(Value::as_object),
            ) {
                if title.starts_with("foxglove.") {
                    out.push((title.to_string(), props.keys().cloned().collect()));
                }
            }
            map.values().for_each(|v| foxglove_objects(v, out));
        }
        Value::Array(items) => items.iter().for_each(|v| foxglove_objects(v, out)),
        _ => {}
    }
}

#[test]
fn the_schemas_of_the_log_have_foxgloves_field_names() {
    let sc = slap::scenario::load(Path::new("scenarios/faults_tracking.toml")).unwrap();
    let log = McapLog::new(
        std::io::Cursor::new(Vec::new()),
        Path::new("<memory>"),
        LogHeader::new(&sc, 1),
    )
    .unwrap();
    let (_, buf) = log.finish().unwrap();
    let summary = mcap::Summary::read(buf.get_ref()).unwrap().unwrap();
    let known: BTreeMap<&str, &[&str]> = FOXGLOVE_FIELDS.iter().copied().collect();
    let mut seen = std::collections::BTreeSet::new();
    for s in summary.schemas.values() {
        let schema: Value = serde_json::from_slice(&s.data).unwrap();
        let mut objects = Vec::new();
        foxglove_objects(&schema, &mut objects);
        if s.name.starts_with("foxglove.") {
            assert_eq!(objects.first().map(|o| o.0.as_str()), Some(s.name.as_str()));
        }
        for (title, mut fields) in objects {
            let mut expected: Vec<String> = known
                .get(title.as_str())
                .unwrap_or_else(|| panic!("{title} (in {}) is not a checked Foxglove type", s.name))
                .iter()
                .map(|f| f.to_string())
                .collect();
            fields.sort();
            expected.sort();
            assert_eq!(fields, expected, "fields of {title} in schema {}", s.name);
            seen.insert(title);
        }
    }
    // Every type of the table occurs in the log's schemas.
    let all: std::collections::BTreeSet<String> = known.keys().map(|k| k.to_string()).collect();
    assert_eq!(seen, all);
}
