//! The commands behind the CLI, as functions returning the text they print.

use plotters::style::RGBColor;
use serde::Serialize;
use slap::controller::first_plan;
use slap::eval::{self, Experiment, McOptions, McResult, PlannerChoice, Shard};
use slap::files::{write_atomic, write_json};
use slap::output::charts::{McFigure, UncertaintyFigure};
use slap::output::html::{write_run_html, HtmlOptions};
use slap::output::plot::{bodies_along, draw_svg, run_figure, write_figure, Figure, PathLayer};
use slap::scenario::{self, Scenario};
use slap::sim::record::EllipseRecord;
use slap::sim::{self, RunRecord, StopReason};
use slap::{Error, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn out_dir(out: Option<&Path>, sc: &Scenario) -> PathBuf {
    out.map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("out").join(&sc.name))
}

/// The files `slap run` writes into its directory (`run.html` only with `--html`).
pub const RUN_FILES: [&str; 6] = [
    "run.json",
    "run.svg",
    "run.png",
    "uncertainty.svg",
    "uncertainty.png",
    "run.html",
];
/// The files `slap plan` writes into its directory.
pub const PLAN_FILES: [&str; 2] = ["plan.json", "plan.svg"];
/// The files `slap mc` (and `mc-merge`) write into their directory.
pub const MC_FILES: [&str; 5] = [
    eval::RUNS_FILE,
    "summary.json",
    "summary.md",
    "mc.svg",
    "mc.png",
];
/// The files `slap compare` writes into its directory (besides `<planner>/`, as `mc`).
pub const COMPARE_FILES: [&str; 4] = ["compare.json", "compare.md", "compare.svg", "compare.png"];

const FORCE_HINT: &str = "pass --force to overwrite it, or choose another --out";

/// Refuses to write into `dir` when it already holds one of `files` (relative to `dir`)
/// and `force` is off. An absent or empty directory, or one holding only other files, is
/// fine. Called before any work is done, so a refused command writes nothing.
///
/// # Errors
/// [`Error::OutputExists`] naming `dir`, the first such file and `hint`.
pub fn guard_output(dir: &Path, files: &[String], force: bool, hint: &str) -> Result<()> {
    writable_dir(dir)?;
    for f in files {
        let path = dir.join(f);
        if path.is_dir() {
            return Err(Error::OutputPath {
                path,
                message: "is a directory, but the command writes a file of that name here".into(),
            });
        }
    }
    if force {
        return Ok(());
    }
    match files.iter().find(|f| dir.join(f).exists()) {
        Some(file) => Err(Error::OutputExists {
            dir: dir.to_path_buf(),
            file: file.clone(),
            hint: hint.to_string(),
        }),
        None => Ok(()),
    }
}

/// Refuses an output directory that cannot be one: the path, or the nearest of its
/// ancestors that exists, is not a directory (checked before any work).
///
/// # Errors
/// [`Error::OutputPath`] naming the offending path.
pub fn writable_dir(dir: &Path) -> Result<()> {
    let mut p = Some(dir);
    while let Some(q) = p {
        if q.as_os_str().is_empty() {
            break;
        }
        if let Ok(meta) = std::fs::metadata(q) {
            if meta.is_dir() {
                return Ok(());
            }
            let message = if q == dir {
                "exists and is not a directory: --out names the directory the results go to"
                    .to_string()
            } else {
                format!(
                    "is not a directory, so the output directory {} cannot be created under it",
                    dir.display()
                )
            };
            return Err(Error::OutputPath {
                path: q.to_path_buf(),
                message,
            });
        }
        p = q.parent();
    }
    Ok(())
}

/// Loads a scenario for a command: validation, the free-space verdict
/// ([`scenario::check_free_path`]) and the warnings; with `deny_warnings` a warning is an
/// error (exit 2).
///
/// # Errors
/// Scenario errors; the first warning when denied.
pub fn load(file: &Path, deny_warnings: bool) -> Result<Scenario> {
    let sc = scenario::load(file)?;
    scenario::check_free_path(&sc)?;
    if deny_warnings {
        deny(file, &scenario::warnings(&sc))?;
    }
    Ok(sc)
}

/// The first of `warnings` as the error of `--deny-warnings`, if there is one.
fn deny(file: &Path, warnings: &[scenario::Warning]) -> Result<()> {
    match warnings.first() {
        Some(w) => Err(Error::Scenario {
            file: file.to_path_buf(),
            key: w.key.clone(),
            message: format!("{} (a warning, denied by --deny-warnings)", w.message),
        }),
        None => Ok(()),
    }
}

/// `"1 particle"`, `"2 particles"`.
fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

fn names(files: &[&str]) -> Vec<String> {
    files.iter().map(|f| (*f).to_string()).collect()
}

/// What a stop reason means, in words.
fn stop_words(stop: &StopReason) -> String {
    match stop {
        StopReason::GoalProbabilityReached => "the goal probability passed the threshold".into(),
        StopReason::MaxSteps => "max_steps used up".into(),
        StopReason::GoalBlocked { obstacle } => {
            format!("max_steps used up with the goal blocked by obstacle `{obstacle}`")
        }
        StopReason::Stuck { steps, reason } => {
            format!("stuck after {steps} steps held: {reason}")
        }
        StopReason::GoalUncertain { reason, .. } => format!("goal uncertain: {reason}"),
        StopReason::PlannerError { message } => format!("planner error: {message}"),
    }
}

/// One-screen summary of a run: the truth and the belief on separate lines.
pub fn summarize(run: &RunRecord) -> String {
    let s = &run.summary;
    let yes = |b: bool| if b { "yes" } else { "no" };
    let mut t = String::new();
    let _ = writeln!(
        t,
        "scenario {} (model {}, seed {})",
        run.scenario, run.model, run.seed
    );
    for w in &run.warnings {
        let _ = writeln!(t, "  warning          {w}");
    }
    let verdict = if s.success {
        "yes".to_string()
    } else {
        let mut why = Vec::new();
        if !s.believed_reached {
            why.push("the goal test never passed");
        }
        if !s.reached_goal {
            why.push("the true position is outside the goal region");
        }
        if s.collisions > 0 {
            why.push("the body met an obstacle");
        }
        format!("no ({})", why.join("; "))
    };
    let _ = writeln!(t, "  success          {verdict}");
    let _ = writeln!(t, "  stopped          {}", stop_words(&s.stop_reason));
    let _ = writeln!(
        t,
        "  reached the goal {} (truth: {:.3} m from the goal, region radius {:.3} m)",
        yes(s.reached_goal),
        s.distance_to_goal,
        run.world.goal_radius
    );
    let _ = writeln!(
        t,
        "  believed reached {} (goal probability {:.3})",
        yes(s.believed_reached),
        s.final_goal_probability.max(0.0)
    );
    let _ = writeln!(
        t,
        "  steps            {} ({:.1} s)",
        s.steps,
        s.steps as f64 * run.dt
    );
    let _ = writeln!(
        t,
        "  estimation error {:.4} m (true position − estimate, at the end)",
        s.estimation_error
    );
    let _ = writeln!(t, "  path length      {:.3} m", s.path_length);
    let _ = writeln!(t, "  effort           {:.3}", s.effort);
    let _ = writeln!(t, "  collisions       {} steps", s.collisions);
    if s.held_still_steps > 0 {
        let _ = writeln!(
            t,
            "  held still       {} steps (no collision-free plan {}, planner failure {}, goal blocked {})",
            s.held_still_steps, s.no_plan_steps, s.planner_failure_steps, s.goal_blocked_steps
        );
    }
    if s.unconverged_plans > 0 {
        let _ = writeln!(
            t,
            "  plans followed without converging {}",
            s.unconverged_plans
        );
    }
    if let Some(b) = &s.budget {
        let _ = writeln!(
            t,
            "  time budget      {} plans, {} cut short, {} returned late (max {:.3} ms late)",
            b.plans, b.cut, b.overruns, b.max_overrun_ms
        );
    }
    if s.depletions > 0 {
        let _ = writeln!(t, "  filter depleted  {} steps", s.depletions);
    }
    if s.injections > 0 {
        let _ = writeln!(
            t,
            "  filter injected  random particles on {} steps (no particle explained the reading)",
            s.injections
        );
    }
    let f = &s.faults;
    if f.total() > 0 {
        let _ = writeln!(
            t,
            "  faults injected  dropout {} steps, outliers {} readings, kidnaps {}, forced depletions {}, track loss {} obstacle-steps, planner failures {}",
            f.dropout_steps,
            f.outlier_readings,
            f.kidnaps,
            f.forced_depletions,
            f.track_loss_steps,
            f.planner_failures
        );
    }
    let _ = write!(
        t,
        "  plan time        median {:.3} ms, p95 {:.3} ms, max {:.3} ms",
        s.plan_time_ms.median, s.plan_time_ms.p95, s.plan_time_ms.max
    );
    t
}

/// `slap run`: the closed loop; writes `run.json`, `run.svg`/`.png`, `uncertainty.svg`/`.png`
/// and, with `html`, the animation `run.html`. Without `force`, a directory that already
/// holds one of [`RUN_FILES`] is refused before the run.
///
/// # Errors
/// Scenario and I/O errors; [`Error::OutputExists`].
pub fn run_command(
    file: &Path,
    seed: Option<u64>,
    out: Option<&Path>,
    html: bool,
    mcap: Option<&Path>,
    force: bool,
    deny_warnings: bool,
) -> Result<String> {
    let sc = load(file, deny_warnings)?;
    let dir = out_dir(out, &sc);
    guard_output(&dir, &names(&RUN_FILES), force, FORCE_HINT)?;
    let seed = seed.unwrap_or(sc.seed);
    let (run, log) = match mcap {
        Some(path) => run_with_mcap(&sc, seed, path, force)?,
        None => (sim::run(&sc, seed)?, String::new()),
    };
    write_json(&dir.join("run.json"), &run)?;
    write_figure(&run_figure(&run), &dir.join("run"))?;
    write_figure(
        &UncertaintyFigure::of(&run, Some(sc.goal.probability)),
        &dir.join("uncertainty"),
    )?;
    let mut wrote = "run.json, run.svg, run.png, uncertainty.svg, uncertainty.png".to_string();
    if html {
        let options = HtmlOptions {
            threshold: Some(sc.goal.probability),
        };
        write_run_html(&run, &options, &dir.join("run.html"))?;
        wrote.push_str(", run.html");
    }
    Ok(format!(
        "{}\n  wrote {}/{wrote}{log}",
        summarize(&run),
        dir.display()
    ))
}

/// A run of `sc` with `seed` that streams its MCAP log to `path` (refused if `path` exists,
/// unless `force`); the run and a line saying what was written.
fn run_with_mcap(
    sc: &Scenario,
    seed: u64,
    path: &Path,
    force: bool,
) -> Result<(RunRecord, String)> {
    use slap::output::mcap::{LogHeader, McapFile};
    if path.exists() && !force {
        return Err(Error::OutputExists {
            dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            file: path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            hint: "pass --force to overwrite it, or choose another --mcap file".into(),
        });
    }
    let mut log = McapFile::create(path, LogHeader::new(sc, seed))?;
    match sim::run_observed(sc, seed, &mut log) {
        Ok(run) => {
            let stats = log.finish()?;
            let line = format!(
                "\n  wrote {} ({} messages, {} steps)",
                path.display(),
                stats.messages,
                stats.steps
            );
            Ok((run, line))
        }
        Err(e) => {
            log.abandon();
            Err(e)
        }
    }
}

/// Arguments of `slap mc`.
#[derive(Debug, Clone)]
pub struct McArgs {
    /// Total number of runs (over all shards).
    pub runs: usize,
    /// Worker threads (`None`: one per core).
    pub jobs: Option<usize>,
    /// Planner.
    pub planner: PlannerChoice,
    /// Output directory (default `out/<scenario>/mc-<planner>`).
    pub out: Option<PathBuf>,
    /// Run only this slice of the run indices.
    pub shard: Option<Shard>,
    /// Show a progress bar on stderr when it is a terminal.
    pub progress: bool,
    /// Overwrite the files of an earlier Monte Carlo in the directory.
    pub force: bool,
    /// Continue the Monte Carlo in the directory from its `runs.jsonl` (see
    /// [`eval::read_resumable`]).
    pub resume: bool,
    /// Refuse a scenario with warnings.
    pub deny_warnings: bool,
}

/// Writes `summary.json`, `summary.md` and `mc.svg`/`.png` of a Monte Carlo into `dir`.
fn write_mc_outputs(mc: &McResult, dir: &Path) -> Result<()> {
    write_json(&dir.join("summary.json"), &mc.summary)?;
    write_atomic(&dir.join("summary.md"), mc.summary.to_markdown().as_bytes())?;
    write_figure(&McFigure::of(&mc.summary, &mc.lines), &dir.join("mc"))
}

/// A few lines about a Monte Carlo summary, and where it went.
fn describe_mc(mc: &McResult, dir: &Path) -> String {
    let s = &mc.summary;
    let rate = |p: &eval::stats::Proportion| match (p.rate, p.wilson95) {
        (Some(r), Some([lo, hi])) => format!("{r:.3} [{lo:.3}, {hi:.3}]"),
        _ => "–".into(),
    };
    let mean = |m: &eval::stats::MeanStats, d: usize| match (m.mean, m.ci95) {
        (Some(v), Some([lo, hi])) => format!("{v:.d$} [{lo:.d$}, {hi:.d$}]"),
        (Some(v), None) => format!("{v:.d$}"),
        _ => "–".into(),
    };
    let missing = if s.runs_missing > 0 {
        format!(
            " ({} of {} requested runs missing)",
            s.runs_missing, s.experiment.runs_requested
        )
    } else {
        String::new()
    };
    let resumed = if s.provenance.settings.resumed > 0 {
        format!(
            "\n  resumed          {} runs from the earlier runs.jsonl",
            s.provenance.settings.resumed
        )
    } else {
        String::new()
    };
    format!(
        "scenario {} ({} planner): {} runs{missing}{resumed}\n  success rate     {} ({}/{}, Wilson 95%)\n  collision rate   {}\n  estimation error      {} m (mean, 95% t)\n  path length      {} m\n  effort           {}\n  steps            {}\n  plan time        median {:.3} ms, p95 {:.3} ms over {} plans\n  wrote {}/runs.jsonl, summary.json, summary.md, mc.svg, mc.png",
        s.experiment.scenario,
        s.experiment.planner,
        s.runs,
        rate(&s.success_rate),
        s.success_rate.count,
        s.success_rate.n,
        rate(&s.collision_rate),
        mean(&s.estimation_error, 4),
        mean(&s.path_length, 3),
        mean(&s.effort, 3),
        mean(&s.steps, 1),
        s.timing.plan_time_ms.median,
        s.timing.plan_time_ms.p95,
        s.timing.plans,
        dir.display()
    )
}

/// `slap mc`: a Monte Carlo of closed-loop runs (`docs/evaluation.md`); streams
/// `DIR/runs.jsonl` and writes `summary.json`, `summary.md`, `mc.svg` and `mc.png`. Without
/// `force` or `resume`, a directory that already holds one of [`MC_FILES`] is refused; with
/// `resume` the runs already in `DIR/runs.jsonl` are kept and only the others are run.
///
/// # Errors
/// Scenario, argument and I/O errors; [`Error::OutputExists`]; a `runs.jsonl` that does not
/// belong to this experiment ([`eval::read_resumable`]); a run's error.
pub fn mc_command(file: &Path, args: &McArgs) -> Result<String> {
    if args.jobs == Some(0) {
        return Err(Error::InvalidInput("--jobs must be at least 1".into()));
    }
    if args.force && args.resume {
        return Err(Error::InvalidInput(
            "--force and --resume exclude each other".into(),
        ));
    }
    let bytes = std::fs::read(file).map_err(|source| Error::Io {
        path: file.to_path_buf(),
        source,
    })?;
    let sc = load(file, args.deny_warnings)?;
    let experiment = Experiment {
        scenario: sc.name.clone(),
        scenario_hash: eval::scenario_hash(&bytes),
        scenario_seed: sc.seed,
        planner: args.planner,
        runs_requested: args.runs,
    };
    let dir = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("out")
            .join(&sc.name)
            .join(format!("mc-{}", args.planner))
    });
    let opts = McOptions {
        jobs: args.jobs,
        shard: args.shard,
        progress: args.progress,
    };
    let done = if args.resume {
        eval::read_resumable(&dir, &experiment, args.shard)?
    } else {
        guard_output(
            &dir,
            &names(&MC_FILES),
            args.force,
            "pass --resume to continue that Monte Carlo, --force to start it over, or choose another --out",
        )?;
        eval::Resumed::default()
    };
    let mc = eval::monte_carlo_resuming(&sc, &experiment, &opts, &dir, done)?;
    write_mc_outputs(&mc, &dir)?;
    Ok(describe_mc(&mc, &dir))
}

/// `slap mc-merge`: merges the `runs.jsonl` of shard directories (disjoint slices of one
/// experiment) into `out`: `runs.jsonl` (sorted by index), `summary.json` (the same as a
/// single `slap mc` of those runs, apart from timing and provenance), `summary.md`, `mc.svg`
/// and `mc.png`.
///
/// # Errors
/// [`Error::InvalidInput`] if the runs overlap or belong to different experiments;
/// [`Error::OutputExists`] if `out` already holds one of [`MC_FILES`] and `force` is off;
/// I/O errors.
pub fn mc_merge_command(dirs: &[PathBuf], out: &Path, force: bool) -> Result<String> {
    if dirs.is_empty() {
        return Err(Error::InvalidInput(
            "mc-merge needs at least one directory".into(),
        ));
    }
    guard_output(out, &names(&MC_FILES), force, FORCE_HINT)?;
    let mut sets = Vec::new();
    for d in dirs {
        sets.push((d.clone(), eval::read_runs(d)?));
    }
    let (experiment, mut lines) = eval::merge_runs(sets)?;
    let mut jsonl = String::new();
    for l in &lines {
        let text = serde_json::to_string(l)
            .map_err(|e| Error::InvalidInput(format!("runs.jsonl: {e}")))?;
        jsonl.push_str(&text);
        jsonl.push('\n');
    }
    write_atomic(&out.join(eval::RUNS_FILE), jsonl.as_bytes())?;
    let settings = eval::McSettings {
        command: "mc-merge".into(),
        jobs: None,
        shard: None,
        inputs: dirs.iter().map(|d| d.display().to_string()).collect(),
        resumed: 0,
    };
    let summary = eval::summarize(&experiment, &mut lines, None, settings)?;
    let mc = McResult { summary, lines };
    write_mc_outputs(&mc, out)?;
    Ok(describe_mc(&mc, out))
}

/// Arguments of `slap compare`.
#[derive(Debug, Clone)]
pub struct CompareArgs {
    /// Planners, in order; the first is the reference of the paired comparisons.
    pub planners: Vec<PlannerChoice>,
    /// Runs per planner.
    pub runs: usize,
    /// Worker threads (`None`: one per core).
    pub jobs: Option<usize>,
    /// Output directory (default `out/<scenario>/compare`).
    pub out: Option<PathBuf>,
    /// Show progress bars on stderr when it is a terminal.
    pub progress: bool,
    /// Overwrite the files of an earlier comparison in the directory.
    pub force: bool,
    /// Refuse a scenario with warnings.
    pub deny_warnings: bool,
}

/// `slap compare`: `slap mc` for each planner with the same seeds (into `DIR/<planner>/`,
/// the files of `slap mc`), then `DIR/compare.md`, `compare.json` and `compare.svg`/`.png`
/// (`docs/evaluation.md`). Returns the table. Without `force`, a directory that already
/// holds one of [`COMPARE_FILES`] or `<planner>/`[`MC_FILES`] is refused before any run.
///
/// # Errors
/// Scenario, argument and I/O errors; [`Error::OutputExists`]; a run's error.
pub fn compare_command(file: &Path, args: &CompareArgs) -> Result<String> {
    if args.jobs == Some(0) {
        return Err(Error::InvalidInput("--jobs must be at least 1".into()));
    }
    let bytes = std::fs::read(file).map_err(|source| Error::Io {
        path: file.to_path_buf(),
        source,
    })?;
    let sc = load(file, args.deny_warnings)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&sc.name).join("compare"));
    let mut files = names(&COMPARE_FILES);
    for p in &args.planners {
        files.extend(MC_FILES.iter().map(|f| format!("{}/{f}", p.name())));
    }
    guard_output(&dir, &files, args.force, FORCE_HINT)?;
    let opts = eval::CompareOptions {
        jobs: args.jobs,
        progress: args.progress,
    };
    let (cmp, results) = eval::compare(
        &sc,
        &eval::scenario_hash(&bytes),
        &args.planners,
        args.runs,
        &opts,
        &dir,
    )?;
    for r in &results {
        write_mc_outputs(r, &dir.join(r.summary.experiment.planner.name()))?;
    }
    write_json(&dir.join("compare.json"), &cmp)?;
    write_atomic(&dir.join("compare.md"), cmp.to_markdown().as_bytes())?;
    write_figure(
        &slap::output::compare::CompareFigure::of(&cmp, &results),
        &dir.join("compare"),
    )?;
    Ok(format!(
        "scenario {}: {} runs per planner, same seeds
{}  wrote {}/compare.md, compare.json, compare.svg, compare.png and <planner>/ (slap mc files)",
        cmp.scenario,
        cmp.runs_per_planner,
        cmp.table(),
        dir.display()
    ))
}

/// The solved problem instance in `plan.json`: everything needed to rebuild the problem.
#[derive(Serialize)]
struct Instance<'a> {
    model: &'a str,
    dt: f64,
    horizon: usize,
    x_hat: Vec<f64>,
    s0: Vec<Vec<f64>>,
    moments: Vec<Vec<Vec<f64>>>,
    goal: &'a [f64],
    saturation: slap::model::Saturation,
    info_weight: f64,
    effort_weight: &'a [f64],
    landmarks: Vec<[f64; 2]>,
    /// `None` for a sensor other than the shipped range-bearing one.
    info_aggregation: Option<slap::model::InfoAggregation>,
    barrier: slap::planner::BarrierSettings,
    balls: &'a [slap::planner::BodyBall],
    particles: Vec<Vec<f64>>,
    weights: &'a [f64],
    /// `None` for a sensor other than the shipped range-bearing one.
    sensor: Option<SensorRecord>,
    obstacles: Vec<Vec<Vec<BarrierEllipseRecord>>>,
    /// The belief clearance's constants when the term is on (`None`: the paper's cost).
    clearance: Option<slap::planner::ClearanceSettings>,
    solver: &'a slap::planner::SolverSettings,
}

/// The sensor's noise model in `plan.json` (the planner's cost uses only the landmarks).
#[derive(Serialize)]
struct SensorRecord {
    range: slap::model::NoiseGrowth,
    bearing: slap::model::NoiseGrowth,
    max_range: Option<f64>,
    heading_index: Option<usize>,
}

/// One barrier ellipse as the cost uses it: `c`, `P` (rows) and the axis points.
#[derive(Serialize)]
struct BarrierEllipseRecord {
    center: [f64; 2],
    p: [[f64; 2]; 2],
    axis_points: Vec<[f64; 2]>,
}

impl From<&slap::planner::BarrierEllipse> for BarrierEllipseRecord {
    fn from(b: &slap::planner::BarrierEllipse) -> Self {
        let (c, p) = (b.ellipse.center, b.ellipse.p);
        Self {
            center: [c[0], c[1]],
            p: [[p[(0, 0)], p[(0, 1)]], [p[(1, 0)], p[(1, 1)]]],
            axis_points: b.axis_points().iter().map(|a| [a[0], a[1]]).collect(),
        }
    }
}

#[derive(Serialize)]
struct PlanFile<'a> {
    scenario: &'a str,
    seed: u64,
    status: slap::planner::PlanStatus,
    cost: slap::planner::CostBreakdown,
    terminal_residual: f64,
    max_saturation_violation: f64,
    plan_time_ms: f64,
    controls: &'a [Vec<f64>],
    map_trajectory: &'a [Vec<f64>],
    chosen: usize,
    candidates: &'a [slap::planner::Candidate],
    instance: Instance<'a>,
}

fn matrix_rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect())
        .collect()
}

/// `slap plan`: one plan from the initial belief; writes `plan.json` and `plan.svg`. Without
/// `force`, a directory that already holds one of [`PLAN_FILES`] is refused before planning.
///
/// # Errors
/// Scenario, planning and I/O errors; [`Error::OutputExists`].
pub fn plan_command(
    file: &Path,
    seed: Option<u64>,
    out: Option<&Path>,
    force: bool,
    deny_warnings: bool,
) -> Result<String> {
    let sc = load(file, deny_warnings)?;
    guard_output(&out_dir(out, &sc), &names(&PLAN_FILES), force, FORCE_HINT)?;
    let seed = seed.unwrap_or(sc.seed);
    let (plan, particles, x_hat, s0) = first_plan(&sc, seed)?;
    let best = plan.best();
    let model = sc.robot.model.as_ref();
    let pf = PlanFile {
        scenario: &sc.name,
        seed,
        status: plan.status,
        cost: best.cost,
        terminal_residual: best.solve.terminal_residual,
        max_saturation_violation: best.solve.max_saturation_violation,
        plan_time_ms: plan.plan_time_ms,
        controls: &best.controls,
        map_trajectory: &best.trajectory,
        chosen: plan.chosen,
        candidates: &plan.candidates,
        instance: Instance {
            model: model.name(),
            dt: sc.dt,
            horizon: best.controls.len(),
            x_hat: x_hat.clone(),
            s0: matrix_rows(&s0),
            moments: plan.moments.iter().map(matrix_rows).collect(),
            goal: &sc.goal.state,
            saturation: model.saturation(),
            info_weight: sc.planner.info_weight,
            effort_weight: &sc.planner.effort_weight,
            landmarks: sc.landmarks.clone(),
            info_aggregation: sc.sensor.as_range_bearing().map(|s| s.aggregation),
            barrier: sc.planner.barrier,
            balls: &sc.robot.balls,
            particles: (0..particles.len())
                .map(|i| particles.state(i).to_vec())
                .collect(),
            weights: particles.weights(),
            sensor: sc.sensor.as_range_bearing().map(|s| SensorRecord {
                range: s.range,
                bearing: s.bearing,
                max_range: s.max_range,
                heading_index: s.heading_index,
            }),
            obstacles: sc
                .barrier_frames
                .iter()
                .map(|ball| {
                    ball.iter()
                        .map(|frame| frame.iter().map(BarrierEllipseRecord::from).collect())
                        .collect()
                })
                .collect(),
            clearance: sc.planner.clearance.is_on().then_some(sc.planner.clearance),
            solver: &sc.planner.solver,
        },
    };
    let dir = out_dir(out, &sc);
    write_json(&dir.join("plan.json"), &pf)?;
    let xy = |v: &Vec<f64>| [v[0], v[1]];
    let palette = [
        RGBColor(220, 120, 0),
        RGBColor(0, 150, 150),
        RGBColor(150, 60, 200),
        RGBColor(90, 160, 40),
    ];
    let mut paths = Vec::new();
    for (i, c) in plan.candidates.iter().enumerate() {
        let color = if i == plan.chosen {
            palette[0]
        } else {
            palette[1 + i % 3]
        };
        paths.push(PathLayer {
            points: c.initial_trajectory.iter().map(xy).collect(),
            color,
            dashed: true,
            label: "initial guess",
        });
        paths.push(PathLayer {
            points: c.trajectory.iter().map(xy).collect(),
            color,
            dashed: false,
            label: if i == plan.chosen {
                "planned (chosen)"
            } else {
                "planned (other class)"
            },
        });
    }
    let fig = Figure {
        title: format!(
            "{}: plan, cost {:.3} (info {:.3}, effort {:.3}, obstacle {:.3})",
            sc.name, best.cost.total, best.cost.info, best.cost.effort, best.cost.obstacle
        ),
        landmarks: sc.landmarks.clone(),
        goal: ([sc.goal.state[0], sc.goal.state[1]], sc.goal.radius),
        particles: vec![(
            "initial particles".into(),
            (0..particles.len())
                .map(|i| [particles.state(i)[0], particles.state(i)[1]])
                .collect(),
        )],
        paths,
        polygons: sc
            .world
            .obstacles
            .iter()
            .map(|o| o.polygon.vertices().to_vec())
            .collect(),
        obstacle_snapshots: vec![],
        ellipses: sc
            .barrier_frames
            .first()
            .and_then(|f| f.first())
            .map(|es| {
                es.iter()
                    .map(|b| EllipseRecord::from(&b.ellipse).outline(96))
                    .collect()
            })
            .unwrap_or_default(),
        bodies: bodies_along(
            &sc.robot.footprint,
            &best.trajectory,
            (best.trajectory.len() / 8).max(1),
        ),
    };
    draw_svg(&fig, &dir.join("plan.svg"))?;
    Ok(format!(
        "scenario {}: plan {:?}, cost {:.6} (info {:.6}, effort {:.6}, obstacle {:.6}), residual {:.2e}, saturation violation {:.2e}, {}, {}, {:.3} ms\n  wrote {}/plan.json, plan.svg",
        sc.name,
        plan.status,
        best.cost.total,
        best.cost.info,
        best.cost.effort,
        best.cost.obstacle,
        best.solve.terminal_residual,
        best.solve.max_saturation_violation,
        count(plan.candidates.len(), "candidate"),
        count(best.solve.inner_iterations, "iteration"),
        plan.plan_time_ms,
        dir.display()
    ))
}

/// `slap gen`: scenarios `0..count` of `family` with `seed` as `DIR/<name>.toml` and their
/// `DIR/manifest.json` ([`scenario::generate`]). Without `force`, a directory that already
/// holds `manifest.json` or one of the files is refused before anything is written.
///
/// # Errors
/// [`Error::OutputExists`]; a family that finds no valid scenario; I/O errors.
pub fn gen_command(
    family: scenario::generate::Family,
    count: usize,
    seed: u64,
    out: &Path,
    force: bool,
) -> Result<String> {
    use scenario::generate::{generate_set, scenario_name, GENERATOR_VERSION};
    let mut files = vec!["manifest.json".to_string()];
    files.extend((0..count).map(|i| format!("{}.toml", scenario_name(family, seed, i))));
    guard_output(out, &files, force, FORCE_HINT)?;
    let (specs, manifest) = generate_set(family, seed, count)?;
    for (spec, entry) in specs.iter().zip(&manifest.scenarios) {
        let text = format!(
            "# Generated by `slap gen {family} --seed {seed}` (generator version {GENERATOR_VERSION}), index {}; see manifest.json.\n{}",
            entry.index,
            spec.to_toml()?
        );
        write_atomic(&out.join(format!("{}.toml", entry.name)), text.as_bytes())?;
    }
    // The library's manifest with the provenance of this binary (the generator, in
    // `scenario`, sits below `eval`).
    #[derive(Serialize)]
    struct ManifestFile<'a> {
        #[serde(flatten)]
        manifest: &'a scenario::generate::Manifest,
        provenance: eval::Provenance,
    }
    let file = ManifestFile {
        manifest: &manifest,
        provenance: eval::Provenance::now(),
    };
    write_json(&out.join("manifest.json"), &file)?;
    let solvable = manifest
        .scenarios
        .iter()
        .filter(|e| e.solvability.solvable)
        .count();
    let refused: usize = manifest.scenarios.iter().map(|e| e.refused.len()).sum();
    Ok(format!(
        "{family} seed {seed}: {count} scenarios ({solvable} solvable), {refused} attempts refused\n  wrote {}/manifest.json and {count} scenario files",
        out.display()
    ))
}

/// `slap check`: validation only.
///
/// # Errors
/// The scenario's first problem.
pub fn check_command(file: &Path, deny_warnings: bool) -> Result<String> {
    // The certainty bound forecasts every source (up to a second): computed once, for the
    // line below and the warnings.
    let sc = load(file, false)?;
    let bound = scenario::certify::certainty_bound_of(&sc);
    let warnings = scenario::warnings_given(&sc, bound);
    if deny_warnings {
        deny(file, &warnings)?;
    }
    let mut t = format!(
        "{}: ok (model {}, {}, {}, {}, horizon {}, {} max)",
        file.display(),
        sc.robot.model.name(),
        count(sc.belief.particles, "particle"),
        count(sc.landmarks.len(), "landmark"),
        count(sc.world.obstacles.len(), "obstacle"),
        sc.planner.horizon,
        count(sc.max_steps, "step")
    );
    if let Some(b) = bound.filter(|b| *b > 0.0) {
        let _ = write!(
            t,
            "\n  goal probability {:.3} at best (goal.probability {}; an optimistic linear-Gaussian bound, docs/deviations.md)",
            b, sc.goal.probability
        );
    }
    for w in warnings {
        let _ = write!(t, "\n  warning: {w}");
    }
    Ok(t)
}

/// `slap demo`: every `*.toml` under `scenarios` (sorted), each into `out/<name>/` as
/// `slap run --html` writes it. Without `force`, the demo is refused before any run when
/// one of those directories already holds one of [`RUN_FILES`].
///
/// # Errors
/// I/O errors listing the directory; [`Error::OutputExists`]; a failing scenario is reported
/// and the others still run, then the command fails.
pub fn demo_command(
    scenarios: &Path,
    out: &Path,
    force: bool,
    deny_warnings: bool,
) -> Result<String> {
    let io = |source| Error::Io {
        path: scenarios.to_path_buf(),
        source,
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenarios)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let stem = |f: &Path| {
        f.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    for f in &files {
        guard_output(
            &out.join(stem(f)),
            &names(&RUN_FILES),
            force,
            "pass --force to overwrite the earlier demo, or choose another --out",
        )?;
    }
    let mut text = String::new();
    let mut failures = Vec::new();
    for f in &files {
        match run_command(
            f,
            None,
            Some(&out.join(stem(f))),
            true,
            None,
            true,
            deny_warnings,
        ) {
            Ok(s) => {
                let _ = writeln!(text, "{s}");
            }
            Err(e) => {
                let _ = writeln!(text, "{}: FAILED: {e}", f.display());
                failures.push(f.display().to_string());
            }
        }
    }
    if failures.is_empty() {
        Ok(format!(
            "{text}{} scenarios run, results under {}",
            files.len(),
            out.display()
        ))
    } else {
        Err(Error::InvalidInput(format!(
            "{text}{} of {} scenarios failed: {}",
            failures.len(),
            files.len(),
            failures.join(", ")
        )))
    }
}

/// `slap import gazebo|map`: writes a complete, validated scenario file to `out` (refused if
/// it exists, unless `force`) and says what it holds.
///
/// # Errors
/// Import and validation errors; [`Error::OutputExists`]; I/O errors.
pub fn import_command(
    opts: &slap::scenario::ImportOptions,
    out: &Path,
    force: bool,
) -> Result<String> {
    if out.exists() && !force {
        return Err(Error::OutputExists {
            dir: out.parent().map(Path::to_path_buf).unwrap_or_default(),
            file: out
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default(),
            hint: "pass --force to overwrite it".into(),
        });
    }
    let (spec, report) = slap::scenario::import_scenario(opts, out)?;
    let origin = match &opts.source {
        slap::scenario::ImportSource::Gazebo(p) | slap::scenario::ImportSource::Map(p) => {
            p.display().to_string()
        }
    };
    slap::scenario::write_scenario(&spec, out, &origin)?;
    let mut msg = format!(
        "{}: {} obstacles ({} ellipses), start {:?}, goal {:?}, {} landmarks, body radius {} m, horizon {} steps of {} s",
        out.display(),
        report.obstacles,
        report.ellipses,
        opts.start,
        opts.goal,
        opts.landmarks.len(),
        opts.body_radius,
        spec.planner.horizon,
        spec.dt,
    );
    if !report.skipped.is_empty() {
        msg.push_str(&format!("\nskipped {} geometries:", report.skipped.len()));
        for s in report.skipped.iter().take(20) {
            msg.push_str(&format!("\n  {s}"));
        }
        if report.skipped.len() > 20 {
            msg.push_str(&format!("\n  … and {} more", report.skipped.len() - 20));
        }
    }
    Ok(msg)
}
