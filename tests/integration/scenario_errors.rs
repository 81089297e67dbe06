//! Every malformed scenario gives one clear [`Error::Scenario`] naming the file and the dotted
//! key (or [`Error::Io`] for a missing file), never a panic.
//!
//! Each case edits the text of a shipped scenario (`scenarios/convex.toml` or, for the
//! mecanum keys, `scenarios/youbot_convex.toml`) and states the key the error must name and a
//! fragment its message must contain. The edit helpers panic when the text they edit is not
//! there, so a change to the shipped files cannot silently turn a case into a no-op.

use slap::scenario::{self, MAX_HORIZON, MAX_LANDMARKS, MAX_PARTICLES, MAX_STEPS};
use slap::Error;
use std::path::{Path, PathBuf};

use crate::common;
use common::temp_dir;

const CONVEX: &str = include_str!("../../scenarios/convex.toml");
const YOUBOT: &str = include_str!("../../scenarios/youbot_convex.toml");

/// A section of a scenario file: the top level (before the first header) or the `n`-th
/// occurrence of a header line.
#[derive(Clone, Copy)]
enum Sec {
    Top,
    T(&'static str),
    Nth(&'static str, usize),
}

fn is_header(line: &str) -> bool {
    line.trim_start().starts_with('[')
}

/// Line range `[first key line, next header)` of `sec`, and the header's line index.
fn section(lines: &[&str], sec: Sec) -> (Option<usize>, usize, usize) {
    let (header, nth) = match sec {
        Sec::Top => {
            let end = lines
                .iter()
                .position(|l| is_header(l))
                .unwrap_or(lines.len());
            return (None, 0, end);
        }
        Sec::T(h) => (h, 0),
        Sec::Nth(h, n) => (h, n),
    };
    let h = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.trim() == header)
        .nth(nth)
        .map(|(i, _)| i)
        .unwrap_or_else(|| panic!("no header {header} #{nth}"));
    let end = lines[h + 1..]
        .iter()
        .position(|l| is_header(l))
        .map_or(lines.len(), |p| h + 1 + p);
    (Some(h), h + 1, end)
}

fn key_line(lines: &[&str], sec: Sec, key: &str) -> usize {
    let (_, a, b) = section(lines, sec);
    (a..b)
        .find(|&i| {
            let l = lines[i].trim_start();
            l.strip_prefix(key)
                .is_some_and(|r| r.trim_start().starts_with('='))
        })
        .unwrap_or_else(|| panic!("key {key} not found in its section"))
}

fn join(lines: Vec<String>) -> String {
    let mut s = lines.join("\n");
    s.push('\n');
    s
}

/// Sets `key = value` in `sec` (the key must already be there).
fn set(text: &str, sec: Sec, key: &str, value: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let i = key_line(&lines, sec, key);
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    out[i] = format!("{key} = {value}");
    join(out)
}

/// Removes `key` from `sec`.
fn del(text: &str, sec: Sec, key: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let i = key_line(&lines, sec, key);
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    out.remove(i);
    join(out)
}

/// Adds `line` at the end of `sec`.
fn add(text: &str, sec: Sec, line: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let (_, _, end) = section(&lines, sec);
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    out.insert(end, line.to_string());
    join(out)
}

/// Removes the header of `sec` and all its keys.
fn del_section(text: &str, sec: Sec) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let (h, _, end) = section(&lines, sec);
    let start = h.expect("not the top level");
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    out.drain(start..end);
    join(out)
}

/// Replaces the only occurrence of `from`.
fn rep(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "`{from}` must occur once");
    text.replacen(from, to, 1)
}

/// Appends text at the end of the file.
fn append(text: &str, more: &str) -> String {
    format!("{text}\n{more}\n")
}

struct Case {
    label: String,
    text: String,
    key: String,
    message: &'static str,
}

#[derive(Default)]
struct Cases(Vec<Case>);

impl Cases {
    fn push(&mut self, label: &str, text: String, key: &str, message: &'static str) {
        self.0.push(Case {
            label: label.to_string(),
            text,
            key: key.to_string(),
            message,
        });
    }
}

const ROBOT: Sec = Sec::T("[robot]");
const BELIEF: Sec = Sec::T("[belief]");
const C0: Sec = Sec::Nth("[[belief.initial]]", 0);
const C1: Sec = Sec::Nth("[[belief.initial]]", 1);
const GOAL: Sec = Sec::T("[goal]");
const SENSOR: Sec = Sec::T("[sensor]");
const L0: Sec = Sec::Nth("[[landmarks]]", 0);
const L1: Sec = Sec::Nth("[[landmarks]]", 1);
const PLANNER: Sec = Sec::T("[planner]");

fn missing_keys(c: &mut Cases) {
    let m = "missing";
    for key in ["name", "dt", "max_steps"] {
        c.push(
            &format!("missing {key}"),
            del(CONVEX, Sec::Top, key),
            key,
            m,
        );
    }
    for key in ["model", "start", "process_noise", "u_max"] {
        c.push(
            &format!("missing robot.{key}"),
            del(CONVEX, ROBOT, key),
            &format!("robot.{key}"),
            m,
        );
    }
    c.push(
        "missing belief.particles",
        del(CONVEX, BELIEF, "particles"),
        "belief.particles",
        m,
    );
    c.push(
        "missing belief.initial",
        del_section(&del_section(CONVEX, C1), C0),
        "belief.initial",
        m,
    );
    c.push(
        "missing belief.initial[0].mean",
        del(CONVEX, C0, "mean"),
        "belief.initial[0].mean",
        m,
    );
    c.push(
        "missing belief.initial[1].std",
        del(CONVEX, C1, "std"),
        "belief.initial[1].std",
        m,
    );
    c.push(
        "missing uniform high",
        add(
            &del(&del(CONVEX, C0, "mean"), C0, "std"),
            C0,
            "kind = \"uniform\"\nlow = [-0.1, -0.1]",
        ),
        "belief.initial[0].high",
        m,
    );
    c.push(
        "missing uniform low",
        add(
            &del(&del(CONVEX, C1, "mean"), C1, "std"),
            C1,
            "kind = \"uniform\"\nhigh = [0.1, 0.1]",
        ),
        "belief.initial[1].low",
        m,
    );
    for key in ["state", "radius", "probability"] {
        c.push(
            &format!("missing goal.{key}"),
            del(CONVEX, GOAL, key),
            &format!("goal.{key}"),
            m,
        );
    }
    for key in ["range", "bearing"] {
        c.push(
            &format!("missing sensor.{key}"),
            del(CONVEX, SENSOR, key),
            &format!("sensor.{key}"),
            m,
        );
    }
    c.push(
        "missing sensor.range.kappa",
        rep(
            CONVEX,
            "range = { sigma0 = 0.01, kappa = 0.05 }",
            "range = { sigma0 = 0.01 }",
        ),
        "sensor.range.kappa",
        m,
    );
    c.push(
        "missing sensor.bearing.sigma0",
        rep(
            CONVEX,
            "bearing = { sigma0 = 0.01, kappa = 0.05 }",
            "bearing = { kappa = 0.05 }",
        ),
        "sensor.bearing.sigma0",
        m,
    );
    c.push(
        "missing landmarks[0].position",
        del(CONVEX, L0, "position"),
        "landmarks[0].position",
        m,
    );
    for key in ["horizon", "info_weight"] {
        c.push(
            &format!("missing planner.{key}"),
            del(CONVEX, PLANNER, key),
            &format!("planner.{key}"),
            m,
        );
    }
    for (sec, key) in [
        (ROBOT, "robot"),
        (BELIEF, "belief"),
        (GOAL, "goal"),
        (SENSOR, "sensor"),
        (PLANNER, "planner"),
    ] {
        let text = if key == "belief" {
            // The [[belief.initial]] tables alone would still define `belief`.
            del_section(&del_section(&del_section(CONVEX, C1), C0), sec)
        } else {
            del_section(CONVEX, sec)
        };
        c.push(&format!("missing [{key}]"), text, key, m);
    }
    c.push(
        "mecanum: missing robot.omega_max",
        del(YOUBOT, ROBOT, "omega_max"),
        "robot.omega_max",
        m,
    );
    c.push(
        "missing obstacles[0].polygon",
        append(CONVEX, "[[obstacles]]\nname = \"box\""),
        "obstacles[0].polygon",
        m,
    );
}

fn wrong_types(c: &mut Cases) {
    let t = "invalid type";
    fn s(
        label: &str,
        sec: Sec,
        key: &str,
        value: &str,
        dotted: &'static str,
    ) -> (String, String, &'static str) {
        (label.to_string(), set(CONVEX, sec, key, value), dotted)
    }
    let list = [
        s("name number", Sec::Top, "name", "3", "name"),
        s("dt string", Sec::Top, "dt", "\"0.1\"", "dt"),
        s("dt list", Sec::Top, "dt", "[0.1]", "dt"),
        s("dt bool", Sec::Top, "dt", "true", "dt"),
        s("seed string", Sec::Top, "seed", "\"one\"", "seed"),
        s("max_steps float", Sec::Top, "max_steps", "1.5", "max_steps"),
        s(
            "max_steps string",
            Sec::Top,
            "max_steps",
            "\"300\"",
            "max_steps",
        ),
        s("robot.model number", ROBOT, "model", "3", "robot.model"),
        s("robot.start number", ROBOT, "start", "1.0", "robot.start"),
        s(
            "robot.start string entry",
            ROBOT,
            "start",
            "[0.0, \"x\"]",
            "robot.start[1]",
        ),
        s(
            "robot.start table",
            ROBOT,
            "start",
            "{ x = 0.0, y = 0.0 }",
            "robot.start",
        ),
        s("robot.u_max list", ROBOT, "u_max", "[1.0]", "robot.u_max"),
        s(
            "robot.u_max string",
            ROBOT,
            "u_max",
            "\"fast\"",
            "robot.u_max",
        ),
        s(
            "belief.particles string",
            BELIEF,
            "particles",
            "\"many\"",
            "belief.particles",
        ),
        s(
            "belief.particles float",
            BELIEF,
            "particles",
            "5.5",
            "belief.particles",
        ),
        s(
            "belief.initial[1].weight string",
            C1,
            "weight",
            "\"half\"",
            "belief.initial[1].weight",
        ),
        s(
            "belief.initial[0].mean number",
            C0,
            "mean",
            "0.0",
            "belief.initial[0].mean",
        ),
        s(
            "belief.initial[1].std table",
            C1,
            "std",
            "{ x = 0.1 }",
            "belief.initial[1].std",
        ),
        s(
            "goal.state table",
            GOAL,
            "state",
            "{ x = 2.0, y = 2.0 }",
            "goal.state",
        ),
        s("goal.radius list", GOAL, "radius", "[0.1]", "goal.radius"),
        s(
            "goal.probability string",
            GOAL,
            "probability",
            "\"high\"",
            "goal.probability",
        ),
        s(
            "sensor.range number",
            SENSOR,
            "range",
            "0.01",
            "sensor.range",
        ),
        s(
            "sensor.bearing string",
            SENSOR,
            "bearing",
            "\"low\"",
            "sensor.bearing",
        ),
        s(
            "landmarks[1].position number",
            L1,
            "position",
            "1.8",
            "landmarks[1].position",
        ),
        s(
            "planner.horizon float",
            PLANNER,
            "horizon",
            "40.0",
            "planner.horizon",
        ),
        s(
            "planner.horizon string",
            PLANNER,
            "horizon",
            "\"40\"",
            "planner.horizon",
        ),
        s(
            "planner.min_horizon list",
            PLANNER,
            "min_horizon",
            "[5]",
            "planner.min_horizon",
        ),
        s(
            "planner.info_weight string",
            PLANNER,
            "info_weight",
            "\"1\"",
            "planner.info_weight",
        ),
        s(
            "planner.effort_weight number",
            PLANNER,
            "effort_weight",
            "2.0",
            "planner.effort_weight",
        ),
        s(
            "planner.effort_weight string entry",
            PLANNER,
            "effort_weight",
            "[2.0, \"2\"]",
            "planner.effort_weight[1]",
        ),
    ];
    for (label, text, key) in list {
        c.push(&label, text, key, t);
    }
    c.push(
        "belief.initial table for array",
        add(
            &del_section(&del_section(CONVEX, C1), C0),
            BELIEF,
            "initial = { weight = 1.0, mean = [0.0, 0.0], std = [0.1, 0.1] }",
        ),
        "belief.initial",
        t,
    );
    c.push(
        "[[robot]] array for table",
        rep(CONVEX, "[robot]", "[[robot]]"),
        "robot",
        t,
    );
    c.push(
        "planner.barrier number",
        add(CONVEX, PLANNER, "barrier = 1"),
        "planner.barrier",
        "invalid type: integer `1`, expected a table (line",
    );
    c.push(
        "planner.solver.lbfgs_memory float",
        append(CONVEX, "[planner.solver]\nlbfgs_memory = 5.5"),
        "planner.solver.lbfgs_memory",
        t,
    );
    c.push(
        "output.max_particles string",
        append(CONVEX, "[output]\nmax_particles = \"all\""),
        "output.max_particles",
        t,
    );
    c.push(
        "obstacles[0].polygon vertex string",
        append(
            CONVEX,
            "[[obstacles]]\npolygon = [[0.0, 0.0], [1.0, \"a\"], [0.0, 1.0]]",
        ),
        "obstacles[0].polygon[1][1]",
        t,
    );
    c.push(
        "obstacles[0].name number",
        append(
            CONVEX,
            "[[obstacles]]\nname = 7\npolygon = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]",
        ),
        "obstacles[0].name",
        t,
    );
    c.push(
        "mecanum: robot.balls table for array",
        add(YOUBOT, ROBOT, "balls = { offset = 0.1, radius = 0.2 }"),
        "robot.balls",
        t,
    );
    c.push(
        "mecanum: robot.balls[0].radius string",
        add(
            YOUBOT,
            ROBOT,
            "balls = [{ offset = 0.1, radius = \"big\" }]",
        ),
        "robot.balls[0].radius",
        t,
    );
    c.push(
        "mecanum: robot.omega_max string",
        set(YOUBOT, ROBOT, "omega_max", "\"12\""),
        "robot.omega_max",
        t,
    );
    // Negative integers and out-of-type ranges.
    let iv = "invalid value";
    c.push(
        "seed negative",
        set(CONVEX, Sec::Top, "seed", "-1"),
        "seed",
        iv,
    );
    c.push(
        "max_steps negative",
        set(CONVEX, Sec::Top, "max_steps", "-3"),
        "max_steps",
        iv,
    );
    c.push(
        "belief.particles negative",
        set(CONVEX, BELIEF, "particles", "-500"),
        "belief.particles",
        iv,
    );
    c.push(
        "planner.horizon nan",
        set(CONVEX, PLANNER, "horizon", "nan"),
        "planner.horizon",
        t,
    );
    // Wrong lengths of fixed-size arrays (`toml` alone would drop extra entries).
    c.push(
        "landmarks[1].position 1 entry",
        set(CONVEX, L1, "position", "[1.8]"),
        "landmarks[1].position",
        "must have 2 entries [x, y], got 1",
    );
    c.push(
        "landmarks[0].position 3 entries",
        set(CONVEX, L0, "position", "[2.6, 0.2, 0.0]"),
        "landmarks[0].position",
        "must have 2 entries [x, y], got 3",
    );
    c.push(
        "mecanum: robot.footprint 1 entry",
        set(YOUBOT, ROBOT, "footprint", "[0.58]"),
        "robot.footprint",
        "must have 2 entries [length, width], got 1",
    );
    // Arrays where a table belongs (serde alone would fill the fields in order).
    c.push(
        "sensor.range positional array",
        set(CONVEX, SENSOR, "range", "[0.01, 0.05]"),
        "sensor.range",
        "expected a table",
    );
    c.push(
        "[[planner.solver]] array of tables",
        append(CONVEX, "[[planner.solver]]\ntolerance = 1e-6"),
        "planner.solver",
        "expected a table",
    );
    c.push(
        "[[goal]] array of tables",
        rep(CONVEX, "[goal]", "[[goal]]"),
        "goal",
        "expected a table",
    );
    c.push(
        "landmarks as a list of pairs",
        append(&del_section(&del_section(CONVEX, L1), L0), "[sensor2]")
            .replace("[sensor2]", "")
            .replacen(
                "name = \"convex\"",
                "name = \"convex\"\nlandmarks = [[2.6, 0.2], [1.8, -0.8]]",
                1,
            ),
        "landmarks[0]",
        "expected a table",
    );
    c.push(
        "mecanum: robot.balls positional",
        add(YOUBOT, ROBOT, "balls = [[0.1, 0.2]]"),
        "robot.balls[0]",
        "expected a table",
    );
    c.push(
        "mecanum: robot.footprint 3 entries",
        set(YOUBOT, ROBOT, "footprint", "[0.58, 0.38, 0.2]"),
        "robot.footprint",
        "must have 2 entries [length, width], got 3",
    );
    c.push(
        "obstacles[0].polygon vertex with 3 entries",
        append(
            CONVEX,
            "[[obstacles]]\npolygon = [[0.0, 0.0], [1.0, 0.0, 5.0], [0.0, 1.0]]",
        ),
        "obstacles[0].polygon[1]",
        "must have 2 entries [x, y], got 3",
    );
    // Scalar-or-list.
    c.push(
        "robot.process_noise string",
        set(CONVEX, ROBOT, "process_noise", "\"big\""),
        "robot.process_noise",
        "a number or a list of numbers",
    );
    c.push(
        "robot.process_noise table",
        set(CONVEX, ROBOT, "process_noise", "{ x = 0.02 }"),
        "robot.process_noise",
        "a number or a list of numbers",
    );
    // Enum names.
    let uv = "unknown variant";
    c.push(
        "robot.model unicycle",
        set(CONVEX, ROBOT, "model", "\"unicycle\""),
        "robot.model",
        "unknown model \"unicycle\"",
    );
    c.push(
        "robot.model wrong case",
        set(CONVEX, ROBOT, "model", "\"Holonomic2D\""),
        "robot.model",
        "did you mean \"holonomic2d\"",
    );
    c.push(
        "belief.initial[0].kind cauchy",
        add(CONVEX, C0, "kind = \"cauchy\""),
        "belief.initial[0].kind",
        uv,
    );
    c.push(
        "belief.estimator median",
        add(CONVEX, BELIEF, "estimator = \"median\""),
        "belief.estimator",
        uv,
    );
    c.push(
        "sensor.info_aggregation max",
        add(CONVEX, SENSOR, "info_aggregation = \"max\""),
        "sensor.info_aggregation",
        uv,
    );
    c.push(
        "planner.horizon_mode fixed",
        set(CONVEX, PLANNER, "horizon_mode", "\"fixed\""),
        "planner.horizon_mode",
        uv,
    );
}

/// `[world]`: cover bounds and map options.
fn world(c: &mut Cases) {
    c.push(
        "cover_ratio below one",
        append(CONVEX, "[world]\ncover_ratio = 0.9"),
        "world.cover_ratio",
        "must be a finite number ≥ 1",
    );
    c.push(
        "cover_excess zero",
        append(CONVEX, "[world]\ncover_excess = 0.0"),
        "world.cover_excess",
        "must be a finite distance > 0",
    );
    c.push(
        "cover_max_ellipses zero",
        append(CONVEX, "[world]\ncover_max_ellipses = 0"),
        "world.cover_max_ellipses",
        "must lie in 1..=1000",
    );
    c.push(
        "world unknown key",
        append(CONVEX, "[world]\nresolution = 0.05"),
        "world.resolution",
        "unknown field",
    );
    c.push(
        "world unknown cells misspelt",
        append(CONVEX, "[world]\nunknown = \"maybe\""),
        "world.unknown",
        "unknown variant",
    );
}

fn unknown_keys(c: &mut Cases) {
    let u = "unknown field";
    c.push(
        "unknown top-level key",
        add(CONVEX, Sec::Top, "colour = \"red\""),
        "colour",
        u,
    );
    c.push(
        "unknown top-level table",
        append(CONVEX, "[environment]\nsize = 3"),
        "environment",
        u,
    );
    c.push(
        "unknown robot key",
        add(CONVEX, ROBOT, "mass = 3.0"),
        "robot.mass",
        u,
    );
    c.push(
        "unknown belief key",
        add(CONVEX, BELIEF, "resampler = \"systematic\""),
        "belief.resampler",
        u,
    );
    c.push(
        "unknown belief.initial[1] key",
        add(CONVEX, C1, "covariance = [1.0]"),
        "belief.initial[1].covariance",
        u,
    );
    c.push(
        "unknown goal key",
        add(CONVEX, GOAL, "tolerance = 0.1"),
        "goal.tolerance",
        u,
    );
    c.push(
        "unknown sensor key",
        add(CONVEX, SENSOR, "noise = 1"),
        "sensor.noise",
        u,
    );
    c.push(
        "unknown sensor.range key",
        rep(
            CONVEX,
            "range = { sigma0 = 0.01, kappa = 0.05 }",
            "range = { sigma0 = 0.01, kappa = 0.05, bias = 0.0 }",
        ),
        "sensor.range.bias",
        u,
    );
    c.push(
        "unknown landmarks[1] key",
        add(CONVEX, L1, "label = \"b\""),
        "landmarks[1].label",
        u,
    );
    c.push(
        "unknown planner key",
        add(CONVEX, PLANNER, "iterations = 3"),
        "planner.iterations",
        u,
    );
    c.push(
        "misspelt planner.horizon",
        rep(CONVEX, "horizon = 60", "horizn = 60"),
        "planner.horizn",
        u,
    );
    c.push(
        "unknown planner.barrier key",
        append(CONVEX, "[planner.barrier]\nstrength = 1.0"),
        "planner.barrier.strength",
        u,
    );
    c.push(
        "planner.barrier lower-case m",
        append(CONVEX, "[planner.barrier]\nm = 1.0"),
        "planner.barrier.m",
        u,
    );
    c.push(
        "unknown planner.margin key",
        append(CONVEX, "[planner.margin]\nsigma = 2.0"),
        "planner.margin.sigma",
        u,
    );
    c.push(
        "unknown planner.solver key",
        append(CONVEX, "[planner.solver]\ntol = 1e-6"),
        "planner.solver.tol",
        u,
    );
    c.push(
        "unknown output key",
        append(CONVEX, "[output]\nparticles = 10"),
        "output.particles",
        u,
    );
    c.push(
        "unknown obstacles[0] key",
        append(
            CONVEX,
            "[[obstacles]]\npolygon = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]\ncolour = 1",
        ),
        "obstacles[0].colour",
        u,
    );
    c.push(
        "mecanum: unknown robot.balls[1] key",
        add(
            YOUBOT,
            ROBOT,
            "balls = [{ offset = 0.1, radius = 0.2 }, { offset = -0.1, radius = 0.2, mass = 1 }]",
        ),
        "robot.balls[1].mass",
        u,
    );
}

fn non_finite(c: &mut Cases) {
    let f = "finite";
    let list: Vec<(&str, Sec, &str, &str, &str)> = vec![
        ("dt nan", Sec::Top, "dt", "nan", "dt"),
        ("dt inf", Sec::Top, "dt", "inf", "dt"),
        ("dt -inf", Sec::Top, "dt", "-inf", "dt"),
        (
            "robot.start nan",
            ROBOT,
            "start",
            "[nan, 0.0]",
            "robot.start[0]",
        ),
        (
            "robot.start inf",
            ROBOT,
            "start",
            "[0.0, -inf]",
            "robot.start[1]",
        ),
        (
            "robot.process_noise nan",
            ROBOT,
            "process_noise",
            "nan",
            "robot.process_noise",
        ),
        (
            "robot.process_noise [_, inf]",
            ROBOT,
            "process_noise",
            "[0.02, inf]",
            "robot.process_noise[1]",
        ),
        ("robot.u_max inf", ROBOT, "u_max", "inf", "robot.u_max"),
        ("robot.u_max nan", ROBOT, "u_max", "nan", "robot.u_max"),
        (
            "belief.initial[0].weight nan",
            C0,
            "weight",
            "nan",
            "belief.initial[0].weight",
        ),
        (
            "belief.initial[1].mean nan",
            C1,
            "mean",
            "[0.55, nan]",
            "belief.initial[1].mean[1]",
        ),
        (
            "belief.initial[0].std inf",
            C0,
            "std",
            "[inf, 0.12]",
            "belief.initial[0].std[0]",
        ),
        (
            "goal.state nan",
            GOAL,
            "state",
            "[2.0, nan]",
            "goal.state[1]",
        ),
        ("goal.radius inf", GOAL, "radius", "inf", "goal.radius"),
        ("goal.radius nan", GOAL, "radius", "nan", "goal.radius"),
        (
            "goal.probability nan",
            GOAL,
            "probability",
            "nan",
            "goal.probability",
        ),
        (
            "sensor.range.sigma0 nan",
            SENSOR,
            "range",
            "{ sigma0 = nan, kappa = 0.05 }",
            "sensor.range.sigma0",
        ),
        (
            "sensor.bearing.kappa inf",
            SENSOR,
            "bearing",
            "{ sigma0 = 0.01, kappa = inf }",
            "sensor.bearing.kappa",
        ),
        (
            "landmarks[1].position nan",
            L1,
            "position",
            "[nan, 0.0]",
            "landmarks[1].position[0]",
        ),
        (
            "planner.info_weight nan",
            PLANNER,
            "info_weight",
            "nan",
            "planner.info_weight",
        ),
        (
            "planner.info_weight inf",
            PLANNER,
            "info_weight",
            "inf",
            "planner.info_weight",
        ),
        (
            "planner.effort_weight inf",
            PLANNER,
            "effort_weight",
            "[2.0, inf]",
            "planner.effort_weight[1]",
        ),
    ];
    for (label, sec, key, value, dotted) in list {
        c.push(label, set(CONVEX, sec, key, value), dotted, f);
    }
    let adds: Vec<(&str, Sec, &str, &str)> = vec![
        ("robot.radius nan", ROBOT, "radius = nan", "robot.radius"),
        (
            "belief.resample_threshold nan",
            BELIEF,
            "resample_threshold = nan",
            "belief.resample_threshold",
        ),
        (
            "sensor.max_range nan",
            SENSOR,
            "max_range = nan",
            "sensor.max_range",
        ),
        (
            "sensor.softmin_temperature nan",
            SENSOR,
            "info_aggregation = \"softmin\"\nsoftmin_temperature = nan",
            "sensor.softmin_temperature",
        ),
        (
            "planner.hysteresis nan",
            PLANNER,
            "hysteresis = nan",
            "planner.hysteresis",
        ),
        (
            "planner.goal_tolerance inf",
            PLANNER,
            "goal_tolerance = inf",
            "planner.goal_tolerance",
        ),
        (
            "planner.localise_margin nan",
            PLANNER,
            "localise_margin = nan",
            "planner.localise_margin",
        ),
    ];
    for (label, sec, line, dotted) in adds {
        c.push(label, add(CONVEX, sec, line), dotted, f);
    }
    for (key, value) in [
        ("M", "nan"),
        ("q", "inf"),
        ("eps", "nan"),
        ("axis_weight", "inf"),
    ] {
        c.push(
            &format!("planner.barrier.{key} {value}"),
            append(CONVEX, &format!("[planner.barrier]\n{key} = {value}")),
            &format!("planner.barrier.{key}"),
            f,
        );
    }
    for (key, value) in [
        ("tolerance", "nan"),
        ("constraint_tolerance", "inf"),
        ("max_time_ms", "nan"),
    ] {
        c.push(
            &format!("planner.solver.{key} {value}"),
            append(CONVEX, &format!("[planner.solver]\n{key} = {value}")),
            &format!("planner.solver.{key}"),
            f,
        );
    }
    c.push(
        "uniform low nan",
        add(
            &del(&del(CONVEX, C0, "mean"), C0, "std"),
            C0,
            "kind = \"uniform\"\nlow = [nan, -0.1]\nhigh = [0.1, 0.1]",
        ),
        "belief.initial[0].low[0]",
        f,
    );
    c.push(
        "mecanum: robot.omega_max nan",
        set(YOUBOT, ROBOT, "omega_max", "nan"),
        "robot.omega_max",
        f,
    );
    c.push(
        "mecanum: robot.wheel_radius inf",
        set(YOUBOT, ROBOT, "wheel_radius", "inf"),
        "robot.wheel_radius",
        f,
    );
    c.push(
        "mecanum: robot.footprint nan",
        set(YOUBOT, ROBOT, "footprint", "[nan, 0.38]"),
        "robot.footprint[0]",
        f,
    );
    c.push(
        "mecanum: robot.balls[0].offset nan",
        add(YOUBOT, ROBOT, "balls = [{ offset = nan, radius = 0.2 }]"),
        "robot.balls[0].offset",
        f,
    );
    c.push(
        "mecanum: robot.start inf heading",
        set(YOUBOT, ROBOT, "start", "[0.0, 0.0, inf]"),
        "robot.start[2]",
        f,
    );
}

fn bad_values(c: &mut Cases) {
    // Time and counts.
    let pos = "must be positive";
    c.push("dt zero", set(CONVEX, Sec::Top, "dt", "0.0"), "dt", pos);
    c.push(
        "dt negative",
        set(CONVEX, Sec::Top, "dt", "-0.1"),
        "dt",
        pos,
    );
    c.push(
        "max_steps zero",
        set(CONVEX, Sec::Top, "max_steps", "0"),
        "max_steps",
        "at least 1",
    );
    c.push(
        "max_steps above MAX_STEPS",
        set(CONVEX, Sec::Top, "max_steps", &(MAX_STEPS + 1).to_string()),
        "max_steps",
        "exceeds the limit",
    );
    c.push(
        "name empty",
        set(CONVEX, Sec::Top, "name", "\"\""),
        "name",
        "empty",
    );
    c.push(
        "name blank",
        set(CONVEX, Sec::Top, "name", "\"   \""),
        "name",
        "empty",
    );
    // Robot.
    c.push(
        "robot.start 3 entries",
        set(CONVEX, ROBOT, "start", "[0.0, 0.0, 0.0]"),
        "robot.start",
        "must have 2 entries",
    );
    c.push(
        "robot.start 1 entry",
        set(CONVEX, ROBOT, "start", "[0.0]"),
        "robot.start",
        "must have 2 entries",
    );
    c.push(
        "robot.u_max zero",
        set(CONVEX, ROBOT, "u_max", "0.0"),
        "robot.u_max",
        pos,
    );
    c.push(
        "robot.u_max negative",
        set(CONVEX, ROBOT, "u_max", "-1.0"),
        "robot.u_max",
        pos,
    );
    c.push(
        "robot.process_noise negative",
        set(CONVEX, ROBOT, "process_noise", "-0.02"),
        "robot.process_noise",
        "≥ 0",
    );
    c.push(
        "robot.process_noise[1] negative",
        set(CONVEX, ROBOT, "process_noise", "[0.02, -0.02]"),
        "robot.process_noise[1]",
        "≥ 0",
    );
    c.push(
        "robot.process_noise wrong length",
        set(CONVEX, ROBOT, "process_noise", "[0.02]"),
        "robot.process_noise",
        "must have 2 entries",
    );
    c.push(
        "robot.radius negative",
        add(CONVEX, ROBOT, "radius = -0.1"),
        "robot.radius",
        "≥ 0",
    );
    // Mecanum keys on the point robot and the other way round.
    let only_m = "only applies to model = \"mecanum\"";
    for line in [
        "omega_max = 12.0",
        "wheel_radius = 0.05",
        "half_length = 0.2",
        "half_width = 0.1",
        "footprint = [0.5, 0.3]",
        "balls = [{ offset = 0.0, radius = 0.2 }]",
    ] {
        let key = line.split(' ').next().unwrap_or_default();
        c.push(
            &format!("point robot with {key}"),
            add(CONVEX, ROBOT, line),
            &format!("robot.{key}"),
            only_m,
        );
    }
    let only_h = "only applies to model = \"holonomic2d\"";
    c.push(
        "mecanum with u_max",
        add(YOUBOT, ROBOT, "u_max = 1.0"),
        "robot.u_max",
        only_h,
    );
    c.push(
        "mecanum with radius",
        add(YOUBOT, ROBOT, "radius = 0.2"),
        "robot.radius",
        only_h,
    );
    c.push(
        "model switched to mecanum keeps 2-D start",
        set(YOUBOT, ROBOT, "start", "[0.0, 0.0]"),
        "robot.start",
        "must have 3 entries",
    );
    c.push(
        "mecanum: omega_max zero",
        set(YOUBOT, ROBOT, "omega_max", "0.0"),
        "robot.omega_max",
        pos,
    );
    c.push(
        "mecanum: wheel_radius negative",
        set(YOUBOT, ROBOT, "wheel_radius", "-0.0475"),
        "robot.wheel_radius",
        pos,
    );
    c.push(
        "mecanum: half_length zero",
        set(YOUBOT, ROBOT, "half_length", "0.0"),
        "robot.half_length",
        pos,
    );
    c.push(
        "mecanum: half_width negative",
        set(YOUBOT, ROBOT, "half_width", "-0.15"),
        "robot.half_width",
        pos,
    );
    c.push(
        "mecanum: footprint width zero",
        set(YOUBOT, ROBOT, "footprint", "[0.58, 0.0]"),
        "robot.footprint[1]",
        pos,
    );
    c.push(
        "mecanum: balls empty",
        add(YOUBOT, ROBOT, "balls = []"),
        "robot.balls",
        "at least one",
    );
    c.push(
        "mecanum: balls[1].radius zero",
        add(
            YOUBOT,
            ROBOT,
            "balls = [{ offset = 0.1, radius = 0.2 }, { offset = -0.1, radius = 0.0 }]",
        ),
        "robot.balls[1].radius",
        pos,
    );
    c.push(
        "mecanum: process_noise 2 entries",
        set(YOUBOT, ROBOT, "process_noise", "[0.02, 0.02]"),
        "robot.process_noise",
        "must have 3 entries",
    );
    c.push(
        "mecanum: effort_weight 2 entries",
        set(YOUBOT, PLANNER, "effort_weight", "[0.02, 0.02]"),
        "planner.effort_weight",
        "must have 4 entries",
    );
    c.push(
        "mecanum: mean 2 entries",
        set(YOUBOT, C0, "mean", "[0.0, 0.0]"),
        "belief.initial[0].mean",
        "must have 3 entries",
    );
    c.push(
        "mecanum: goal out of reach",
        set(YOUBOT, GOAL, "state", "[20.0, 15.0]"),
        "planner.horizon",
        "goal out of reach",
    );
    // Belief.
    c.push(
        "zero particles",
        set(CONVEX, BELIEF, "particles", "0"),
        "belief.particles",
        "at least 1",
    );
    c.push(
        "too many particles",
        set(
            CONVEX,
            BELIEF,
            "particles",
            &(MAX_PARTICLES + 1).to_string(),
        ),
        "belief.particles",
        "exceeds the limit 200000 (a resource bound: the compile-time constant slap::scenario::MAX_PARTICLES",
    );
    c.push(
        "particle count beyond i64",
        set(CONVEX, BELIEF, "particles", "99999999999999999999"),
        "belief.particles",
        "",
    );
    c.push(
        "weights sum below one",
        set(CONVEX, C1, "weight", "0.4"),
        "belief.initial",
        "sum to 1",
    );
    c.push(
        "weights sum above one",
        set(CONVEX, C0, "weight", "0.6"),
        "belief.initial",
        "sum to 1",
    );
    c.push(
        "negative weight",
        set(&set(CONVEX, C0, "weight", "-0.5"), C1, "weight", "1.5"),
        "belief.initial[0].weight",
        pos,
    );
    c.push(
        "zero weight",
        set(&set(CONVEX, C0, "weight", "0.0"), C1, "weight", "1.0"),
        "belief.initial[0].weight",
        pos,
    );
    c.push(
        "no components",
        add(
            &del_section(&del_section(CONVEX, C1), C0),
            BELIEF,
            "initial = []",
        ),
        "belief.initial",
        "at least one",
    );
    c.push(
        "std zero",
        set(CONVEX, C0, "std", "[0.0, 0.12]"),
        "belief.initial[0].std[0]",
        pos,
    );
    c.push(
        "std negative",
        set(CONVEX, C1, "std", "[0.12, -0.12]"),
        "belief.initial[1].std[1]",
        pos,
    );
    c.push(
        "std wrong length",
        set(CONVEX, C1, "std", "[0.12]"),
        "belief.initial[1].std",
        "must have 2 entries",
    );
    c.push(
        "mean wrong length",
        set(CONVEX, C0, "mean", "[0.0, 0.0, 0.0]"),
        "belief.initial[0].mean",
        "must have 2 entries",
    );
    let uniform = |low: &str, high: &str| {
        add(
            &del(&del(CONVEX, C0, "mean"), C0, "std"),
            C0,
            &format!("kind = \"uniform\"\nlow = {low}\nhigh = {high}"),
        )
    };
    c.push(
        "uniform low = high",
        uniform("[-0.1, 0.1]", "[0.1, 0.1]"),
        "belief.initial[0].high[1]",
        "must exceed",
    );
    c.push(
        "uniform low > high",
        uniform("[0.2, -0.1]", "[0.1, 0.1]"),
        "belief.initial[0].high[0]",
        "must exceed",
    );
    c.push(
        "uniform low wrong length",
        uniform("[-0.1]", "[0.1, 0.1]"),
        "belief.initial[0].low",
        "must have 2 entries",
    );
    c.push(
        "uniform with mean",
        add(
            &uniform("[-0.1, -0.1]", "[0.1, 0.1]"),
            C0,
            "mean = [0.0, 0.0]",
        ),
        "belief.initial[0].mean",
        "only applies to kind = \"gaussian\"",
    );
    c.push(
        "gaussian with low",
        add(CONVEX, C1, "low = [0.0, 0.0]"),
        "belief.initial[1].low",
        "only applies to kind = \"uniform\"",
    );
    c.push(
        "resample_threshold above one",
        add(CONVEX, BELIEF, "resample_threshold = 1.5"),
        "belief.resample_threshold",
        "[0, 1]",
    );
    c.push(
        "resample_threshold negative",
        add(CONVEX, BELIEF, "resample_threshold = -0.1"),
        "belief.resample_threshold",
        "[0, 1]",
    );
    // Goal.
    c.push(
        "goal out of reach",
        set(CONVEX, GOAL, "state", "[100.0, 100.0]"),
        "planner.horizon",
        "goal out of reach",
    );
    c.push(
        "goal out of reach of one prior component",
        set(CONVEX, C1, "mean", "[-2.5, -2.5]"),
        "planner.horizon",
        "belief.initial[1]",
    );
    c.push(
        "goal out of reach with a short horizon",
        set(
            &set(CONVEX, PLANNER, "horizon", "10"),
            PLANNER,
            "min_horizon",
            "5",
        ),
        "planner.horizon",
        "goal out of reach",
    );
    let strict = "strictly between 0 and 1";
    for v in ["1.0", "0.0", "1.5", "-0.1"] {
        c.push(
            &format!("goal.probability {v}"),
            set(CONVEX, GOAL, "probability", v),
            "goal.probability",
            strict,
        );
    }
    for (label, v) in [("negative", "-0.5"), ("nan", "nan")] {
        c.push(
            &format!("belief.regularization {label}"),
            add(CONVEX, BELIEF, &format!("regularization = {v}")),
            "belief.regularization",
            if label == "nan" { "finite" } else { "≥ 0" },
        );
    }
    for (label, v) in [("above one", "1.5"), ("negative", "-0.01"), ("nan", "nan")] {
        c.push(
            &format!("goal.settle_rise {label}"),
            add(CONVEX, GOAL, &format!("settle_rise = {v}")),
            "goal.settle_rise",
            if label == "nan" {
                "finite"
            } else {
                "must lie in [0, 1]"
            },
        );
    }
    c.push(
        "goal.radius zero",
        set(CONVEX, GOAL, "radius", "0.0"),
        "goal.radius",
        pos,
    );
    c.push(
        "goal.radius negative",
        set(CONVEX, GOAL, "radius", "-0.1"),
        "goal.radius",
        pos,
    );
    c.push(
        "goal.state 1 entry",
        set(CONVEX, GOAL, "state", "[2.0]"),
        "goal.state",
        "must have 2 entries (the position), got",
    );
    c.push(
        "goal.state heading on the point robot",
        set(CONVEX, GOAL, "state", "[2.0, 2.0, 0.0]"),
        "goal.state",
        "must have 2 entries (the position), got",
    );
    c.push(
        "mecanum: goal.state 4 entries",
        set(YOUBOT, GOAL, "state", "[2.0, 1.5, 0.0, 0.0]"),
        "goal.state",
        "must have 2 to 3 entries",
    );
    // Sensor.
    c.push(
        "sensor.range.sigma0 zero",
        set(CONVEX, SENSOR, "range", "{ sigma0 = 0.0, kappa = 0.05 }"),
        "sensor.range.sigma0",
        pos,
    );
    c.push(
        "sensor.bearing.sigma0 negative",
        set(
            CONVEX,
            SENSOR,
            "bearing",
            "{ sigma0 = -0.01, kappa = 0.05 }",
        ),
        "sensor.bearing.sigma0",
        pos,
    );
    c.push(
        "sensor.range.kappa negative",
        set(CONVEX, SENSOR, "range", "{ sigma0 = 0.01, kappa = -0.05 }"),
        "sensor.range.kappa",
        "≥ 0",
    );
    c.push(
        "sensor.max_range zero",
        add(CONVEX, SENSOR, "max_range = 0.0"),
        "sensor.max_range",
        pos,
    );
    c.push(
        "softmin_temperature without softmin",
        add(CONVEX, SENSOR, "softmin_temperature = 0.1"),
        "sensor.softmin_temperature",
        "only applies to info_aggregation = \"softmin\"",
    );
    c.push(
        "softmin_temperature with explicit sum",
        add(
            CONVEX,
            SENSOR,
            "info_aggregation = \"sum\"\nsoftmin_temperature = 0.1",
        ),
        "sensor.softmin_temperature",
        "only applies to info_aggregation = \"softmin\"",
    );
    c.push(
        "softmin_temperature zero",
        add(
            CONVEX,
            SENSOR,
            "info_aggregation = \"softmin\"\nsoftmin_temperature = 0.0",
        ),
        "sensor.softmin_temperature",
        pos,
    );
    let many: String = (0..=MAX_LANDMARKS)
        .map(|i| format!("[[landmarks]]\nposition = [{i}.0, 0.0]\n"))
        .collect();
    c.push(
        "too many landmarks",
        append(CONVEX, &many),
        "landmarks",
        "exceeds the limit",
    );
    // Planner.
    c.push(
        "horizon zero",
        set(CONVEX, PLANNER, "horizon", "0"),
        "planner.horizon",
        "at least 1",
    );
    c.push(
        "horizon above MAX_HORIZON",
        set(CONVEX, PLANNER, "horizon", &(MAX_HORIZON + 1).to_string()),
        "planner.horizon",
        "exceeds the limit",
    );
    c.push(
        "min_horizon above horizon",
        set(CONVEX, PLANNER, "min_horizon", "70"),
        "planner.min_horizon",
        "must not exceed planner.horizon = 60, got 70",
    );
    c.push(
        "min_horizon zero",
        set(CONVEX, PLANNER, "min_horizon", "0"),
        "planner.min_horizon",
        "at least 1",
    );
    for v in ["1.5", "0.0", "-1.0"] {
        c.push(
            &format!("hysteresis {v}"),
            add(CONVEX, PLANNER, &format!("hysteresis = {v}")),
            "planner.hysteresis",
            "",
        );
    }
    for (v, why) in [("1.0", "[0, 1)"), ("-0.1", "≥ 0")] {
        c.push(
            &format!("localise_margin {v}"),
            add(CONVEX, PLANNER, &format!("localise_margin = {v}")),
            "planner.localise_margin",
            why,
        );
    }
    c.push(
        "info_weight negative",
        set(CONVEX, PLANNER, "info_weight", "-1.0"),
        "planner.info_weight",
        "≥ 0",
    );
    c.push(
        "effort_weight 1 entry",
        set(CONVEX, PLANNER, "effort_weight", "[2.0]"),
        "planner.effort_weight",
        "must have 2 entries",
    );
    c.push(
        "effort_weight empty",
        set(CONVEX, PLANNER, "effort_weight", "[]"),
        "planner.effort_weight",
        "must have 2 entries",
    );
    c.push(
        "effort_weight zero entry",
        set(CONVEX, PLANNER, "effort_weight", "[2.0, 0.0]"),
        "planner.effort_weight[1]",
        pos,
    );
    c.push(
        "effort_weight negative entry",
        set(CONVEX, PLANNER, "effort_weight", "[-2.0, 2.0]"),
        "planner.effort_weight[0]",
        pos,
    );
    c.push(
        "homotopy_classes zero",
        add(CONVEX, PLANNER, "homotopy_classes = 0"),
        "planner.homotopy_classes",
        "at least 1",
    );
    c.push(
        "homotopy_classes above MAX_HOMOTOPY_CLASSES",
        add(CONVEX, PLANNER, "homotopy_classes = 33"),
        "planner.homotopy_classes",
        "MAX_HOMOTOPY_CLASSES",
    );
    c.push(
        "threads zero",
        add(CONVEX, PLANNER, "threads = 0"),
        "planner.threads",
        "at least 1",
    );
    c.push(
        "threads above MAX_PLAN_THREADS",
        add(CONVEX, PLANNER, "threads = 65"),
        "planner.threads",
        "MAX_PLAN_THREADS",
    );
    c.push(
        "threads negative",
        add(CONVEX, PLANNER, "threads = -2"),
        "planner.threads",
        "expected usize",
    );
    c.push(
        "goal_tolerance zero",
        add(CONVEX, PLANNER, "goal_tolerance = 0.0"),
        "planner.goal_tolerance",
        pos,
    );
    for (label, value) in [("below 1", "0.5"), ("inf", "inf"), ("nan", "nan")] {
        c.push(
            &format!("arrival_slack {label}"),
            add(CONVEX, PLANNER, &format!("arrival_slack = {value}")),
            "planner.arrival_slack",
            "must be a finite number ≥ 1",
        );
    }
    for (label, value) in [
        ("zero", "0.0"),
        ("one", "1.0"),
        ("nan", "nan"),
        ("negative", "-0.1"),
    ] {
        c.push(
            &format!("cloud_guard {label}"),
            add(CONVEX, PLANNER, &format!("cloud_guard = {value}")),
            "planner.cloud_guard",
            "must lie in (0, 1)",
        );
    }
    for (label, value) in [("negative", "-0.1"), ("nan", "nan"), ("-inf", "-inf")] {
        c.push(
            &format!("cloud_guard_spread {label}"),
            add(CONVEX, PLANNER, &format!("cloud_guard_spread = {value}")),
            "planner.cloud_guard_spread",
            "must be ≥ 0",
        );
    }
    for (key, value, message) in [
        ("M", "-1.0", "≥ 0"),
        ("q", "0.5", "must lie in [1, 100], got 0.5"),
        ("axis_points", "0", "at least 1"),
        ("line_samples", "0", "at least 1"),
        ("eps", "0.0", pos),
        ("axis_weight", "-0.5", "≥ 0"),
        ("axis_points", "1001", "MAX_BARRIER_POINTS"),
        ("line_samples", "1001", "MAX_BARRIER_POINTS"),
    ] {
        c.push(
            &format!("planner.barrier.{key} = {value}"),
            append(CONVEX, &format!("[planner.barrier]\n{key} = {value}")),
            &format!("planner.barrier.{key}"),
            message,
        );
    }
    for (key, value, message) in [
        ("sigmas", "-1.0", "≥ 0"),
        ("sigmas", "nan", "finite"),
        ("max", "0.0", pos),
        ("max", "inf", "finite"),
        ("max", "20.0", "must not exceed 10 m"),
        ("levels", "0", "at least 1"),
        ("levels", "17", "MAX_MARGIN_LEVELS"),
    ] {
        c.push(
            &format!("planner.margin.{key} = {value}"),
            append(CONVEX, &format!("[planner.margin]\n{key} = {value}")),
            &format!("planner.margin.{key}"),
            message,
        );
    }
    for (key, value, message) in [
        ("sigmas", "-1.0", "≥ 0"),
        ("sigmas", "101", "must not exceed 100"),
        ("weight", "inf", "finite"),
        ("weight", "2e9", "must not exceed"),
        ("max", "0.0", pos),
        ("max", "20.0", "must not exceed 10 m"),
    ] {
        c.push(
            &format!("planner.clearance.{key} = {value}"),
            append(CONVEX, &format!("[planner.clearance]\n{key} = {value}")),
            &format!("planner.clearance.{key}"),
            message,
        );
    }
    for (key, value, message) in [
        ("tolerance", "0.0", pos),
        ("constraint_tolerance", "-1e-9", pos),
        ("max_outer_iterations", "0", "at least 1"),
        ("max_inner_iterations", "0", "at least 1"),
        ("lbfgs_memory", "0", "at least 1"),
        ("lbfgs_memory", "1000", "exceeds the limit 100"),
        ("max_outer_iterations", "10001", "MAX_OUTER_ITERATIONS"),
        ("max_inner_iterations", "1000001", "MAX_INNER_ITERATIONS"),
        ("max_time_ms", "-5.0", pos),
    ] {
        c.push(
            &format!("planner.solver.{key} = {value}"),
            append(CONVEX, &format!("[planner.solver]\n{key} = {value}")),
            &format!("planner.solver.{key}"),
            message,
        );
    }
    c.push(
        "output.max_particles above MAX_PARTICLES",
        append(
            CONVEX,
            &format!("[output]\nmax_particles = {}", MAX_PARTICLES + 1),
        ),
        "output.max_particles",
        "MAX_PARTICLES",
    );
    c.push(
        "min_horizon above a short horizon",
        set(
            &set(CONVEX, PLANNER, "horizon", "4"),
            PLANNER,
            "min_horizon",
            "5",
        ),
        "planner.min_horizon",
        "must not exceed planner.horizon = 4",
    );
    c.push(
        "output.max_particles zero",
        append(CONVEX, "[output]\nmax_particles = 0"),
        "output.max_particles",
        "at least 1",
    );
}

fn syntax(c: &mut Cases) {
    let f = "<file>";
    c.push(
        "unclosed bracket",
        set(CONVEX, ROBOT, "start", "[0.0, 0.0"),
        f,
        "missing comma between array elements, expected `,` (line 12, column 1)",
    );
    c.push(
        "unclosed string",
        set(CONVEX, Sec::Top, "name", "\"convex"),
        f,
        "(line 4,",
    );
    c.push(
        "unclosed inline table",
        set(CONVEX, SENSOR, "range", "{ sigma0 = 0.01, kappa = 0.05"),
        f,
        "line",
    );
    c.push(
        "duplicate key",
        add(CONVEX, Sec::Top, "dt = 0.2"),
        f,
        "duplicate key `dt` (line 9, column 1)",
    );
    c.push(
        "duplicate table",
        append(CONVEX, "[goal]\nradius = 0.2"),
        f,
        "duplicate key `goal`",
    );
    c.push("key without value", add(CONVEX, ROBOT, "mass ="), f, "line");
    c.push(
        "bare word value",
        set(CONVEX, ROBOT, "model", "holonomic2d"),
        f,
        "line",
    );
    c.push(
        "valid UTF-8 garbage",
        "\u{1}\u{2}\u{7f}}{][=\u{0}".to_string(),
        f,
        "line 1",
    );
    c.push(
        "YAML instead of TOML",
        "name: convex\ndt: 0.1\n".to_string(),
        f,
        "line 1",
    );
    c.push("empty file", String::new(), "name", "missing");
    c.push(
        "only comments",
        "# nothing here\n\n   \n".to_string(),
        "name",
        "missing",
    );
    c.push(
        "multi-byte characters before the error",
        format!(
            "# réglage — ünïcödé\n{}",
            set(CONVEX, ROBOT, "start", "[0.0, é]")
        ),
        f,
        "(line 12, column 15)",
    );
}

/// An obstacle far from the start and the goal with extra lines (`motion = …`, …).
fn moving(extra: &str) -> String {
    append(
        CONVEX,
        &format!("[[obstacles]]\npolygon = [[3.0, 3.0], [4.0, 3.0], [3.0, 4.0]]\n{extra}"),
    )
}

/// Moving and appearing obstacles, `[tracker]` (docs/dynamic.md).
fn dynamic(c: &mut Cases) {
    let m = "obstacles[0].motion";
    let cases: &[(&str, &str, &str, &'static str)] = &[
        ("cv velocity missing", "motion = { kind = \"constant_velocity\" }", "velocity", "missing"),
        ("cv velocity nan", "motion = { kind = \"constant_velocity\", velocity = [nan, 0.0] }", "velocity[0]", "finite"),
        ("cv velocity 3 entries", "motion = { kind = \"constant_velocity\", velocity = [0.1, 0.0, 0.0] }", "velocity", "must have 2 entries"),
        ("cv velocity string", "motion = { kind = \"constant_velocity\", velocity = \"fast\" }", "velocity", "invalid type"),
        ("cv turn_rate inf", "motion = { kind = \"constant_velocity\", velocity = [0.1, 0.0], turn_rate = inf }", "turn_rate", "finite"),
        ("cv with radius", "motion = { kind = \"constant_velocity\", velocity = [0.1, 0.0], radius = 1.0 }", "radius", "does not apply"),
        ("motion unknown kind", "motion = { kind = \"teleport\" }", "kind", "unknown variant"),
        ("motion kind missing", "motion = { velocity = [0.1, 0.0] }", "kind", "missing field"),
        ("motion unknown key", "motion = { kind = \"constant_velocity\", velocity = [0.1, 0.0], speed = 1.0 }", "speed", "unknown field"),
        ("spiral centre missing", "motion = { kind = \"spiral\", radius = 0.5, angular_rate = 1.0 }", "centre", "missing"),
        ("spiral radius missing", "motion = { kind = \"spiral\", centre = [0.0, 0.0], angular_rate = 1.0 }", "radius", "missing"),
        ("spiral radius negative", "motion = { kind = \"spiral\", centre = [0.0, 0.0], radius = -0.5, angular_rate = 1.0 }", "radius", "≥ 0"),
        ("spiral angular_rate missing", "motion = { kind = \"spiral\", centre = [0.0, 0.0], radius = 0.5 }", "angular_rate", "missing"),
        ("spiral centre 1 entry", "motion = { kind = \"spiral\", centre = [0.0], radius = 0.5, angular_rate = 1.0 }", "centre", "must have 2 entries"),
        ("spiral centre nan", "motion = { kind = \"spiral\", centre = [0.0, nan], radius = 0.5, angular_rate = 1.0 }", "centre[1]", "finite"),
        ("spiral phase nan", "motion = { kind = \"spiral\", centre = [0.0, 0.0], radius = 0.5, angular_rate = 1.0, phase = nan }", "phase", "finite"),
        ("spiral radial_rate inf", "motion = { kind = \"spiral\", centre = [0.0, 0.0], radius = 0.5, angular_rate = 1.0, radial_rate = -inf }", "radial_rate", "finite"),
        ("spiral with velocity", "motion = { kind = \"spiral\", centre = [0.0, 0.0], radius = 0.5, angular_rate = 1.0, velocity = [1.0, 0.0] }", "velocity", "does not apply"),
        ("path waypoints missing", "motion = { kind = \"path\" }", "waypoints", "missing"),
        ("path waypoints empty", "motion = { kind = \"path\", waypoints = [] }", "waypoints", "at least one"),
        ("path times not increasing", "motion = { kind = \"path\", waypoints = [[1.0, 3.0, 3.0], [1.0, 4.0, 4.0]] }", "waypoints[1][0]", "increase strictly"),
        ("path waypoint 2 entries", "motion = { kind = \"path\", waypoints = [[0.0, 3.0, 3.0], [1.0, 4.0]] }", "waypoints[1]", "must have 3 entries"),
        ("path waypoint nan", "motion = { kind = \"path\", waypoints = [[0.0, nan, 3.0]] }", "waypoints[0][1]", "finite"),
        ("path with turn_rate", "motion = { kind = \"path\", waypoints = [[0.0, 3.0, 3.0]], turn_rate = 1.0 }", "turn_rate", "does not apply"),
    ];
    for &(label, line, key, msg) in cases {
        c.push(label, moving(line), &format!("{m}.{key}"), msg);
    }
    c.push(
        "motion as array",
        moving("motion = [1.0, 2.0]"),
        m,
        "expected a table",
    );
    c.push(
        "third obstacle velocity missing",
        append(
            &moving(""),
            "[[obstacles]]\npolygon = [[5.0, 3.0], [6.0, 3.0], [5.0, 4.0]]\n\
             [[obstacles]]\npolygon = [[3.0, 5.0], [4.0, 5.0], [3.0, 6.0]]\n\
             motion = { kind = \"constant_velocity\" }",
        ),
        "obstacles[2].motion.velocity",
        "missing",
    );
    c.push(
        "appears_at negative",
        moving("appears_at = -1.0"),
        "obstacles[0].appears_at",
        "≥ 0",
    );
    c.push(
        "appears_at nan",
        moving("appears_at = nan"),
        "obstacles[0].appears_at",
        "finite",
    );
    c.push(
        "appears_at string",
        moving("appears_at = \"later\""),
        "obstacles[0].appears_at",
        "invalid type",
    );
    let tracker: &[(&str, &str, &str, &'static str)] = &[
        (
            "tracker position_noise zero",
            "position_noise = 0.0",
            "position_noise",
            "must be positive",
        ),
        (
            "tracker position_noise nan",
            "position_noise = nan",
            "position_noise",
            "finite",
        ),
        (
            "tracker process_noise negative",
            "process_noise = -0.5",
            "process_noise",
            "≥ 0",
        ),
        (
            "tracker angle_noise negative",
            "angle_noise = -0.1",
            "angle_noise",
            "must be positive",
        ),
        (
            "tracker angle_process_noise inf",
            "angle_process_noise = inf",
            "angle_process_noise",
            "finite",
        ),
        (
            "tracker unknown key",
            "velocity_noise = 1.0",
            "velocity_noise",
            "unknown field",
        ),
        (
            "tracker position_noise string",
            "position_noise = \"small\"",
            "position_noise",
            "invalid type",
        ),
    ];
    for &(label, line, key, msg) in tracker {
        c.push(
            label,
            append(CONVEX, &format!("[tracker]\n{line}")),
            &format!("tracker.{key}"),
            msg,
        );
    }
    c.push(
        "tracker as array of tables",
        append(CONVEX, "[[tracker]]\nposition_noise = 0.02"),
        "tracker",
        "expected a table",
    );
}

fn all_cases() -> Vec<Case> {
    let mut c = Cases::default();
    missing_keys(&mut c);
    wrong_types(&mut c);
    unknown_keys(&mut c);
    non_finite(&mut c);
    bad_values(&mut c);
    syntax(&mut c);
    dynamic(&mut c);
    extents(&mut c);
    sensor_kinds(&mut c);
    world(&mut c);
    c.0
}

/// The range-only, bearing-only and unlabelled sensor kinds, the field of view, the detection
/// probability and the mode-aware planner's `[modes]` (issue 14).
fn sensor_kinds(c: &mut Cases) {
    let pos = "must be positive";
    let kind = |text: &str, k: &str| add(text, SENSOR, &format!("kind = \"{k}\""));
    c.push(
        "range_only with a bearing",
        kind(CONVEX, "range_only"),
        "sensor.bearing",
        "does not apply: the range_only sensor has no such reading",
    );
    c.push(
        "bearing_only with a range",
        kind(CONVEX, "bearing_only"),
        "sensor.range",
        "does not apply: the bearing_only sensor has no such reading",
    );
    c.push(
        "range_only without range",
        kind(
            &del(&del(CONVEX, SENSOR, "range"), SENSOR, "bearing"),
            "range_only",
        ),
        "sensor.range",
        "missing: `{ sigma0 = .., kappa = .. }` of the range_only sensor",
    );
    c.push(
        "bearing_only without bearing",
        kind(
            &del(&del(CONVEX, SENSOR, "range"), SENSOR, "bearing"),
            "bearing_only",
        ),
        "sensor.bearing",
        "missing",
    );
    c.push(
        "unlabelled without max_range",
        kind(CONVEX, "unlabelled"),
        "sensor.max_range",
        "unlabelled landmarks need a range limit",
    );
    let unlabelled = add(&kind(CONVEX, "unlabelled"), SENSOR, "max_range = 2.0");
    c.push(
        "unlabelled detection_probability 1",
        add(&unlabelled, SENSOR, "detection_probability = 1.0"),
        "sensor.detection_probability",
        "must lie in (0, 1)",
    );
    c.push(
        "unlabelled detection_probability 0",
        add(&unlabelled, SENSOR, "detection_probability = 0.0"),
        "sensor.detection_probability",
        pos,
    );
    c.push(
        "unlabelled detection_probability nan",
        add(&unlabelled, SENSOR, "detection_probability = nan"),
        "sensor.detection_probability",
        "finite",
    );
    c.push(
        "detection_probability on a labelled sensor",
        add(CONVEX, SENSOR, "detection_probability = 0.9"),
        "sensor.detection_probability",
        "only applies to kind = \"unlabelled\"",
    );
    c.push(
        "sensor.kind unknown",
        kind(CONVEX, "sonar"),
        "sensor.kind",
        "unknown sensor \"sonar\"",
    );
    c.push(
        "sensor.params on a shipped kind",
        append(CONVEX, "[sensor.params]\ngain = 1.0"),
        "sensor.params",
        "only applies to a registered sensor kind",
    );
    c.push(
        "field_of_view on the point robot",
        add(CONVEX, SENSOR, "field_of_view = 2.0"),
        "sensor.field_of_view",
        "needs a robot model with a heading",
    );
    c.push(
        "mecanum: field_of_view beyond 2 pi",
        add(YOUBOT, SENSOR, "field_of_view = 7.0"),
        "sensor.field_of_view",
        "at most 2π",
    );
    c.push(
        "mecanum: field_of_view zero",
        add(YOUBOT, SENSOR, "field_of_view = 0.0"),
        "sensor.field_of_view",
        pos,
    );
    c.push(
        "mecanum: field_of_view inf",
        add(YOUBOT, SENSOR, "field_of_view = inf"),
        "sensor.field_of_view",
        "finite",
    );
    c.push(
        "modes.disambiguation_weight negative",
        append(CONVEX, "[modes]\ndisambiguation_weight = -1.0"),
        "modes.disambiguation_weight",
        "must be ≥ 0",
    );
    c.push(
        "modes.waypoint_standoff zero",
        append(CONVEX, "[modes]\nwaypoint_standoff = 0.0"),
        "modes.waypoint_standoff",
        pos,
    );
    c.push(
        "unknown modes key",
        append(CONVEX, "[modes]\nradius = 1.0"),
        "modes.radius",
        "unknown",
    );
}

/// World-size and barrier-exponent bounds (found by tests/integration/fuzz.rs: beyond them the plan's
/// cost was NaN) and the polygon vertex limit.
fn extents(c: &mut Cases) {
    let far = "1.0e5";
    c.push(
        "start far away",
        set(CONVEX, ROBOT, "start", &format!("[{far}, 0.0]")),
        "robot.start[0]",
        "MAX_COORDINATE",
    );
    c.push(
        "goal far away",
        set(CONVEX, GOAL, "state", &format!("[0.0, -{far}]")),
        "goal.state[1]",
        "beyond ±10000 m",
    );
    c.push(
        "landmark far away",
        set(CONVEX, L1, "position", &format!("[{far}, 1.0]")),
        "landmarks[1].position[0]",
        "MAX_COORDINATE",
    );
    c.push(
        "prior mean far away",
        set(CONVEX, C0, "mean", &format!("[0.0, {far}]")),
        "belief.initial[0].mean[1]",
        "MAX_COORDINATE",
    );
    c.push(
        "obstacle vertex far away",
        append(
            CONVEX,
            &format!("[[obstacles]]\npolygon = [[3.0, 3.0], [{far}, 3.0], [3.0, 4.0]]\n"),
        ),
        "obstacles[0].polygon[1][0]",
        "MAX_COORDINATE",
    );
    c.push(
        "waypoint far away",
        moving(&format!(
            "motion = {{ kind = \"path\", waypoints = [[0.0, 3.0, 3.0], [1.0, 3.0, {far}]] }}\n"
        )),
        "obstacles[0].motion.waypoints[1][2]",
        "MAX_COORDINATE",
    );
    c.push(
        "spiral centre far away",
        moving(&format!("motion = {{ kind = \"spiral\", centre = [{far}, 0.0], radius = 1.0, angular_rate = 0.1 }}\n")),
        "obstacles[0].motion.centre[0]",
        "MAX_COORDINATE",
    );
    let many: Vec<String> = (0..=slap::scenario::MAX_POLYGON_VERTICES)
        .map(|k| {
            let a = k as f64 / 1001.0 * std::f64::consts::TAU;
            format!("[{:.6}, {:.6}]", 3.0 + 0.5 * a.cos(), 3.0 + 0.5 * a.sin())
        })
        .collect();
    c.push(
        "too many polygon vertices",
        append(CONVEX, &format!("[[obstacles]]\npolygon = [{}]\n", many.join(", "))),
        "obstacles[0].polygon",
        "1001 vertices exceed the limit 1000 (a resource bound: the compile-time constant slap::scenario::MAX_POLYGON_VERTICES",
    );
    c.push(
        "barrier exponent too large",
        add(CONVEX, PLANNER, "barrier = { q = 1000.0 }"),
        "planner.barrier.q",
        "must lie in [1, 100], got 1000",
    );
}

fn file_for(label: &str) -> PathBuf {
    let stem: String = label
        .chars()
        .map(|ch| if ch.is_ascii_alphanumeric() { ch } else { '_' })
        .collect();
    PathBuf::from(format!("bad/{stem}.toml"))
}

/// Checks one error; returns a description of what is wrong with it, if anything.
fn judge(
    label: &str,
    path: &Path,
    want_key: &str,
    want_msg: &str,
    got: Result<(), Error>,
) -> Option<String> {
    let e = match got {
        Ok(()) => return Some(format!("{label}: accepted")),
        Err(e) => e,
    };
    let shown = e.to_string();
    match &e {
        Error::Scenario { file, key, message } => {
            let mut problems = Vec::new();
            if file != path {
                problems.push(format!("file {} (want {})", file.display(), path.display()));
            }
            if key != want_key {
                problems.push(format!("key `{key}` (want `{want_key}`)"));
            }
            if !message.contains(want_msg) {
                problems.push(format!("message lacks {want_msg:?}"));
            }
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            if !shown.contains(&name) || !shown.contains(&format!("`{want_key}`")) {
                problems.push("display lacks file or key".to_string());
            }
            if shown.contains('\n') {
                problems.push("display spans several lines".to_string());
            }
            (!problems.is_empty()).then(|| format!("{label}: {} — {shown}", problems.join("; ")))
        }
        other => Some(format!("{label}: wrong variant: {other:?}")),
    }
}

#[test]
fn shipped_scenarios_are_valid() {
    for (text, name) in [
        (CONVEX, "convex.toml"),
        (YOUBOT, "youbot_convex.toml"),
        (include_str!("../../scenarios/dynamic.toml"), "dynamic.toml"),
        (include_str!("../../scenarios/spiral.toml"), "spiral.toml"),
        (include_str!("../../scenarios/appear.toml"), "appear.toml"),
        (
            include_str!("../../scenarios/mirror_beacons.toml"),
            "mirror_beacons.toml",
        ),
        (
            include_str!("../../scenarios/twin_corridor.toml"),
            "twin_corridor.toml",
        ),
    ] {
        let path = PathBuf::from(name);
        if let Err(e) = scenario::from_toml(text, &path) {
            panic!("{name}: {e}");
        }
    }
}

/// The TOML blocks of docs/scenario-format.md: the first is the shipped convex.toml verbatim,
/// the last is a complete scenario that must validate.
#[test]
fn documented_examples_match_and_validate() {
    let doc = include_str!("../../docs/scenario-format.md");
    let blocks: Vec<&str> = doc
        .split("```toml\n")
        .skip(1)
        .filter_map(|b| b.split("```").next())
        .collect();
    assert!(blocks.len() >= 2);
    assert_eq!(
        blocks[0], CONVEX,
        "the worked example must be scenarios/convex.toml"
    );
    let full = blocks[blocks.len() - 1];
    if let Err(e) = scenario::from_toml(full, Path::new("docs/scenario-format.md")) {
        panic!("full example: {e}");
    }
}

#[test]
fn every_malformed_scenario_names_file_and_key() {
    let cases = all_cases();
    assert!(cases.len() >= 200, "only {} cases", cases.len());
    let mut labels: Vec<&str> = cases.iter().map(|c| c.label.as_str()).collect();
    labels.sort_unstable();
    labels.dedup();
    assert_eq!(labels.len(), cases.len(), "case labels must be unique");
    let mut failures = Vec::new();
    for case in &cases {
        let path = file_for(&case.label);
        let got = std::panic::catch_unwind(|| scenario::from_toml(&case.text, &path).map(|_| ()));
        let got = match got {
            Ok(r) => r,
            Err(_) => {
                failures.push(format!("{}: panicked", case.label));
                continue;
            }
        };
        if let Err(e) = &got {
            println!("{:<45} {e}", case.label);
        }
        if let Some(f) = judge(&case.label, &path, &case.key, case.message, got) {
            failures.push(f);
        }
    }
    println!("{} malformed scenarios checked", cases.len());
    assert!(
        failures.is_empty(),
        "{} of {} cases wrong:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn load_reports_the_path_for_files_on_disk() {
    let dir = temp_dir("load");
    // A value error through `load`.
    let bad = dir.join("zero_dt.toml");
    std::fs::write(&bad, set(CONVEX, Sec::Top, "dt", "0.0")).unwrap();
    let r = scenario::load(&bad).map(|_| ());
    assert_eq!(
        judge("load zero dt", &bad, "dt", "must be positive", r),
        None
    );
    // Binary garbage (not UTF-8) is a scenario error, not an I/O failure.
    let garbage = dir.join("garbage.toml");
    let bytes: Vec<u8> = (0..512u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8 | 0x80)
        .collect();
    std::fs::write(&garbage, &bytes).unwrap();
    let r = scenario::load(&garbage).map(|_| ());
    assert_eq!(
        judge("binary garbage", &garbage, "<file>", "UTF-8", r),
        None
    );
    // Valid UTF-8 after a byte-order mark is fine.
    let bom = dir.join("bom.toml");
    std::fs::write(&bom, format!("\u{feff}{CONVEX}")).unwrap();
    if let Err(e) = scenario::load(&bom) {
        panic!("BOM: {e}");
    }
    // A missing file is an I/O error naming the path.
    let missing = dir.join("does_not_exist.toml");
    match scenario::load(&missing) {
        Err(Error::Io { path, .. }) => assert_eq!(path, missing),
        Err(e) => panic!("missing file: wrong error {e:?}"),
        Ok(_) => panic!("missing file accepted"),
    }
    let shown = scenario::load(&missing)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(shown.contains("does_not_exist.toml"), "{shown}");
    // A directory instead of a file.
    assert!(matches!(scenario::load(&dir), Err(Error::Io { .. })));
    std::fs::remove_dir_all(&dir).unwrap();
}
