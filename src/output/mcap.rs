//! The run as an MCAP log (<https://mcap.dev>) with Foxglove's message layouts, so Foxglove
//! Studio or Lichtblick replays it on a timeline (`docs/mcap.md`).
//!
//! [`McapLog`] is an [`Observer`]: it writes each step record as the simulation completes it,
//! so a long run streams to disk. Every message is JSON (`message_encoding = "json"`) with a
//! JSON Schema (`encoding = "jsonschema"`) named after the Foxglove type it follows; the
//! schemas here are written for the fields slap fills. Times are the step times `t·dt`
//! (nanoseconds from 0), as log time, publish time and each message's `timestamp`.
//!
//! | topic | schema | when |
//! |---|---|---|
//! | `/truth/pose` | `foxglove.PoseInFrame` | every step: the true state |
//! | `/estimate/pose` | `foxglove.PoseInFrame` | every step: the estimate `x̂_t` |
//! | `/belief/particles` | `foxglove.PointCloud` | every step: the particle picture (`x`, `y` as float64) |
//! | `/plan/path` | `foxglove.PosesInFrame` | every step that planned: the MAP trajectory |
//! | `/status` | `slap.StepStatus` | every step: goal probability, position variance, control, plan status and time, collision, filter ESS |
//! | `/events` | `foxglove.Log` | one message per event of a step |
//! | `/world/landmarks` | `foxglove.SceneUpdate` | at 0: a sphere and a label per landmark |
//! | `/world/goal` | `foxglove.SceneUpdate` | at 0: the goal circle |
//! | `/world/obstacles` | `foxglove.SceneUpdate` | at 0: polygons and barrier ellipses of the map obstacles; every step of a dynamic world: the true polygons and the tracked centres |
//!
//! Everything is in the frame `world` (m, the scenario's coordinates, `z = 0`); a heading
//! becomes a rotation about `z`.

use crate::sim::record::WorldRecord;
use crate::sim::{Observer, StepRecord};
use crate::{Error, Result};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

/// The frame every message is in.
pub const FRAME: &str = "world";

/// The topics of a log, in the order of the table above.
pub const TOPICS: &[&str] = &[
    "/truth/pose",
    "/estimate/pose",
    "/belief/particles",
    "/plan/path",
    "/status",
    "/events",
    "/world/landmarks",
    "/world/goal",
    "/world/obstacles",
];

/// What a log needs to know of the run before the first step.
#[derive(Debug, Clone, PartialEq)]
pub struct LogHeader {
    /// Scenario name.
    pub scenario: String,
    /// Seed of the run.
    pub seed: u64,
    /// Motion model name.
    pub model: String,
    /// Control period (s).
    pub dt: f64,
    /// Index of the heading in the state, if it has one.
    pub heading_index: Option<usize>,
    /// The static geometry.
    pub world: WorldRecord,
}

impl LogHeader {
    /// The header of a run of `scenario` with `seed`.
    pub fn new(scenario: &crate::scenario::Scenario, seed: u64) -> Self {
        Self {
            scenario: scenario.name.clone(),
            seed,
            model: scenario.robot.model.name().to_string(),
            dt: scenario.dt,
            heading_index: scenario.robot.model.heading_index(),
            world: crate::sim::world_record(scenario),
        }
    }
}

/// What a finished log holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogStats {
    /// Messages written.
    pub messages: u64,
    /// Step records written.
    pub steps: usize,
}

/// An MCAP log being written: one [`Observer`] of a simulation.
pub struct McapLog<W: Write + Seek> {
    writer: mcap::Writer<W>,
    path: PathBuf,
    header: LogHeader,
    channels: BTreeMap<&'static str, u16>,
    messages: u64,
    steps: usize,
    /// Whether obstacles are drawn per step (the run records them per step).
    per_step_obstacles: bool,
}

impl<W: Write + Seek> std::fmt::Debug for McapLog<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLog")
            .field("path", &self.path)
            .field("messages", &self.messages)
            .field("steps", &self.steps)
            .finish_non_exhaustive()
    }
}

/// An MCAP log written to a file under a temporary name and renamed by
/// [`McapFile::finish`], so no reader sees a half-written log.
pub struct McapFile {
    log: McapLog<BufWriter<File>>,
    temporary: PathBuf,
    path: PathBuf,
}

impl std::fmt::Debug for McapFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapFile")
            .field("path", &self.path)
            .field("log", &self.log)
            .finish()
    }
}

impl McapFile {
    /// Starts the log of the run described by `header` at `path` (written under a
    /// temporary name beside it until [`McapFile::finish`]; missing parent directories are
    /// created).
    ///
    /// # Errors
    /// [`Error::Io`] if the file cannot be created or written.
    pub fn create(path: &Path, header: LogHeader) -> Result<Self> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| Error::Io {
                path: dir.to_path_buf(),
                source,
            })?;
        }
        let mut name = path.file_name().unwrap_or_default().to_os_string();
        name.push(".partial");
        let temporary = path.with_file_name(name);
        let file = File::create(&temporary).map_err(|source| Error::Io {
            path: temporary.clone(),
            source,
        })?;
        match McapLog::new(BufWriter::new(file), path, header) {
            Ok(log) => Ok(Self {
                log,
                temporary,
                path: path.to_path_buf(),
            }),
            Err(e) => {
                let _ = std::fs::remove_file(&temporary);
                Err(e)
            }
        }
    }

    /// The log.
    pub fn log(&mut self) -> &mut McapLog<BufWriter<File>> {
        &mut self.log
    }

    /// Finishes the log and moves it to its path.
    ///
    /// # Errors
    /// [`Error::Io`] if the end of the file cannot be written or it cannot be renamed (the
    /// temporary file is removed).
    pub fn finish(self) -> Result<LogStats> {
        let result = self.log.finish().and_then(|(stats, mut file)| {
            file.flush().map_err(|source| Error::Io {
                path: self.temporary.clone(),
                source,
            })?;
            drop(file);
            std::fs::rename(&self.temporary, &self.path)
                .map(|()| stats)
                .map_err(|source| Error::Io {
                    path: self.path.clone(),
                    source,
                })
        });
        if result.is_err() {
            let _ = std::fs::remove_file(&self.temporary);
        }
        result
    }

    /// Gives up the log: the temporary file is removed.
    pub fn abandon(self) {
        drop(self.log);
        let _ = std::fs::remove_file(&self.temporary);
    }
}

impl Observer for McapFile {
    fn on_step(&mut self, record: &StepRecord) -> Result<()> {
        self.log.on_step(record)
    }
}

impl<W: Write + Seek> McapLog<W> {
    /// Starts a log of the run described by `header` in `writer`: schemas, channels, the
    /// run's metadata and the static scene. `path` names it in messages.
    ///
    /// # Errors
    /// [`Error::Io`] if writing fails.
    pub fn new(writer: W, path: &Path, header: LogHeader) -> Result<Self> {
        let io = io_error(path);
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Lz4))
            .profile("")
            .library(format!("slap {}", env!("CARGO_PKG_VERSION")));
        let mut writer = options.create(writer).map_err(&io)?;
        let mut channels = BTreeMap::new();
        for &(topic, schema) in &[
            ("/truth/pose", "foxglove.PoseInFrame"),
            ("/estimate/pose", "foxglove.PoseInFrame"),
            ("/belief/particles", "foxglove.PointCloud"),
            ("/plan/path", "foxglove.PosesInFrame"),
            ("/status", "slap.StepStatus"),
            ("/events", "foxglove.Log"),
            ("/world/landmarks", "foxglove.SceneUpdate"),
            ("/world/goal", "foxglove.SceneUpdate"),
            ("/world/obstacles", "foxglove.SceneUpdate"),
        ] {
            let data = serde_json::to_vec(&schema_of(schema)).map_err(|e| json_error(path, e))?;
            let schema_id = writer
                .add_schema(schema, "jsonschema", &data)
                .map_err(&io)?;
            let id = writer
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .map_err(&io)?;
            channels.insert(topic, id);
        }
        let metadata = mcap::records::Metadata {
            name: "slap.run".into(),
            metadata: BTreeMap::from([
                ("scenario".to_string(), header.scenario.clone()),
                ("seed".to_string(), header.seed.to_string()),
                ("model".to_string(), header.model.clone()),
                ("dt".to_string(), header.dt.to_string()),
                (
                    "slap_version".to_string(),
                    env!("CARGO_PKG_VERSION").to_string(),
                ),
            ]),
        };
        writer.write_metadata(&metadata).map_err(&io)?;
        let per_step_obstacles = header
            .world
            .obstacles
            .iter()
            .any(|o| !o.motion.is_static() || o.appears_at > 0.0);
        let mut log = Self {
            writer,
            path: path.to_path_buf(),
            header,
            channels,
            messages: 0,
            steps: 0,
            per_step_obstacles,
        };
        log.write_static_scene()?;
        Ok(log)
    }

    /// Writes the messages of one step record.
    ///
    /// # Errors
    /// [`Error::Io`] if writing fails.
    pub fn write_step(&mut self, rec: &StepRecord) -> Result<()> {
        let ns = nanos(rec.time);
        let stamp = stamp(ns);
        self.put(
            "/truth/pose",
            ns,
            &pose_in_frame(&stamp, &rec.true_state, self.header.heading_index),
        )?;
        self.put(
            "/estimate/pose",
            ns,
            &pose_in_frame(&stamp, &rec.estimate, self.header.heading_index),
        )?;
        self.put(
            "/belief/particles",
            ns,
            &point_cloud(&stamp, &rec.particles),
        )?;
        if let Some(plan) = &rec.plan {
            let poses: Vec<Value> = plan
                .trajectory
                .iter()
                .map(|x| pose(x, self.header.heading_index))
                .collect();
            self.put(
                "/plan/path",
                ns,
                &json!({"timestamp": stamp, "frame_id": FRAME, "poses": poses}),
            )?;
        }
        let status = json!({
            "timestamp": stamp,
            "step": rec.step,
            "goal_probability": rec.goal_probability,
            "position_variance": rec.position_variance,
            "control": rec.control,
            "plan_status": rec.plan.as_ref().map(|p| p.status),
            "plan_time_ms": rec.plan.as_ref().map(|p| p.plan_time_ms),
            "collision": rec.collision,
            "ess": rec.filter.map(|f| f.ess),
            "resampled": rec.filter.map(|f| f.resampled),
        });
        self.put("/status", ns, &status)?;
        for event in &rec.events {
            let level = if event.starts_with("fault") || event.contains("failed") {
                3 // WARNING
            } else {
                2 // INFO
            };
            let log = json!({
                "timestamp": stamp, "level": level, "message": event,
                "name": "slap", "file": "", "line": 0,
            });
            self.put("/events", ns, &log)?;
        }
        if self.per_step_obstacles && !rec.obstacles.is_empty() {
            let scene = self.moving_obstacles(&stamp, rec);
            self.put("/world/obstacles", ns, &scene)?;
        }
        self.steps += 1;
        Ok(())
    }

    /// Finishes the file (summary, indexes, footer); returns what it holds and the writer.
    ///
    /// # Errors
    /// [`Error::Io`] if writing fails.
    pub fn finish(mut self) -> Result<(LogStats, W)> {
        let io = io_error(&self.path);
        self.writer.finish().map_err(io)?;
        let stats = LogStats {
            messages: self.messages,
            steps: self.steps,
        };
        Ok((stats, self.writer.into_inner()))
    }

    fn put(&mut self, topic: &'static str, ns: u64, message: &Value) -> Result<()> {
        let io = io_error(&self.path);
        let data = serde_json::to_vec(message).map_err(|e| json_error(&self.path, e))?;
        let channel_id = self.channels.get(topic).copied().unwrap_or_default();
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: u32::try_from(self.messages).unwrap_or(u32::MAX),
            log_time: ns,
            publish_time: ns,
        };
        self.writer
            .write_to_known_channel(&header, &data)
            .map_err(io)?;
        self.messages += 1;
        Ok(())
    }

    /// Landmarks, goal and the map obstacles with their barrier ellipses, at time 0.
    fn write_static_scene(&mut self) -> Result<()> {
        let stamp = stamp(0);
        let world = self.header.world.clone();
        let landmarks: Vec<Value> = world
            .landmarks
            .iter()
            .enumerate()
            .map(|(j, l)| {
                let mut e = entity(&stamp, &format!("landmark/{j}"));
                e["spheres"] = json!([{
                    "pose": pose(&[l[0], l[1]], None),
                    "size": {"x": 0.08, "y": 0.08, "z": 0.08},
                    "color": color(MAGENTA),
                }]);
                e["texts"] = json!([text(&[l[0], l[1] + 0.12], &format!("L{j}"))]);
                e
            })
            .collect();
        self.put(
            "/world/landmarks",
            0,
            &json!({"deletions": [], "entities": landmarks}),
        )?;
        let r = world.goal_radius;
        let (gx, gy) = (
            world.goal.first().copied().unwrap_or_default(),
            world.goal.get(1).copied().unwrap_or_default(),
        );
        let circle: Vec<[f64; 2]> = (0..48)
            .map(|k| {
                let a = k as f64 / 48.0 * std::f64::consts::TAU;
                [gx + r * a.cos(), gy + r * a.sin()]
            })
            .collect();
        let mut goal = entity(&stamp, "goal");
        goal["lines"] = json!([line_loop(&circle, GREEN)]);
        goal["texts"] = json!([text(&[gx, gy + r + 0.1], "goal")]);
        self.put(
            "/world/goal",
            0,
            &json!({"deletions": [], "entities": [goal]}),
        )?;
        let mut entities = Vec::new();
        for o in world
            .obstacles
            .iter()
            .filter(|o| o.motion.is_static() && o.appears_at <= 0.0)
        {
            let mut e = entity(&stamp, &format!("obstacle/{}", o.name));
            e["lines"] = json!([line_loop(&o.polygon, GREY)]);
            entities.push(e);
        }
        for (i, b) in world.barrier_ellipses.iter().enumerate() {
            let mut e = entity(&stamp, &format!("barrier_ellipse/{i}"));
            e["lines"] = json!([line_loop(&b.outline(64), RED)]);
            entities.push(e);
        }
        if !entities.is_empty() {
            self.put(
                "/world/obstacles",
                0,
                &json!({"deletions": [], "entities": entities}),
            )?;
        }
        Ok(())
    }

    /// The obstacles that move or appear at a step: true polygons and tracked centres (the
    /// map obstacles were drawn once at time 0).
    fn moving_obstacles(&self, stamp: &Value, rec: &StepRecord) -> Value {
        let world = &self.header.world;
        let mut entities = Vec::new();
        for (i, (o, polygon)) in world.obstacles.iter().zip(&rec.obstacles).enumerate() {
            let is_map = o.motion.is_static() && o.appears_at <= 0.0;
            if is_map || polygon.is_empty() {
                continue;
            }
            let mut e = entity(stamp, &format!("obstacle/{}", o.name));
            e["lines"] = json!([line_loop(polygon, GREY)]);
            if let Some(Some(c)) = rec.tracked_centres.get(i) {
                e["spheres"] = json!([{
                    "pose": pose(&c[..], None),
                    "size": {"x": 0.06, "y": 0.06, "z": 0.06},
                    "color": color(ORANGE),
                }]);
            }
            entities.push(e);
        }
        json!({"deletions": [], "entities": entities})
    }
}

impl<W: Write + Seek> Observer for McapLog<W> {
    fn on_step(&mut self, record: &StepRecord) -> Result<()> {
        self.write_step(record)
    }
}

const GREY: [f64; 4] = [0.45, 0.45, 0.45, 1.0];
const RED: [f64; 4] = [0.85, 0.2, 0.2, 0.8];
const GREEN: [f64; 4] = [0.1, 0.65, 0.3, 1.0];
const MAGENTA: [f64; 4] = [0.75, 0.2, 0.75, 1.0];
const ORANGE: [f64; 4] = [0.95, 0.55, 0.1, 1.0];

fn io_error(path: &Path) -> impl Fn(mcap::McapError) -> Error + '_ {
    move |e| Error::Io {
        path: path.to_path_buf(),
        source: match e {
            mcap::McapError::Io(source) => source,
            other => std::io::Error::other(other.to_string()),
        },
    }
}

fn json_error(path: &Path, e: serde_json::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    }
}

/// `t` (s, not negative) in nanoseconds.
fn nanos(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

/// A Foxglove `time`.
fn stamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn color(c: [f64; 4]) -> Value {
    json!({"r": c[0], "g": c[1], "b": c[2], "a": c[3]})
}

/// A `foxglove.Pose` at the planar position of `x`, rotated by its heading.
fn pose(x: &[f64], heading_index: Option<usize>) -> Value {
    let yaw = heading_index.and_then(|i| x.get(i)).copied().unwrap_or(0.0);
    let (s, c) = (0.5 * yaw).sin_cos();
    json!({
        "position": {"x": x.first().copied().unwrap_or(0.0), "y": x.get(1).copied().unwrap_or(0.0), "z": 0.0},
        "orientation": {"x": 0.0, "y": 0.0, "z": s, "w": c},
    })
}

fn pose_in_frame(stamp: &Value, x: &[f64], heading_index: Option<usize>) -> Value {
    json!({"timestamp": stamp, "frame_id": FRAME, "pose": pose(x, heading_index)})
}

/// A `foxglove.PointCloud` of the planar positions of `states`: fields `x`, `y` as
/// little-endian float64 (16 bytes a point), base64 as Foxglove's JSON encoding has bytes.
fn point_cloud(stamp: &Value, states: &[Vec<f64>]) -> Value {
    use base64::Engine;
    let mut bytes = Vec::with_capacity(16 * states.len());
    for s in states {
        bytes.extend_from_slice(&s.first().copied().unwrap_or(0.0).to_le_bytes());
        bytes.extend_from_slice(&s.get(1).copied().unwrap_or(0.0).to_le_bytes());
    }
    json!({
        "timestamp": stamp,
        "frame_id": FRAME,
        "pose": pose(&[0.0, 0.0], None),
        "point_stride": 16,
        "fields": [
            {"name": "x", "offset": 0, "type": 8},
            {"name": "y", "offset": 8, "type": 8},
        ],
        "data": base64::engine::general_purpose::STANDARD.encode(&bytes),
    })
}

/// A `foxglove.SceneEntity` without primitives (they are set by the caller), kept until
/// replaced.
fn entity(stamp: &Value, id: &str) -> Value {
    json!({
        "timestamp": stamp, "frame_id": FRAME, "id": id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": false, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": [],
    })
}

/// A closed `foxglove.LinePrimitive` through `points`.
fn line_loop(points: &[[f64; 2]], c: [f64; 4]) -> Value {
    let points: Vec<Value> = points
        .iter()
        .map(|p| json!({"x": p[0], "y": p[1], "z": 0.0}))
        .collect();
    json!({
        "type": 1, // LINE_LOOP
        "pose": pose(&[0.0, 0.0], None),
        "thickness": 2.0,
        "scale_invariant": true,
        "points": points,
        "color": color(c),
        "colors": [],
        "indices": [],
    })
}

/// A `foxglove.TextPrimitive` facing the camera.
fn text(at: &[f64], label: &str) -> Value {
    json!({
        "pose": pose(at, None),
        "billboard": true,
        "font_size": 14.0,
        "scale_invariant": true,
        "color": color([0.1, 0.1, 0.1, 1.0]),
        "text": label,
    })
}

// JSON Schemas of the messages above, written for the fields slap fills. Each is titled
// with the Foxglove type whose layout it follows (how Foxglove recognises a message).

fn number() -> Value {
    json!({"type": "number"})
}
fn integer() -> Value {
    json!({"type": "integer"})
}
fn string() -> Value {
    json!({"type": "string"})
}
fn boolean() -> Value {
    json!({"type": "boolean"})
}
fn object(title: &str, fields: &[(&str, Value)]) -> Value {
    let properties: serde_json::Map<String, Value> = fields
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    let required: Vec<&str> = fields.iter().map(|(k, _)| *k).collect();
    json!({"title": title, "type": "object", "properties": properties, "required": required})
}
fn array(items: Value) -> Value {
    json!({"type": "array", "items": items})
}
fn time() -> Value {
    object("time", &[("sec", integer()), ("nsec", integer())])
}
fn vector3(title: &str) -> Value {
    object(title, &[("x", number()), ("y", number()), ("z", number())])
}
fn pose_schema() -> Value {
    let quaternion = object(
        "foxglove.Quaternion",
        &[
            ("x", number()),
            ("y", number()),
            ("z", number()),
            ("w", number()),
        ],
    );
    object(
        "foxglove.Pose",
        &[
            ("position", vector3("foxglove.Vector3")),
            ("orientation", quaternion),
        ],
    )
}
fn color_schema() -> Value {
    object(
        "foxglove.Color",
        &[
            ("r", number()),
            ("g", number()),
            ("b", number()),
            ("a", number()),
        ],
    )
}

/// The JSON Schema of the messages of schema `name`.
fn schema_of(name: &str) -> Value {
    let stamped = |fields: &[(&str, Value)]| {
        let mut all = vec![("timestamp", time()), ("frame_id", string())];
        all.extend(fields.iter().cloned());
        object(name, &all)
    };
    match name {
        "foxglove.PoseInFrame" => stamped(&[("pose", pose_schema())]),
        "foxglove.PosesInFrame" => stamped(&[("poses", array(pose_schema()))]),
        "foxglove.PointCloud" => {
            let field = object(
                "foxglove.PackedElementField",
                &[
                    ("name", string()),
                    ("offset", integer()),
                    ("type", integer()),
                ],
            );
            let mut s = stamped(&[
                ("pose", pose_schema()),
                ("point_stride", integer()),
                ("fields", array(field)),
                ("data", string()),
            ]);
            s["properties"]["data"]["contentEncoding"] = json!("base64");
            s
        }
        "foxglove.Log" => object(
            name,
            &[
                ("timestamp", time()),
                ("level", integer()),
                ("message", string()),
                ("name", string()),
                ("file", string()),
                ("line", integer()),
            ],
        ),
        "foxglove.SceneUpdate" => {
            let line = object(
                "foxglove.LinePrimitive",
                &[
                    ("type", integer()),
                    ("pose", pose_schema()),
                    ("thickness", number()),
                    ("scale_invariant", boolean()),
                    ("points", array(vector3("foxglove.Point3"))),
                    ("color", color_schema()),
                    ("colors", array(color_schema())),
                    ("indices", array(integer())),
                ],
            );
            let sphere = object(
                "foxglove.SpherePrimitive",
                &[
                    ("pose", pose_schema()),
                    ("size", vector3("foxglove.Vector3")),
                    ("color", color_schema()),
                ],
            );
            let text = object(
                "foxglove.TextPrimitive",
                &[
                    ("pose", pose_schema()),
                    ("billboard", boolean()),
                    ("font_size", number()),
                    ("scale_invariant", boolean()),
                    ("color", color_schema()),
                    ("text", string()),
                ],
            );
            let duration = object("duration", &[("sec", integer()), ("nsec", integer())]);
            let any = json!({});
            let entity = object(
                "foxglove.SceneEntity",
                &[
                    ("timestamp", time()),
                    ("frame_id", string()),
                    ("id", string()),
                    ("lifetime", duration),
                    ("frame_locked", boolean()),
                    ("metadata", array(any.clone())),
                    ("arrows", array(any.clone())),
                    ("cubes", array(any.clone())),
                    ("spheres", array(sphere)),
                    ("cylinders", array(any.clone())),
                    ("lines", array(line)),
                    ("triangles", array(any.clone())),
                    ("texts", array(text)),
                    ("models", array(any.clone())),
                ],
            );
            object(
                name,
                &[("deletions", array(any)), ("entities", array(entity))],
            )
        }
        // slap's own: one row of the step's scalars, for Foxglove's Plot and Raw Message
        // panels.
        _ => {
            let nullable = |t: &str| json!({"type": [t, "null"]});
            object(
                name,
                &[
                    ("timestamp", time()),
                    ("step", integer()),
                    ("goal_probability", number()),
                    ("position_variance", nullable("number")),
                    (
                        "control",
                        json!({"type": ["array", "null"], "items": number()}),
                    ),
                    ("plan_status", nullable("string")),
                    ("plan_time_ms", nullable("number")),
                    ("collision", boolean()),
                    ("ess", nullable("number")),
                    ("resampled", nullable("boolean")),
                ],
            )
        }
    }
}
