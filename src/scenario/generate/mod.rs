//! Generated scenarios: the robustness suite of `docs/robustness.md` (issue 13).
//!
//! A *family* describes a kind of world a new user would plausibly write — the ranges of
//! time step, horizon, speed, noise, landmarks, priors and obstacles are drawn, not tuned to
//! what is known to work. [`generate`] turns `(family, seed, index)` into one
//! [`ScenarioSpec`] that validates, bit for bit the same on every platform (portable
//! ChaCha8 draws, see `draw.rs`), with a [`ManifestEntry`] naming the parameters drawn and
//! whether the scenario can be solved at all ([`Solvability`], judged on the true polygons).
//!
//! Each index draws *attempts* from its own random stream, `index_seed(index_seed(seed,
//! index), attempt)` (SplitMix64, the derivation of `eval::run_seed`) on the family's ChaCha8
//! stream, until one validates. An attempt the family
//! cannot lay out, or that [`ScenarioSpec::validate`] or [`crate::scenario::check_free_path`]
//! refuses (e.g. the goal inside an
//! obstacle's barrier ellipse), is recorded in [`ManifestEntry::refused`] with the reason:
//! those refusals are part of what the suite measures. Hard but valid scenarios are never
//! filtered out.
//!
//! ```
//! use slap::scenario::generate::{generate, Family};
//! let a = generate(Family::Walls, 7, 3)?;
//! let b = generate(Family::Walls, 7, 3)?;
//! assert_eq!(a.spec.to_toml()?, b.spec.to_toml()?);
//! assert!(a.spec.validate().is_ok());
//! assert_eq!(a.entry.name, "walls-s7-003");
//! # Ok::<(), slap::Error>(())
//! ```

mod common;
mod draw;
mod families;
mod plane;
mod solvable;

pub use solvable::Solvability;

use crate::scenario::ScenarioSpec;
use crate::{Error, Result};
use draw::{index_seed, Draw};
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;

/// Version of the generator: bumped whenever the same `(family, seed, index)` would give a
/// different file.
pub const GENERATOR_VERSION: u32 = 1;

/// Attempts per index before [`generate`] gives up.
pub const MAX_ATTEMPTS: usize = 500;

/// A family of generated scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Family {
    /// Random start, goal and landmarks, no obstacles.
    Convex,
    /// As `convex`, every landmark at least 3 m from the goal.
    ConvexFarLandmarks,
    /// 1–6 random convex polygons between start and goal.
    Static,
    /// 1–3 long thin walls across the way, with or without a gap.
    Walls,
    /// 15–40 small convex polygons.
    Clutter,
    /// 1–4 moving obstacles (constant velocity, spiral, path), some appearing later.
    Dynamic,
    /// A two-mode prior with its modes on either side of a wall.
    TwoMode,
    /// L- and U-shaped (concave) obstacles, goals and landmarks in their pockets.
    LuShapes,
    /// The start or the goal a few centimetres from an obstacle.
    NearObstacles,
}

impl Family {
    /// Every family, in the order of the report.
    pub const ALL: [Family; 9] = [
        Family::Convex,
        Family::ConvexFarLandmarks,
        Family::Static,
        Family::Walls,
        Family::Clutter,
        Family::Dynamic,
        Family::TwoMode,
        Family::LuShapes,
        Family::NearObstacles,
    ];

    /// The name on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            Family::Convex => "convex",
            Family::ConvexFarLandmarks => "convex-far-landmarks",
            Family::Static => "static",
            Family::Walls => "walls",
            Family::Clutter => "clutter",
            Family::Dynamic => "dynamic",
            Family::TwoMode => "two-mode",
            Family::LuShapes => "lu-shapes",
            Family::NearObstacles => "near-obstacles",
        }
    }

    /// The family's ChaCha8 stream: fixed numbers, never the declaration order, so adding a
    /// family changes no other family's files.
    fn stream(self) -> u64 {
        match self {
            Family::Convex => 1,
            Family::ConvexFarLandmarks => 2,
            Family::Static => 3,
            Family::Walls => 4,
            Family::Clutter => 5,
            Family::Dynamic => 6,
            Family::TwoMode => 7,
            Family::LuShapes => 8,
            Family::NearObstacles => 9,
        }
    }

    /// Probability that a scenario of the family uses the youBot instead of the point robot.
    fn mecanum(self) -> f64 {
        match self {
            Family::Convex
            | Family::ConvexFarLandmarks
            | Family::Static
            | Family::Walls
            | Family::NearObstacles => 0.15,
            Family::Clutter | Family::Dynamic | Family::TwoMode | Family::LuShapes => 0.0,
        }
    }

    fn layout(
        self,
        d: &mut Draw,
        c: &common::Common,
    ) -> std::result::Result<common::Layout, String> {
        match self {
            Family::Convex => families::convex(d, c),
            Family::ConvexFarLandmarks => families::convex_far_landmarks(d, c),
            Family::Static => families::static_polygons(d, c),
            Family::Walls => families::walls(d, c),
            Family::Clutter => families::clutter(d, c),
            Family::Dynamic => families::dynamic(d, c),
            Family::TwoMode => families::two_mode(d, c),
            Family::LuShapes => families::lu_shapes(d, c),
            Family::NearObstacles => families::near_obstacles(d, c),
        }
    }
}

impl std::fmt::Display for Family {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Family {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Family::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Family::ALL.iter().map(|f| f.name()).collect();
                Error::InvalidInput(format!(
                    "unknown family `{s}`; the families are {}",
                    names.join(", ")
                ))
            })
    }
}

impl Serialize for Family {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// An attempt that did not become the scenario, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Refusal {
    /// Attempt number (0-based).
    pub attempt: usize,
    /// Who refused: `"generator"` (the family could not lay it out) or `"check"` (the
    /// scenario's validation, as `slap check` would).
    pub by: String,
    /// The key validation named (`goal.state`), empty for the generator.
    pub key: String,
    /// The message.
    pub message: String,
}

/// What the manifest says about one generated scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ManifestEntry {
    /// Index within the family and seed.
    pub index: usize,
    /// Scenario name, `<family>-s<seed>-<index:03>` (also the file's stem).
    pub name: String,
    /// The attempt that became the scenario.
    pub attempt: usize,
    /// The attempts before it.
    pub refused: Vec<Refusal>,
    /// The parameters drawn (names as in the scenario file where there is one).
    pub params: BTreeMap<String, Value>,
    /// Whether the scenario can be solved at all.
    pub solvability: Solvability,
}

/// A generated scenario and its manifest entry.
#[derive(Debug, Clone)]
pub struct Generated {
    /// The scenario.
    pub spec: ScenarioSpec,
    /// What the manifest records about it.
    pub entry: ManifestEntry,
}

/// `manifest.json` of `slap gen`, but for the provenance of the binary that wrote it, which
/// the command adds (`eval::Provenance` sits above `scenario` in the layers).
#[derive(Debug, Clone, Serialize)]
pub struct Manifest {
    /// `"slap gen"`.
    pub generator: String,
    /// [`GENERATOR_VERSION`].
    pub generator_version: u32,
    /// The family.
    pub family: Family,
    /// The seed.
    pub seed: u64,
    /// Number of scenarios.
    pub count: usize,
    /// One entry per scenario, by index.
    pub scenarios: Vec<ManifestEntry>,
}

/// The name of scenario `index` of `family` with `seed`.
pub fn scenario_name(family: Family, seed: u64, index: usize) -> String {
    format!("{}-s{seed}-{index:03}", family.name())
}

/// Scenario `index` of `family` with `seed`: the first attempt that lays out and validates.
///
/// # Errors
/// [`Error::InvalidInput`] if [`MAX_ATTEMPTS`] attempts are refused (naming the last
/// refusal).
pub fn generate(family: Family, seed: u64, index: usize) -> Result<Generated> {
    let name = scenario_name(family, seed, index);
    let mut refused = Vec::new();
    for attempt in 0..MAX_ATTEMPTS {
        let (spec, d) = match draw_attempt(family, seed, index, attempt) {
            Ok(drawn) => drawn,
            Err(message) => {
                refused.push(Refusal {
                    attempt,
                    by: "generator".into(),
                    key: String::new(),
                    message,
                });
                continue;
            }
        };
        // What `slap check` and `slap run` refuse: the spec's validation, then the
        // free-space verdict (a start inside a barrier ellipse, a goal walled off).
        match spec
            .validate()
            .and_then(|sc| crate::scenario::check_free_path(&sc).map(|()| sc))
        {
            Ok(sc) => {
                let solvability = solvable::solvability(&spec, &sc);
                let entry = ManifestEntry {
                    index,
                    name,
                    attempt,
                    refused,
                    params: d.into_params(),
                    solvability,
                };
                return Ok(Generated { spec, entry });
            }
            Err(e) => refused.push(refusal(attempt, &e)),
        }
    }
    let last = refused
        .last()
        .map(|r| format!("{} {}: {}", r.by, r.key, r.message))
        .unwrap_or_default();
    Err(Error::InvalidInput(format!(
        "{name}: no valid scenario in {MAX_ATTEMPTS} attempts; the last was refused by {last}"
    )))
}

/// The spec that attempt `attempt` of scenario `index` of `family` with `seed` draws, before
/// any validation: a refused attempt the manifest records ([`Refusal`]) can be rebuilt and
/// looked at (or run without the check, as a user's own loop might).
///
/// # Errors
/// [`Error::InvalidInput`] with the family's reason when it cannot lay the attempt out.
pub fn generate_attempt(
    family: Family,
    seed: u64,
    index: usize,
    attempt: usize,
) -> Result<ScenarioSpec> {
    draw_attempt(family, seed, index, attempt)
        .map(|(spec, _)| spec)
        .map_err(|why| {
            Error::InvalidInput(format!(
                "{} attempt {attempt}: {why}",
                scenario_name(family, seed, index)
            ))
        })
}

/// The spec that attempt `attempt` of scenario `index` draws (before any validation), with
/// its draw (for the parameters), or the family's reason for not laying it out.
fn draw_attempt(
    family: Family,
    seed: u64,
    index: usize,
    attempt: usize,
) -> std::result::Result<(ScenarioSpec, Draw), String> {
    let name = scenario_name(family, seed, index);
    let mut d = Draw::new(
        index_seed(index_seed(seed, index), attempt),
        family.stream(),
    );
    let c = common::common(&mut d, family.mecanum());
    let layout = family.layout(&mut d, &c)?;
    let spec = common::assemble(&mut d, &name, &c, layout);
    Ok((spec, d))
}

fn refusal(attempt: usize, e: &Error) -> Refusal {
    let (key, message) = match e {
        Error::Scenario { key, message, .. } => (key.clone(), message.clone()),
        other => (String::new(), other.to_string()),
    };
    Refusal {
        attempt,
        by: "check".into(),
        key,
        message,
    }
}

/// Scenarios `0..count` of `family` with `seed` and their manifest.
///
/// # Errors
/// As [`generate`].
pub fn generate_set(
    family: Family,
    seed: u64,
    count: usize,
) -> Result<(Vec<ScenarioSpec>, Manifest)> {
    let mut specs = Vec::with_capacity(count);
    let mut entries = Vec::with_capacity(count);
    for index in 0..count {
        let g = generate(family, seed, index)?;
        specs.push(g.spec);
        entries.push(g.entry);
    }
    let manifest = Manifest {
        generator: "slap gen".into(),
        generator_version: GENERATOR_VERSION,
        family,
        seed,
        count,
        scenarios: entries,
    };
    Ok((specs, manifest))
}
