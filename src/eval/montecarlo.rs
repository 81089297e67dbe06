//! Monte Carlo over closed-loop runs: seeds, shards, the streamed `runs.jsonl`, merging, and
//! the aggregate summary. The contract is in `docs/evaluation.md`.

use super::provenance::Provenance;
use super::seed::run_seed;
use super::stats::{MeanStats, Proportion};
use crate::controller::{BeliefKind, PolicyKind, Variant};
use crate::scenario::Scenario;
use crate::sim::{self, RunSummary, TimeStats};
use crate::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// Name of the streamed per-run file in a Monte Carlo directory.
pub const RUNS_FILE: &str = "runs.jsonl";

/// The planner a Monte Carlo runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerChoice {
    /// The scenario's planner as written (information cost included).
    Slap,
    /// The same planner with the information cost switched off (`info_weight = 0`).
    NoInfo,
    /// No optimisation: the shortest visibility path, tracked on the estimate
    /// ([`crate::controller::ShortestPathController`]).
    ShortestPath,
    /// The scenario's planner on a single-Gaussian belief updated by an EKF
    /// ([`crate::belief::GaussianBelief`]).
    Gaussian,
    /// The scenario's planner with the mode-aware information term
    /// ([`crate::planner::ModeAware`], `[modes]`); the paper's cost when the belief has one
    /// mode.
    ModeAware,
}

impl PlannerChoice {
    /// The scenario this planner runs: `scenario` itself, or a copy with `λ_I = 0`.
    pub fn apply(self, scenario: &Scenario) -> Scenario {
        let mut sc = scenario.clone();
        if self == Self::NoInfo {
            sc.planner.info_weight = 0.0;
        }
        sc
    }

    /// `slap compare`'s default list: the paper's planner and its three baselines.
    pub const ALL: [PlannerChoice; 4] =
        [Self::Slap, Self::NoInfo, Self::ShortestPath, Self::Gaussian];

    /// Every planner, the extensions included (what `--planner` accepts).
    pub const KNOWN: [PlannerChoice; 5] = [
        Self::Slap,
        Self::NoInfo,
        Self::ShortestPath,
        Self::Gaussian,
        Self::ModeAware,
    ];

    /// The closed-loop variant (controller, belief) this planner runs.
    pub fn variant(self) -> Variant {
        Variant {
            policy: match self {
                Self::ShortestPath => PolicyKind::ShortestPath,
                Self::ModeAware => PolicyKind::ModeAware,
                _ => PolicyKind::Planner,
            },
            belief: match self {
                Self::Gaussian => BeliefKind::Gaussian,
                _ => BeliefKind::Particles,
            },
        }
    }

    /// The name used on the command line and in records (`slap`, `no-info`,
    /// `shortest-path`, `gaussian`, `mode-aware`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Slap => "slap",
            Self::NoInfo => "no-info",
            Self::ShortestPath => "shortest-path",
            Self::Gaussian => "gaussian",
            Self::ModeAware => "mode-aware",
        }
    }
}

impl std::fmt::Display for PlannerChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PlannerChoice {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Self::KNOWN
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown planner `{s}` (expected slap, no-info, shortest-path, gaussian or \
                     mode-aware)"
                )
            })
    }
}

/// Slice `index` of `count` disjoint slices of the run indices: run `i` belongs to it when
/// `i mod count = index` (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which slice, `0 ≤ index < count`.
    pub index: usize,
    /// Number of slices, `≥ 1`.
    pub count: usize,
}

impl Shard {
    /// Whether run `run` belongs to this slice.
    pub fn contains(self, run: usize) -> bool {
        run % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    /// Parses `I/M` with `0 ≤ I < M`.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("shard `{s}`: expected I/M with 0 <= I < M, e.g. 0/2");
        let (i, m) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = m.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

/// What must agree for runs to belong to one experiment (and so be merged).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Experiment {
    /// Scenario name.
    pub scenario: String,
    /// `fnv1a64:<hex>` of the scenario file's bytes (see [`scenario_hash`]).
    pub scenario_hash: String,
    /// The scenario's master seed, from which every run's seed is derived.
    pub scenario_seed: u64,
    /// Planner.
    pub planner: PlannerChoice,
    /// Total number of runs of the experiment (`--runs`), over all shards.
    pub runs_requested: usize,
}

/// `fnv1a64:<16 hex digits>`, the 64-bit FNV-1a hash of `bytes` (a scenario file).
///
/// ```
/// assert_eq!(slap::eval::scenario_hash(b""), "fnv1a64:cbf29ce484222325");
/// ```
pub fn scenario_hash(bytes: &[u8]) -> String {
    let mut h: u64 = 0xCBF2_9CE4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01B3);
    }
    format!("fnv1a64:{h:016x}")
}

/// Why a run stopped, as recorded (`kind` of `RunSummary.stop_reason`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StopKind {
    /// `goal_probability_reached`, `max_steps` or `planner_error`.
    pub kind: String,
    /// The planner error, when there was one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
}

/// The part of a run's `summary` that a Monte Carlo aggregates, as read back from
/// `runs.jsonl` (non-finite numbers were written as `null` and read as `None`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// Goal test passed with the true position inside the goal region.
    pub success: bool,
    /// Why the run stopped.
    pub stop_reason: StopKind,
    /// Controls applied.
    pub steps: usize,
    /// Steps whose true motion met an obstacle.
    pub collisions: usize,
    /// Estimation error `‖p_true − p̂‖` at the end (m) (`final_error` before 0.1.0's
    /// renaming, still read).
    #[serde(alias = "final_error")]
    pub estimation_error: Option<f64>,
    /// `‖p_true − p_goal‖` at the end (m); absent in records older than the field.
    #[serde(default)]
    pub distance_to_goal: Option<f64>,
    /// Goal probability at the end.
    pub final_goal_probability: Option<f64>,
    /// True path length (m).
    pub path_length: Option<f64>,
    /// `Σ u_tᵀ V u_t` of the applied controls.
    pub effort: Option<f64>,
    /// First step at which the true mode held 95% of the belief (absent in records written
    /// before it was recorded, and when it never did).
    #[serde(default)]
    pub disambiguation_step: Option<usize>,
}

impl RunOutcome {
    /// Success without any collision: the success the comparison tables count.
    pub fn collision_free_success(&self) -> bool {
        self.success && self.collisions == 0
    }
}

/// One line of `runs.jsonl`: one finished run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunLine<S = RunOutcome> {
    /// Run index `i` (0-based).
    pub index: usize,
    /// Its seed, [`run_seed`]`(scenario_seed, i)`.
    pub seed: u64,
    /// The experiment it belongs to.
    #[serde(flatten)]
    pub experiment: Experiment,
    /// The run's summary (`RunSummary`, docs/output-format.md).
    pub summary: S,
    /// Plan time of every step (ms), in step order.
    pub plan_times_ms: Vec<f64>,
    /// Wall-clock time of the whole run (ms).
    pub run_time_ms: f64,
}

/// How [`monte_carlo`] schedules the runs (none of this changes the results).
#[derive(Debug, Clone, Copy, Default)]
pub struct McOptions {
    /// Worker threads (`None`: one per core).
    pub jobs: Option<usize>,
    /// Run only this slice of the indices.
    pub shard: Option<Shard>,
    /// Show a progress bar on stderr (only drawn when stderr is a terminal).
    pub progress: bool,
}

/// How a summary was produced (provenance, not part of the results).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct McSettings {
    /// `mc` or `mc-merge`.
    pub command: String,
    /// Worker threads used (`null` for a merge).
    pub jobs: Option<usize>,
    /// Slice run, `I/M` (`null`: all runs, or a merge).
    pub shard: Option<String>,
    /// Directories merged (empty for `mc`).
    pub inputs: Vec<String>,
    /// Runs taken from an earlier `runs.jsonl` by `mc --resume` (0 otherwise).
    pub resumed: usize,
}

/// Provenance of a Monte Carlo summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct McProvenance {
    /// Code, host and date.
    #[serde(flatten)]
    pub origin: Provenance,
    /// How it was run.
    pub settings: McSettings,
}

/// Timings of a Monte Carlo (vary between machines and runs; not part of the results).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct McTiming {
    /// Wall-clock time of the command (s); `null` for a merge (the shards ran elsewhere).
    pub wall_time_s: Option<f64>,
    /// Sum of the runs' wall-clock times (s).
    pub run_time_s: f64,
    /// Number of plans made, over all steps of all runs.
    pub plans: usize,
    /// Plan time order statistics over all steps of all runs (ms).
    pub plan_time_ms: TimeStats,
}

/// Counts of the stop reasons.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub struct StopCounts {
    /// Stopped by the goal test.
    pub goal_probability_reached: usize,
    /// Used up `max_steps`.
    pub max_steps: usize,
    /// Used up `max_steps` with the goal blocked by an obstacle.
    pub goal_blocked: usize,
    /// Held still with no collision-free plan until `planner.max_held_steps`.
    pub stuck: usize,
    /// Parked at the goal while the goal probability stopped rising below the threshold.
    pub goal_uncertain: usize,
    /// Ended by a planner or filter failure.
    pub planner_error: usize,
}

/// `summary.json`: the aggregate of a set of runs. Everything outside `timing` and
/// `provenance` depends only on the set of runs (they are sorted by index first).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct McSummary {
    /// The experiment.
    #[serde(flatten)]
    pub experiment: Experiment,
    /// Runs aggregated.
    pub runs: usize,
    /// `runs_requested − runs` (a shard, or an incomplete merge).
    pub runs_missing: usize,
    /// Fraction of runs with `success` (Wilson 95% interval).
    pub success_rate: Proportion,
    /// Fraction of runs with at least one collision (Wilson 95% interval).
    pub collision_rate: Proportion,
    /// Fraction of runs with `success` and no collision (Wilson 95% interval).
    pub collision_free_success_rate: Proportion,
    /// Fraction of runs whose true mode reached 95% of the belief (Wilson 95% interval).
    pub disambiguated: Proportion,
    /// The step at which it did, over the runs that disambiguated.
    pub disambiguation_step: MeanStats,
    /// Why the runs stopped.
    pub stop_reasons: StopCounts,
    /// Estimation error `‖p_true − p̂‖` at the end (m).
    pub estimation_error: MeanStats,
    /// Distance of the true final position from the goal (m).
    pub distance_to_goal: MeanStats,
    /// True path length (m).
    pub path_length: MeanStats,
    /// Control effort `Σ u_tᵀ V u_t`.
    pub effort: MeanStats,
    /// Controls applied.
    pub steps: MeanStats,
    /// Timings.
    pub timing: McTiming,
    /// Provenance.
    pub provenance: McProvenance,
}

/// Aggregates `lines` (sorted here by index) into a summary.
///
/// # Errors
/// [`Error::InvalidInput`] when `lines` is empty.
pub fn summarize(
    experiment: &Experiment,
    lines: &mut [RunLine],
    wall_time_s: Option<f64>,
    settings: McSettings,
) -> Result<McSummary> {
    if lines.is_empty() {
        return Err(Error::InvalidInput("no runs to summarise".into()));
    }
    lines.sort_by_key(|l| l.index);
    let s = |l: &RunLine| l.summary.clone();
    let outcomes: Vec<RunOutcome> = lines.iter().map(s).collect();
    let mut stops = StopCounts::default();
    for o in &outcomes {
        match o.stop_reason.kind.as_str() {
            "goal_probability_reached" => stops.goal_probability_reached += 1,
            "max_steps" => stops.max_steps += 1,
            "goal_blocked" => stops.goal_blocked += 1,
            "stuck" => stops.stuck += 1,
            "goal_uncertain" => stops.goal_uncertain += 1,
            _ => stops.planner_error += 1,
        }
    }
    let plan_times: Vec<f64> = lines
        .iter()
        .flat_map(|l| l.plan_times_ms.iter().copied())
        .collect();
    Ok(McSummary {
        experiment: experiment.clone(),
        runs: lines.len(),
        runs_missing: experiment.runs_requested.saturating_sub(lines.len()),
        success_rate: Proportion::of(outcomes.iter().map(|o| o.success)),
        collision_rate: Proportion::of(outcomes.iter().map(|o| o.collisions > 0)),
        collision_free_success_rate: Proportion::of(
            outcomes.iter().map(RunOutcome::collision_free_success),
        ),
        disambiguated: Proportion::of(outcomes.iter().map(|o| o.disambiguation_step.is_some())),
        disambiguation_step: MeanStats::of(
            outcomes
                .iter()
                .filter_map(|o| o.disambiguation_step.map(|s| Some(s as f64))),
        ),
        stop_reasons: stops,
        estimation_error: MeanStats::of(outcomes.iter().map(|o| o.estimation_error)),
        distance_to_goal: MeanStats::of(outcomes.iter().map(|o| o.distance_to_goal)),
        path_length: MeanStats::of(outcomes.iter().map(|o| o.path_length)),
        effort: MeanStats::of(outcomes.iter().map(|o| o.effort)),
        steps: MeanStats::of(outcomes.iter().map(|o| Some(o.steps as f64))),
        timing: McTiming {
            wall_time_s,
            run_time_s: lines.iter().map(|l| l.run_time_ms).sum::<f64>() / 1e3,
            plans: plan_times.len(),
            plan_time_ms: TimeStats::of(&plan_times),
        },
        provenance: McProvenance {
            origin: Provenance::now(),
            settings,
        },
    })
}

/// The result of a Monte Carlo: the summary and the runs, sorted by index.
#[derive(Debug, Clone)]
pub struct McResult {
    /// Aggregate.
    pub summary: McSummary,
    /// Every run.
    pub lines: Vec<RunLine>,
}

/// An append-only `runs.jsonl`: created fresh, one line per finished run, flushed per line,
/// shared by the worker threads behind a mutex.
struct RunStream {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

impl RunStream {
    /// Starts `path` with `prefix` (whole lines of earlier runs; empty for a fresh Monte
    /// Carlo), written to a temporary name and renamed, then opens it for appending.
    fn create(path: PathBuf, prefix: &str) -> Result<Self> {
        crate::files::write_atomic(&path, prefix.as_bytes())?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|source| Error::Io {
                path: path.clone(),
                source,
            })?;
        Ok(Self {
            path,
            file: Mutex::new(file),
        })
    }

    fn append(&self, line: &str) -> Result<()> {
        let io = |source| Error::Io {
            path: self.path.clone(),
            source,
        };
        // A poisoned lock only means another worker panicked mid-write; the file is still
        // usable and every line is written whole under the lock.
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        f.write_all(line.as_bytes())
            .and_then(|_| f.write_all(b"\n"))
            .and_then(|_| f.flush())
            .map_err(io)
    }
}

fn json_err(what: &str, e: serde_json::Error) -> Error {
    Error::InvalidInput(format!("{what}: {e}"))
}

/// One closed-loop run of the experiment, as its `runs.jsonl` line (text and parsed back,
/// so a fresh Monte Carlo and a merge aggregate exactly the same numbers).
fn one_run(sc: &Scenario, experiment: &Experiment, index: usize) -> Result<(String, RunLine)> {
    let seed = run_seed(experiment.scenario_seed, index);
    let t0 = Instant::now();
    let record = sim::run_variant(sc, seed, experiment.planner.variant())?;
    let run_time_ms = t0.elapsed().as_secs_f64() * 1e3;
    let line: RunLine<&RunSummary> = RunLine {
        index,
        seed,
        experiment: experiment.clone(),
        summary: &record.summary,
        plan_times_ms: record
            .steps
            .iter()
            .filter_map(|s| s.plan.as_ref().map(|p| p.plan_time_ms))
            .collect(),
        run_time_ms,
    };
    let text = serde_json::to_string(&line).map_err(|e| json_err("runs.jsonl", e))?;
    let parsed = serde_json::from_str(&text).map_err(|e| json_err("runs.jsonl", e))?;
    Ok((text, parsed))
}

/// Runs the Monte Carlo of `experiment` on `scenario` with `experiment.planner` (see
/// [`PlannerChoice::apply`]): run `i` (every `i < runs_requested` in the shard) uses seed
/// [`run_seed`]`(experiment.scenario_seed, i)`; the runs go in parallel on a pool of
/// `opts.jobs` threads, and each finished run is appended to `dir/runs.jsonl` at once.
///
/// # Errors
/// [`Error::InvalidInput`] for zero runs, an empty shard or a thread pool that cannot be
/// built; [`Error::Io`] writing `runs.jsonl`; the first run's error if a run fails.
pub fn monte_carlo(
    scenario: &Scenario,
    experiment: &Experiment,
    opts: &McOptions,
    dir: &Path,
) -> Result<McResult> {
    monte_carlo_resuming(scenario, experiment, opts, dir, Resumed::default())
}

/// The runs of an interrupted Monte Carlo that [`read_resumable`] kept: their lines as
/// written (so that nothing of the full `RunSummary` is lost) and parsed.
#[derive(Debug, Clone, Default)]
pub struct Resumed {
    /// The kept lines of `runs.jsonl`, each ending in `\n`.
    pub text: String,
    /// The same lines, parsed.
    pub lines: Vec<RunLine>,
    /// Whether an unterminated last line (a write cut short by a kill) was dropped; its run
    /// is run again.
    pub dropped_partial_line: bool,
}

/// Reads `dir/runs.jsonl` of an interrupted `slap mc` for `--resume`. A missing file resumes
/// nothing. An unterminated last line that does not parse (the process was killed while
/// writing it) is dropped and its run done again; every other line must parse and belong to
/// `experiment` (same scenario name and file hash, seed, planner and `runs_requested`), lie
/// in `shard` (all runs when `None`), carry its derived seed, and appear once.
///
/// # Errors
/// [`Error::Io`] reading the file; [`Error::InvalidInput`] naming the file, the line or run
/// and what disagrees.
pub fn read_resumable(
    dir: &Path,
    experiment: &Experiment,
    shard: Option<Shard>,
) -> Result<Resumed> {
    let path = dir.join(RUNS_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Resumed::default()),
        Err(source) => return Err(Error::Io { path, source }),
    };
    let here = |n: usize| format!("{}: line {}", path.display(), n + 1);
    let mut out = Resumed::default();
    let mut seen = std::collections::BTreeSet::new();
    let segments: Vec<&str> = text.split('\n').collect();
    let last = segments.len() - 1; // after the final `\n` (empty for a whole file)
    for (n, seg) in segments.iter().enumerate() {
        if seg.trim().is_empty() {
            continue;
        }
        let line: RunLine = match serde_json::from_str(seg) {
            Ok(l) => l,
            Err(_) if n == last => {
                out.dropped_partial_line = true;
                continue;
            }
            Err(e) => return Err(json_err(&format!("{}: cannot resume", here(n)), e)),
        };
        let refuse = |what: String| {
            Error::InvalidInput(format!(
                "{}: cannot resume: run {} {what}",
                here(n),
                line.index
            ))
        };
        if line.experiment != *experiment {
            let e = &line.experiment;
            let mut diff = Vec::new();
            if e.scenario != experiment.scenario || e.scenario_hash != experiment.scenario_hash {
                diff.push(format!(
                    "scenario {} ({}), not {} ({})",
                    e.scenario, e.scenario_hash, experiment.scenario, experiment.scenario_hash
                ));
            }
            if e.scenario_seed != experiment.scenario_seed {
                diff.push(format!(
                    "scenario seed {}, not {}",
                    e.scenario_seed, experiment.scenario_seed
                ));
            }
            if e.planner != experiment.planner {
                diff.push(format!("planner {}, not {}", e.planner, experiment.planner));
            }
            if e.runs_requested != experiment.runs_requested {
                diff.push(format!(
                    "--runs {}, not {}",
                    e.runs_requested, experiment.runs_requested
                ));
            }
            return Err(refuse(format!(
                "belongs to another experiment: {}",
                diff.join(", ")
            )));
        }
        if line.index >= experiment.runs_requested {
            return Err(refuse(format!(
                "is beyond --runs {}",
                experiment.runs_requested
            )));
        }
        if let Some(s) = shard.filter(|s| !s.contains(line.index)) {
            return Err(refuse(format!("is not in shard {s}")));
        }
        let expected = run_seed(experiment.scenario_seed, line.index);
        if line.seed != expected {
            return Err(refuse(format!(
                "has seed {}, not the derived seed {expected}",
                line.seed
            )));
        }
        if !seen.insert(line.index) {
            return Err(refuse("appears twice".into()));
        }
        out.text.push_str(seg);
        out.text.push('\n');
        out.lines.push(line);
    }
    Ok(out)
}

/// [`monte_carlo`] that keeps the runs in `done` (from [`read_resumable`]): `dir/runs.jsonl`
/// is rewritten with their lines, only the other runs of the slice are run and appended, and
/// the summary aggregates all of them — the same as an uninterrupted Monte Carlo's apart
/// from `timing` and `provenance` (whose `settings.resumed` counts the kept runs).
///
/// # Errors
/// As [`monte_carlo`].
pub fn monte_carlo_resuming(
    scenario: &Scenario,
    experiment: &Experiment,
    opts: &McOptions,
    dir: &Path,
    done: Resumed,
) -> Result<McResult> {
    let t0 = Instant::now();
    let runs = experiment.runs_requested;
    if runs == 0 {
        return Err(Error::InvalidInput("--runs must be at least 1".into()));
    }
    let mut scenario = experiment.planner.apply(scenario);
    let indices: Vec<usize> = (0..runs)
        .filter(|&i| opts.shard.is_none_or(|s| s.contains(i)))
        .collect();
    if indices.is_empty() {
        return Err(Error::InvalidInput(format!(
            "shard {} of {} runs is empty",
            opts.shard.map(|s| s.to_string()).unwrap_or_default(),
            runs
        )));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.unwrap_or(0))
        .build()
        .map_err(|e| Error::InvalidInput(format!("thread pool: {e}")))?;
    // The runs share the cores already: each plan optimises its candidates on one thread
    // unless the scenario asks for more (the plans are the same either way).
    if pool.current_num_threads() > 1 {
        scenario.planner.threads.get_or_insert(1);
    }
    let scenario = &scenario;
    let finished: std::collections::BTreeSet<usize> = done.lines.iter().map(|l| l.index).collect();
    let todo: Vec<usize> = indices
        .iter()
        .copied()
        .filter(|i| !finished.contains(i))
        .collect();
    let stream = RunStream::create(dir.join(RUNS_FILE), &done.text)?;
    let bar = progress::Bar::new(
        opts.progress,
        todo.len(),
        format!("{} ({})", experiment.scenario, experiment.planner),
    );
    let successes = std::sync::atomic::AtomicUsize::new(0);
    let result: Result<Vec<RunLine>> = pool.install(|| {
        todo.par_iter()
            .map(|&i| {
                let (text, line) = one_run(scenario, experiment, i)?;
                stream.append(&text)?;
                if line.summary.success {
                    successes.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
                bar.advance(successes.load(std::sync::atomic::Ordering::Relaxed));
                Ok(line)
            })
            .collect()
    });
    bar.finish();
    let resumed = done.lines.len();
    let mut lines = done.lines;
    lines.extend(result?);
    let settings = McSettings {
        command: "mc".into(),
        jobs: Some(pool.current_num_threads()),
        shard: opts.shard.map(|s| s.to_string()),
        inputs: vec![],
        resumed,
    };
    let summary = summarize(
        experiment,
        &mut lines,
        Some(t0.elapsed().as_secs_f64()),
        settings,
    )?;
    Ok(McResult { summary, lines })
}

/// Reads `dir/runs.jsonl` (blank lines are skipped).
///
/// # Errors
/// [`Error::Io`] reading it; [`Error::InvalidInput`] naming the file and line of a line that
/// does not parse.
pub fn read_runs(dir: &Path) -> Result<Vec<RunLine>> {
    let path = dir.join(RUNS_FILE);
    let text = std::fs::read_to_string(&path).map_err(|source| Error::Io {
        path: path.clone(),
        source,
    })?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(n, l)| {
            serde_json::from_str(l)
                .map_err(|e| json_err(&format!("{}: line {}", path.display(), n + 1), e))
        })
        .collect()
}

/// Merges the runs of several directories (shards) into one experiment: every line must
/// belong to the same [`Experiment`], carry the seed its index implies and an index below
/// `runs_requested`, and no index may appear twice.
///
/// # Errors
/// [`Error::InvalidInput`] naming the directory, the run index and what disagrees.
pub fn merge_runs(sets: Vec<(PathBuf, Vec<RunLine>)>) -> Result<(Experiment, Vec<RunLine>)> {
    let mut experiment: Option<(PathBuf, Experiment)> = None;
    let mut seen: std::collections::BTreeMap<usize, PathBuf> = Default::default();
    let mut all = Vec::new();
    for (dir, lines) in sets {
        for line in lines {
            let at = format!("{}: run {}", dir.display(), line.index);
            match &experiment {
                None => experiment = Some((dir.clone(), line.experiment.clone())),
                Some((first, e)) if *e != line.experiment => {
                    return Err(Error::InvalidInput(format!(
                        "{at} belongs to another experiment than {}: {} vs {}",
                        first.display(),
                        serde_json::to_string(&line.experiment).unwrap_or_default(),
                        serde_json::to_string(e).unwrap_or_default()
                    )));
                }
                Some(_) => {}
            }
            if line.index >= line.experiment.runs_requested {
                return Err(Error::InvalidInput(format!(
                    "{at}: index beyond runs_requested = {}",
                    line.experiment.runs_requested
                )));
            }
            let expected = run_seed(line.experiment.scenario_seed, line.index);
            if line.seed != expected {
                return Err(Error::InvalidInput(format!(
                    "{at}: seed {} is not the derived seed {expected}",
                    line.seed
                )));
            }
            if let Some(other) = seen.insert(line.index, dir.clone()) {
                return Err(Error::InvalidInput(format!(
                    "{at} also appears in {}: the slices are not disjoint",
                    other.display()
                )));
            }
            all.push(line);
        }
    }
    let (_, e) = experiment.ok_or_else(|| Error::InvalidInput("no runs to merge".into()))?;
    all.sort_by_key(|l| l.index);
    Ok((e, all))
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}"))
        .unwrap_or_else(|| "–".into())
}

fn interval(v: Option<[f64; 2]>, digits: usize) -> String {
    v.map(|[a, b]| format!("[{a:.digits$}, {b:.digits$}]"))
        .unwrap_or_else(|| "–".into())
}

impl McSummary {
    /// `summary.md`: the summary as a Markdown report.
    pub fn to_markdown(&self) -> String {
        let e = &self.experiment;
        let mut t = String::new();
        let _ = writeln!(t, "# Monte Carlo: {} ({} planner)\n", e.scenario, e.planner);
        let _ = writeln!(
            t,
            "{} of {} runs (scenario seed {}, {}); 95% intervals: Wilson for rates, Student t for means.\n",
            self.runs, e.runs_requested, e.scenario_seed, e.scenario_hash
        );
        let _ = writeln!(
            t,
            "| rate | count | value | 95% interval |\n|---|---|---|---|"
        );
        for (name, p) in [
            ("success", &self.success_rate),
            ("collision", &self.collision_rate),
            ("collision-free success", &self.collision_free_success_rate),
            ("disambiguated", &self.disambiguated),
        ] {
            let _ = writeln!(
                t,
                "| {name} | {}/{} | {} | {} |",
                p.count,
                p.n,
                fmt_opt(p.rate, 3),
                interval(p.wilson95, 3)
            );
        }
        let _ = writeln!(
            t,
            "\n| metric | n | mean | 95% interval | std | median | min | max |\n|---|---|---|---|---|---|---|---|"
        );
        for (name, m, d) in [
            ("estimation error [m]", &self.estimation_error, 4),
            ("path length [m]", &self.path_length, 3),
            ("effort", &self.effort, 3),
            ("steps", &self.steps, 1),
            ("disambiguation step", &self.disambiguation_step, 1),
        ] {
            let _ = writeln!(
                t,
                "| {name} | {} | {} | {} | {} | {} | {} | {} |",
                m.n,
                fmt_opt(m.mean, d),
                interval(m.ci95, d),
                fmt_opt(m.std, d),
                fmt_opt(m.median, d),
                fmt_opt(m.min, d),
                fmt_opt(m.max, d)
            );
        }
        let s = &self.stop_reasons;
        let _ = writeln!(
            t,
            "\nStop reasons: {} goal probability reached, {} max steps, {} goal blocked, {} stuck, \
             {} goal uncertain, {} planner errors.\n",
            s.goal_probability_reached,
            s.max_steps,
            s.goal_blocked,
            s.stuck,
            s.goal_uncertain,
            s.planner_error
        );
        let tm = &self.timing;
        let _ = writeln!(
            t,
            "Plan time over {} plans: median {:.3} ms, p95 {:.3} ms, max {:.3} ms; runs took {:.1} s in all{}.\n",
            tm.plans,
            tm.plan_time_ms.median,
            tm.plan_time_ms.p95,
            tm.plan_time_ms.max,
            tm.run_time_s,
            tm.wall_time_s
                .map(|w| format!(", {w:.1} s wall-clock"))
                .unwrap_or_default()
        );
        let p = &self.provenance;
        let _ = writeln!(
            t,
            "slap {} (git {}), {}, {}; command `{}`{}{}.",
            p.origin.version,
            p.origin.git_revision,
            p.origin.host,
            p.origin.date,
            p.settings.command,
            p.settings
                .jobs
                .map(|j| format!(", {j} threads"))
                .unwrap_or_default(),
            p.settings
                .shard
                .as_ref()
                .map(|s| format!(", shard {s}"))
                .unwrap_or_default()
        );
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition() {
        let s: Shard = "1/3".parse().unwrap();
        assert_eq!((s.index, s.count), (1, 3));
        for bad in ["3/3", "0/0", "1", "a/2", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        for i in 0..20 {
            let owners = (0..3)
                .filter(|&k| Shard { index: k, count: 3 }.contains(i))
                .count();
            assert_eq!(owners, 1);
        }
    }

    #[test]
    fn planner_names_round_trip() {
        for p in PlannerChoice::KNOWN {
            assert_eq!(p.name().parse::<PlannerChoice>(), Ok(p));
            assert_eq!(
                serde_json::to_string(&p).unwrap(),
                format!("\"{}\"", p.name())
            );
        }
        assert!("ekf".parse::<PlannerChoice>().is_err());
    }
}

/// The progress bar of a Monte Carlo on stderr: indicatif's with the `cli` feature (drawn
/// only when stderr is a terminal), nothing without it.
mod progress {
    #[cfg(feature = "cli")]
    pub(super) struct Bar(indicatif::ProgressBar);

    #[cfg(feature = "cli")]
    impl Bar {
        pub(super) fn new(show: bool, total: usize, prefix: String) -> Self {
            use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
            use std::io::IsTerminal;
            let bar = if show && std::io::stderr().is_terminal() {
                ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr())
            } else {
                ProgressBar::hidden()
            };
            if let Ok(style) = ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} runs, eta {eta} {msg}",
            ) {
                bar.set_style(style);
            }
            bar.set_prefix(prefix);
            Self(bar)
        }
        pub(super) fn advance(&self, successes: usize) {
            self.0.inc(1);
            self.0.set_message(format!("{successes} successes"));
        }
        pub(super) fn finish(&self) {
            self.0.finish_and_clear();
        }
    }

    #[cfg(not(feature = "cli"))]
    pub(super) struct Bar;

    #[cfg(not(feature = "cli"))]
    impl Bar {
        pub(super) fn new(_show: bool, _total: usize, _prefix: String) -> Self {
            Self
        }
        pub(super) fn advance(&self, _successes: usize) {}
        pub(super) fn finish(&self) {}
    }
}
