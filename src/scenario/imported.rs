//! `slap import`: a complete scenario file around a Gazebo world or a ROS map (the readers
//! are `crate::import`, below the scenario layer; this writer builds the scenario).

use std::path::{Path, PathBuf};

use super::spec::{BarrierSpec, LandmarkSpec, ObstacleSpec, ScenarioSpec, WorldSpec};
use crate::{Error, Result};

use crate::import::{read_gazebo, UnknownCells};

/// Where the obstacles come from.
#[derive(Debug, Clone, PartialEq)]
pub enum ImportSource {
    /// A Gazebo world: its footprints are written into the scenario as `[[obstacles]]`.
    Gazebo(PathBuf),
    /// A `map_server` YAML file: the scenario names it in `[world] map` (relative to the
    /// scenario file), and the cells become obstacles whenever the scenario is loaded.
    Map(PathBuf),
}

/// What `slap import` is told besides the file.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportOptions {
    /// Where the obstacles come from.
    pub source: ImportSource,
    /// The robot's start `[x, y]` (m).
    pub start: [f64; 2],
    /// The goal `[x, y]` (m).
    pub goal: [f64; 2],
    /// Landmarks `[x, y]` (m).
    pub landmarks: Vec<[f64; 2]>,
    /// Body radius (m) of the point robot. Default [`DEFAULT_BODY_RADIUS`].
    pub body_radius: f64,
    /// Goal region radius (m), the goal tolerance of a navigation task (`[goal] radius`);
    /// `None` keeps the 0.15 m of [`ScenarioSpec::point_robot`].
    pub goal_radius: Option<f64>,
    /// Unknown map cells as occupied (default) or free.
    pub unknown: UnknownCells,
    /// The scenario's name (default: the file stem).
    pub name: Option<String>,
}

/// Body radius (m) of an imported scenario's robot unless `--body-radius` says otherwise.
pub const DEFAULT_BODY_RADIUS: f64 = 0.25;

/// Control period (s) of an imported scenario.
pub const IMPORT_DT: f64 = 0.2;

/// `[planner.barrier]` of an imported scenario: the barrier weight `M` of the shipped
/// scenarios with obstacles (`docs/barrier.md`, "Defaults, and how they were chosen").
pub const IMPORT_BARRIER_M: f64 = 10.0;
/// The axis-term weight of the shipped scenarios with obstacles (with the code's default of
/// 1 the axis points' `1/d²` dominates a map's cost: 8 690 of 8 902 on a BARN world).
pub const IMPORT_AXIS_WEIGHT: f64 = 0.01;
/// Reach (m) of the axis term, so that a segment's barrier only involves the ellipses near
/// it and a plan's cost does not grow with the map (`docs/barrier.md`, "Reach and the
/// spatial index"; the value is chosen in `docs/barn.md`, "The import's barrier").
pub const IMPORT_REACH: f64 = 0.5;

/// What an import produced, for the CLI's report.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportReport {
    /// Obstacles written (Gazebo) or derived from the map at load time.
    pub obstacles: usize,
    /// Ellipses of their covers (for the body radius).
    pub ellipses: usize,
    /// Geometry not imported, with reasons (Gazebo).
    pub skipped: Vec<String>,
}

/// The scenario spec `slap import` writes to `out` (relative paths in it are relative to
/// `out`'s directory), checked by validating it as if read from `out`.
///
/// The defaults are [`ScenarioSpec::point_robot`]'s except: `dt` = [`IMPORT_DT`],
/// `robot.radius` = the body radius, `max_steps` = max(300, 3 K), the landmarks given, and
/// `[planner.barrier]` with `M` = [`IMPORT_BARRIER_M`], `axis_weight` =
/// [`IMPORT_AXIS_WEIGHT`] and `reach` = [`IMPORT_REACH`].
///
/// # Errors
/// The importer's errors (as [`Error::Import`]); [`Error::Scenario`] if the scenario it
/// would write does not validate (a start or goal in an obstacle, a goal out of reach).
pub fn import_scenario(opts: &ImportOptions, out: &Path) -> Result<(ScenarioSpec, ImportReport)> {
    let (stem, mut spec_obstacles, world, skipped) = match &opts.source {
        ImportSource::Gazebo(path) => {
            let w = read_gazebo(path)?;
            let obstacles = w
                .obstacles
                .into_iter()
                .map(|o| ObstacleSpec {
                    name: Some(o.name),
                    ..ObstacleSpec::polygon(o.polygon)
                })
                .collect();
            (file_stem(path), obstacles, None, w.skipped)
        }
        ImportSource::Map(path) => {
            let world = WorldSpec {
                map: Some(relative_to(path, out)),
                unknown: Some(opts.unknown),
                ..WorldSpec::default()
            };
            (file_stem(path), Vec::new(), Some(world), Vec::new())
        }
    };
    let name = opts.name.clone().unwrap_or(stem);
    let mut spec = ScenarioSpec::point_robot(&name, opts.start, opts.goal);
    spec.dt = IMPORT_DT;
    let speed = spec.robot.u_max.unwrap_or(1.0);
    let distance = (opts.goal[0] - opts.start[0]).hypot(opts.goal[1] - opts.start[1]);
    spec.planner.horizon = ScenarioSpec::default_horizon(distance, speed, IMPORT_DT);
    spec.max_steps = (3 * spec.planner.horizon).max(300);
    spec.robot.radius = Some(opts.body_radius);
    spec.planner.barrier = Some(BarrierSpec {
        m: Some(IMPORT_BARRIER_M),
        axis_weight: Some(IMPORT_AXIS_WEIGHT),
        reach: Some(IMPORT_REACH),
        ..BarrierSpec::default()
    });
    if let Some(r) = opts.goal_radius {
        spec.goal.radius = r;
    }
    spec.landmarks = opts
        .landmarks
        .iter()
        .map(|&position| LandmarkSpec { position })
        .collect();
    spec.obstacles.append(&mut spec_obstacles);
    spec.world = world;
    let scenario = super::validate(&spec, out)?;
    Ok((
        spec,
        ImportReport {
            obstacles: scenario.world.obstacles.len(),
            ellipses: scenario.homotopy_ellipses.len(),
            skipped,
        },
    ))
}

/// Writes `spec` as TOML to `out` with a header comment saying where it came from.
///
/// # Errors
/// [`Error::Io`] if the file cannot be written.
pub fn write_scenario(spec: &ScenarioSpec, out: &Path, origin: &str) -> Result<()> {
    let body = spec.to_toml()?;
    let text = format!(
        "# Written by `slap import` from {origin}.\n# Every key not written here is at its documented default (docs/scenario-format.md).\n{body}"
    );
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| Error::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::write(out, text).map_err(|source| Error::Io {
        path: out.to_path_buf(),
        source,
    })
}

fn file_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.trim().is_empty())
        .unwrap_or_else(|| "imported".into())
}

/// `target` as a path relative to the directory of `file` when both can be resolved,
/// otherwise `target` made absolute (or as given).
fn relative_to(target: &Path, file: &Path) -> String {
    let abs = |p: &Path| -> Option<PathBuf> {
        if p.is_absolute() {
            Some(p.to_path_buf())
        } else {
            std::env::current_dir().ok().map(|d| d.join(p))
        }
    };
    let normal = |p: PathBuf| -> PathBuf {
        let mut out = PathBuf::new();
        for c in p.components() {
            match c {
                std::path::Component::CurDir => {}
                std::path::Component::ParentDir => {
                    out.pop();
                }
                c => out.push(c),
            }
        }
        out
    };
    let (Some(t), Some(f)) = (abs(target), abs(file)) else {
        return target.to_string_lossy().into_owned();
    };
    let (t, f) = (normal(t), normal(f));
    let dir = f.parent().map(Path::to_path_buf).unwrap_or_default();
    let tc: Vec<_> = t.components().collect();
    let dc: Vec<_> = dir.components().collect();
    let common = tc.iter().zip(&dc).take_while(|(a, b)| a == b).count();
    // Only the root in common: an absolute path reads better than a climb to the root.
    if common <= usize::from(t.has_root()) {
        return t.to_string_lossy().into_owned();
    }
    let mut rel = PathBuf::new();
    for _ in common..dc.len() {
        rel.push("..");
    }
    for c in &tc[common..] {
        rel.push(c);
    }
    rel.to_string_lossy().into_owned()
}
