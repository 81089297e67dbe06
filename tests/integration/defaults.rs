//! The defaults table of `docs/scenario-format.md` against the code.
//!
//! Every row of the page's key tables whose default is one TOML literal (`` `0.9` ``,
//! `` `"map"` ``, `` `0` (off) ``) is checked twice on a small scenario that leaves the key
//! out: writing the documented default explicitly must give the same validated scenario,
//! and writing another valid value must give a different one (so the comparison can see
//! the key at all). A row whose default is a description (`min(5, horizon)`, "none") is
//! counted as described; a table the test does not know, or a literal default it cannot
//! check, fails the test until it is mapped here.

use slap::nalgebra::DMatrix;
use slap::scenario::{self, Scenario};
use std::collections::BTreeMap;
use std::path::Path;
use toml::{Table, Value};

use crate::common;
use common::temp_dir;

const DOC: &str = include_str!("../../docs/scenario-format.md");

/// Everything a validated scenario holds that a setting can change, as text: the fields,
/// and for the motion model (a trait object) one step, its Jacobians and its bound.
fn fingerprint(s: &Scenario) -> String {
    let m = &s.robot.model;
    let (nx, nu) = (m.state_dim(), m.control_dim());
    let x = &[0.1, 0.2, 0.3][..nx];
    let u = &[0.3, -0.2, 0.5, 0.1][..nu];
    let mut next = vec![0.0; nx];
    m.step(x, u, 0.1, &mut next);
    let (mut a, mut b) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
    m.jacobians(x, u, 0.1, &mut a, &mut b);
    format!(
        "{s:?}\nstep {next:?} {a:?} {b:?} {:?} {:?}\ntracker {:?}\nmodes {:?}\nsensor {:?}\n\
         barrier {:?}\nhomotopy {:?}\nowner {:?}\nmargin layers {:?}\nparticles {}",
        m.saturation(),
        m.max_planar_speed(),
        s.tracker,
        s.modes,
        s.sensor.as_range_bearing(),
        s.barrier_frames,
        s.homotopy_ellipses,
        s.ellipse_owner,
        s.margin_layers,
        s.max_output_particles,
    )
}

/// The smallest point-robot scenario: every key the page marks as required, one static
/// obstacle (so the barrier and cover keys matter) and one landmark.
const POINT: &str = r#"
name = "defaults"
dt = 0.1
max_steps = 50
[robot]
model = "holonomic2d"
start = [0.0, 0.0]
process_noise = 0.02
u_max = 1.0
[belief]
particles = 50
[[belief.initial]]
mean = [0.0, 0.0]
std = [0.1, 0.1]
[goal]
state = [2.0, 0.0]
radius = 0.2
probability = 0.9
[sensor]
range = { sigma0 = 0.01, kappa = 0.05 }
bearing = { sigma0 = 0.01, kappa = 0.05 }
[[landmarks]]
position = [1.0, 1.0]
[[obstacles]]
polygon = [[0.8, -0.6], [1.2, -0.6], [1.2, -0.3], [0.8, -0.3]]
[planner]
horizon = 30
info_weight = 1.0
"#;

/// The mecanum base in place of the point robot.
fn mecanum(base: &mut Value) {
    let robot = base["robot"].as_table_mut().unwrap();
    robot.remove("u_max");
    robot.insert("model".into(), "mecanum".into());
    robot.insert("omega_max".into(), 20.0.into());
    robot.insert("start".into(), floats(&[0.0, 0.0, 0.0]));
    base["goal"]["state"] = floats(&[2.0, 0.0, 0.0]);
    base["belief"]["initial"][0]["mean"] = floats(&[0.0, 0.0, 0.0]);
    base["belief"]["initial"][0]["std"] = floats(&[0.1, 0.1, 0.05]);
}

fn floats(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|&x| x.into()).collect())
}

fn parse_value(text: &str) -> Option<Value> {
    toml::from_str::<Table>(&format!("v = {text}"))
        .ok()?
        .remove("v")
}

/// The obstacle moves with the given motion table (its required keys only).
fn moving(base: &mut Value, motion: &str) {
    base["obstacles"][0]
        .as_table_mut()
        .unwrap()
        .insert("motion".into(), parse_value(motion).unwrap());
}

/// How to change the base scenario so that a table's keys take effect.
type Adapt = fn(&mut Value, &Path);

fn none(_: &mut Value, _: &Path) {}

/// A 3 m × 3 m map around the base scenario with one occupied and one unknown cell, and an
/// L-shaped obstacle whose cover the cover bounds decide (one ellipse would swallow the
/// corner).
fn with_map(base: &mut Value, dir: &Path) {
    let (w, h) = (30, 30);
    let mut cells = vec![254u8; w * h];
    cells[28 * w + 28] = 0; // occupied, near (2.35, -1.35)
    cells[w + 1] = 128; // unknown, near (-0.35, 1.35)
    let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
    pgm.extend(cells);
    std::fs::write(dir.join("m.pgm"), pgm).unwrap();
    std::fs::write(
        dir.join("m.yaml"),
        "image: m.pgm\nresolution: 0.1\norigin: [-0.5, -1.5, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
    )
    .unwrap();
    base["obstacles"][0]["polygon"] = parse_value(
        "[[0.6, -1.0], [1.4, -1.0], [1.4, -0.9], [0.7, -0.9], [0.7, -0.3], [0.6, -0.3]]",
    )
    .unwrap();
    base.as_table_mut()
        .unwrap()
        .insert("world".into(), parse_value("{ map = \"m.yaml\" }").unwrap());
}

fn cv(b: &mut Value, _: &Path) {
    moving(
        b,
        r#"{ kind = "constant_velocity", velocity = [0.0, 0.1] }"#,
    )
}

/// The path in a scenario of the table at (heading, index of the table under it, motion
/// kind of the row), and how the base scenario must change for its keys to take effect.
fn section(heading: &str, index: usize, kind: Option<&str>) -> Option<(&'static str, Adapt)> {
    Some(match (heading, index) {
        ("Top level", 0) => ("", none),
        ("`[robot]`", 0 | 1) => ("robot", none),
        ("`[robot]`", 2) => ("robot", |b, _| mecanum(b)),
        ("`[belief]` and `[[belief.initial]]`", 0) => ("belief", none),
        ("`[belief]` and `[[belief.initial]]`", 1) => ("belief.initial.0", none),
        ("`[goal]`", 0) => ("goal", none),
        ("`[sensor]`", 0) => ("sensor", none),
        ("`[sensor]`", 1) => ("sensor.range", none),
        ("`[[landmarks]]`", 0) => ("landmarks.0", none),
        ("`[[obstacles]]`", 0) => ("obstacles.0", none),
        ("`[[obstacles]]`", 1) => match kind? {
            "\"constant_velocity\"" => ("obstacles.0.motion", cv),
            "\"spiral\"" => ("obstacles.0.motion", |b, _| {
                moving(
                    b,
                    r#"{ kind = "spiral", centre = [1.0, -0.45], radius = 0.2, angular_rate = 0.5 }"#,
                )
            }),
            "\"path\"" => ("obstacles.0.motion", |b, _| {
                moving(b, r#"{ kind = "path", waypoints = [[0.0, 1.0, -0.45]] }"#)
            }),
            _ => return None,
        },
        ("`[world]`", 0) => ("world", with_map),
        ("`[tracker]`", 0) => ("tracker", cv),
        ("`[planner]`", 0) => ("planner", none),
        ("`[planner.barrier]`", 0) => ("planner.barrier", none),
        ("`[planner.solver]`", 0) => ("planner.solver", none),
        ("`[planner.margin]`", 0) => ("planner.margin", none),
        ("`[planner.clearance]`", 0) => ("planner.clearance", none),
        ("`[modes]`", 0) => ("modes", none),
        ("`[output]`", 0) => ("output", none),
        _ => return None,
    })
}

/// Keys whose documented default is checked (writing it changes nothing) but for which no
/// other value can be shown to matter on the base scenario, with why.
const NO_ALTERNATIVE: &[(&str, &str)] = &[
    (
        "belief.initial.0.weight",
        "a single component's weight must be 1",
    ),
    (
        "belief.initial.0.kind",
        "a uniform component needs low/high instead of mean/std",
    ),
    (
        "sensor.kind",
        "every other kind refuses or needs other keys",
    ),
    // The unlabelled sensor is not a range-bearing sensor, so the fingerprint cannot read
    // its detection probability; the sensor's own tests (model::landmarks) use it.
    (
        "sensor.detection_probability",
        "not visible through Scenario",
    ),
];

/// Keys that only take effect together with another key.
fn companion(path: &str, key: &str, root: &mut Value) {
    let t = table_at(root, path);
    match (path, key) {
        ("sensor", "softmin_temperature") => {
            t.insert("info_aggregation".into(), "softmin".into());
        }
        ("sensor", "detection_probability") => {
            t.insert("kind".into(), "unlabelled".into());
            t.insert("max_range".into(), 5.0.into());
        }
        _ => {}
    }
}

/// The table at a dotted path of a scenario (a number indexes an array of tables),
/// created where missing.
fn table_at<'a>(root: &'a mut Value, path: &str) -> &'a mut Table {
    let mut cur = root;
    for part in path.split('.').filter(|p| !p.is_empty()) {
        cur = match cur {
            Value::Array(a) => &mut a[part.parse::<usize>().unwrap()],
            Value::Table(t) => t
                .entry(part.to_string())
                .or_insert_with(|| Value::Table(Table::new())),
            other => panic!("`{path}`: {part} under {other}"),
        };
    }
    match cur {
        Value::Table(t) => t,
        other => panic!("`{path}` is {other}, not a table"),
    }
}

/// One row of a key table of the page.
struct Row {
    line: usize,
    heading: String,
    table: usize,
    kind: Option<String>,
    key: String,
    default: String,
    valid: String,
}

/// A table row's cells; a `|` inside backticks belongs to its cell.
fn cells(line: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut code = false;
    for c in line
        .trim()
        .trim_start_matches('|')
        .trim_end_matches('|')
        .chars()
    {
        match c {
            '`' => {
                code = !code;
                out.last_mut().unwrap().push(c);
            }
            '|' if !code => out.push(String::new()),
            _ => out.last_mut().unwrap().push(c),
        }
    }
    out.into_iter().map(|c| c.trim().to_string()).collect()
}

/// Every row of every table with a `default` column, outside code blocks.
fn rows() -> Vec<Row> {
    let mut out = Vec::new();
    let (mut heading, mut tables) = (String::new(), 0usize);
    let mut columns: Option<(usize, usize, usize, Option<usize>)> = None;
    let mut kind = None;
    let mut code = false;
    for (i, line) in DOC.lines().enumerate() {
        if line.starts_with("```") {
            code = !code;
            continue;
        }
        if code {
            continue;
        }
        if let Some(h) = line.strip_prefix("## ").or(line.strip_prefix("### ")) {
            heading = h.trim().to_string();
            tables = 0;
            columns = None;
            continue;
        }
        if !line.starts_with('|') {
            columns = None;
            continue;
        }
        let c = cells(line);
        if c.iter().all(|x| x.chars().all(|ch| ch == '-')) {
            continue;
        }
        match columns {
            None => {
                let find = |name: &str| c.iter().position(|x| x == name);
                if let (Some(k), Some(d), Some(v)) = (find("key"), find("default"), find("valid")) {
                    columns = Some((k, d, v, find("`kind`")));
                    kind = None;
                    tables += 1;
                }
            }
            Some((k, d, v, kc)) => {
                if let Some(kc) = kc {
                    if !c[kc].is_empty() {
                        kind = Some(c[kc].trim_matches('`').to_string());
                    }
                }
                out.push(Row {
                    line: i + 1,
                    heading: heading.clone(),
                    table: tables - 1,
                    kind: kind.clone(),
                    key: c[k].trim_matches('`').to_string(),
                    default: c[d].clone(),
                    valid: c[v].clone(),
                });
            }
        }
    }
    out
}

/// The default cell as one TOML value: `` `0.9` `` or `` `0` (off) ``; `None` for a
/// description.
fn literal(cell: &str) -> Option<Value> {
    let rest = cell.strip_prefix('`')?;
    let end = rest.find('`')?;
    let after = rest[end + 1..].trim();
    if !(after.is_empty() || after.starts_with('(')) {
        return None;
    }
    parse_value(&rest[..end])
}

/// Other values to try in place of `v`, nearest first; strings from the `valid` cell.
fn alternatives(v: &Value, valid: &str) -> Vec<Value> {
    match v {
        // An integer literal may document an f64 key (`0` (off)): floats are tried too.
        Value::Integer(i) => [i + 1, i * 2, i - 1]
            .into_iter()
            .filter(|x| x != i)
            .map(Value::Integer)
            .chain([0.1, 0.5].map(|d| Value::Float(*i as f64 + d)))
            .collect(),
        Value::Float(f) => [f * 1.5, f * 0.5, f + 0.1, f + 1.0, f - 0.1]
            .into_iter()
            .filter(|x| x != f)
            .map(Value::Float)
            .collect(),
        Value::Boolean(b) => vec![Value::Boolean(!b)],
        Value::String(s) => valid
            .split('`')
            .skip(1)
            .step_by(2)
            .filter_map(parse_value)
            .filter(|x| x.as_str().is_some_and(|x| x != s))
            .collect(),
        Value::Array(a) => vec![Value::Array(
            a.iter()
                .map(|x| x.as_float().map_or(x.clone(), |f| (f * 1.1).into()))
                .collect(),
        )],
        _ => Vec::new(),
    }
}

/// Validates the scenario `root` as a file in `dir`.
fn validate(root: &Value, dir: &Path) -> slap::Result<Scenario> {
    let path = dir.join("scenario.toml");
    std::fs::write(&path, toml::to_string(root).unwrap()).unwrap();
    scenario::load(&path)
}

#[test]
fn every_literal_default_of_the_format_page_is_the_codes_default() {
    let dir = temp_dir("defaults");
    let point: Value = toml::from_str(POINT).unwrap();
    let mut failures = Vec::new();
    let (mut checked, mut sensitive, mut described) = (0, 0, Vec::new());
    let mut no_alternative_used = BTreeMap::new();
    for row in rows() {
        let at = format!("line {} ({} `{}`)", row.line, row.heading, row.key);
        let Some((path, adapt)) = section(&row.heading, row.table, row.kind.as_deref()) else {
            failures.push(format!(
                "{at}: table {} of this heading is not mapped",
                row.table
            ));
            continue;
        };
        let Some(default) = literal(&row.default) else {
            described.push(format!("{path}.{}", row.key));
            continue;
        };
        let name = if path.is_empty() {
            row.key.clone()
        } else {
            format!("{path}.{}", row.key)
        };
        let mut base = point.clone();
        adapt(&mut base, &dir);
        companion(path, &row.key, &mut base);
        let reference = match validate(&base, &dir) {
            Ok(s) => fingerprint(&s),
            Err(e) => panic!("{at}: the base scenario does not validate: {e}"),
        };
        let mut with = base.clone();
        table_at(&mut with, path).insert(row.key.clone(), default.clone());
        match validate(&with, &dir) {
            Ok(s) if fingerprint(&s) == reference => checked += 1,
            Ok(_) => failures.push(format!(
                "{at}: writing the documented default {default} changes the validated scenario"
            )),
            Err(e) => failures.push(format!(
                "{at}: the documented default {default} is refused: {e}"
            )),
        }
        let mut seen = false;
        let mut valid_alternative = false;
        for alt in alternatives(&default, &row.valid) {
            let mut other = base.clone();
            table_at(&mut other, path).insert(row.key.clone(), alt);
            if let Ok(s) = validate(&other, &dir) {
                valid_alternative = true;
                if fingerprint(&s) != reference {
                    seen = true;
                    break;
                }
            }
        }
        if seen {
            sensitive += 1;
        } else if let Some((_, why)) = NO_ALTERNATIVE.iter().find(|(k, _)| *k == name) {
            no_alternative_used.insert(name.clone(), *why);
        } else {
            failures.push(format!(
                "{at}: no other value of `{name}` changes the validated scenario (valid \
                 alternative found: {valid_alternative}), so its default cannot be checked"
            ));
        }
    }
    for (k, _) in NO_ALTERNATIVE {
        if !no_alternative_used.contains_key(*k) {
            failures.push(format!(
                "NO_ALTERNATIVE lists `{k}`, which is now checked or gone"
            ));
        }
    }
    eprintln!(
        "{checked} literal defaults checked ({sensitive} shown to matter), {} described: {}",
        described.len(),
        described.join(", ")
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // The page has about sixty literal defaults; far fewer means the parser lost tables.
    assert!(checked >= 50, "only {checked} literal defaults found");
}

#[test]
fn the_table_parser_reads_cells_with_bars_inside_code() {
    let c = cells("| `omega_max` | f64 | rad/s | required | > 0 | bound `|ω_j| ≤ ω` |");
    assert_eq!(c.len(), 6);
    assert_eq!(c[5], "bound `|ω_j| ≤ ω`");
    assert_eq!(literal("`0` (off)"), Some(Value::Integer(0)));
    assert_eq!(literal("`\"map\"`"), Some(Value::String("map".into())));
    assert_eq!(literal("`min(5, horizon)`"), None);
    assert_eq!(literal("`1` for every control"), None);
    assert_eq!(literal("none"), None);
}
