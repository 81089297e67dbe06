//! `slap bench`: a fixed timing suite with provenance, the scaling experiments of
//! `docs/performance.md`, and the replay of one plan instance for the IPOPT comparison
//! (`bench/ipopt/`).
//!
//! Every timing is wall-clock time of one call on the current thread, measured with
//! [`Instant`] around the call only (set-up such as cloning the particles is outside), after
//! one untimed warm-up call; a row reports the median and the 95th percentile (nearest
//! rank) over its repetitions. The scenarios are the shipped files, compiled in, so the
//! suite does not depend on the working directory.
//!
//! What the paper's analysis predicts, and the scaling mode measures: a plan costs
//! `O(K n³ + N n²)` — linear in the horizon `K` (a Riccati step, not a dense KKT solve), and
//! flat in the particle count `N` once `S_t` is computed (`O(N n²)`, once per plan); the
//! filter update is linear in `N`; the binned MAP estimate is `O(N)` plus a grid term.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use slap::belief::{estimate, map_estimate, ParticleFilter, Particles};
use slap::controller::Controller;
use slap::controller::FirstPlanInput;
use slap::eval::stats::log_log_slope;
use slap::eval::Provenance;
use slap::output::plot::{write_figure, Drawable};
use slap::planner::derivatives::{stage_derivatives, StageDerivatives};
use slap::planner::{
    candidate_paths, controls_along_path, evaluate, solver_for, CostBreakdown, InitialPath,
    ObstacleIndex, PlanRequest, Planner, Problem, Start, Workspace,
};
use slap::scenario::{self, Scenario};
use slap::sim::{sense, Simulation, TimeStats};
use slap::{Error, Result};
use std::fmt::Write as _;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const CONVEX: &str = include_str!("../../../scenarios/convex.toml");
const COMPARISON: &str = include_str!("../../../scenarios/comparison.toml");
const DYNAMIC: &str = include_str!("../../../scenarios/dynamic.toml");
const YOUBOT: &str = include_str!("../../../scenarios/youbot.toml");

/// Particle counts of the filter and MAP rows of the suite.
pub const SUITE_PARTICLES: [usize; 4] = [100, 1_000, 10_000, 100_000];

/// One timed row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchRow {
    /// `scenario/what`, e.g. `comparison/plan_one_candidate`.
    pub name: String,
    /// Median wall-clock time of one call (ms).
    pub median_ms: f64,
    /// 95th percentile, nearest rank (ms).
    pub p95_ms: f64,
    /// Timed repetitions.
    pub iterations: usize,
}

/// Where and with what a benchmark ran.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchProvenance {
    /// `slap` version, git revision, host and date ([`Provenance`]).
    #[serde(flatten)]
    pub provenance: Provenance,
    /// CPU model (`/proc/cpuinfo`), `"unknown"` elsewhere.
    pub cpu: String,
    /// Logical CPUs available to the process.
    pub cpus: usize,
    /// Build profile of the binary: `"release"` or `"debug"`.
    pub profile: String,
    /// `"full"` or `"quick"` (a smoke run with minimal repetitions: not a measurement).
    pub mode: String,
}

impl BenchProvenance {
    fn now(quick: bool) -> Self {
        Self {
            provenance: Provenance::now(),
            cpu: cpu_model(),
            cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
            profile: if cfg!(debug_assertions) {
                "debug"
            } else {
                "release"
            }
            .into(),
            mode: if quick { "quick" } else { "full" }.into(),
        }
    }
}

/// The suite's result: provenance, then the rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    /// Provenance (flattened into the top-level object in JSON).
    #[serde(flatten)]
    pub provenance: BenchProvenance,
    /// One row per timed operation.
    pub results: Vec<BenchRow>,
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// How long to keep repeating one row.
#[derive(Debug, Clone, Copy)]
struct Budget {
    time: Duration,
    min_iters: usize,
    max_iters: usize,
}

impl Budget {
    fn new(quick: bool) -> Self {
        if quick {
            Self {
                time: Duration::ZERO,
                min_iters: 2,
                max_iters: 2,
            }
        } else {
            Self {
                time: Duration::from_millis(400),
                min_iters: 10,
                max_iters: 20_000,
            }
        }
    }
}

/// Times `routine(setup())` (only the routine) until the budget is spent.
fn measure<S, T>(
    name: &str,
    budget: Budget,
    mut setup: impl FnMut() -> S,
    mut routine: impl FnMut(S) -> T,
) -> BenchRow {
    black_box(routine(setup()));
    let mut times = Vec::new();
    let start = Instant::now();
    while times.len() < budget.min_iters
        || (start.elapsed() < budget.time && times.len() < budget.max_iters)
    {
        let s = setup();
        let t0 = Instant::now();
        black_box(routine(s));
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    let TimeStats {
        median: median_ms,
        p95: p95_ms,
        ..
    } = TimeStats::of(&times);
    BenchRow {
        name: name.into(),
        median_ms,
        p95_ms,
        iterations: times.len(),
    }
}

fn shipped(text: &str, name: &str) -> Result<Scenario> {
    scenario::from_toml(text, Path::new(&format!("scenarios/{name}.toml")))
}

/// The problem a plan builds for candidate `i` of the first plan (no warm start), built by
/// the planner's own constructor ([`PlanRequest::problem`]) with the plan's spatial index
/// ([`plan_index`]), and its initial controls.
fn candidate_problem<'a>(
    sc: &'a Scenario,
    input: &'a FirstPlanInput,
    index: Option<&'a ObstacleIndex>,
    i: usize,
) -> Result<(Problem<'a>, Vec<f64>)> {
    let model = sc.robot.model.as_ref();
    let k = sc.planner.horizon;
    let straight = [
        [input.x_hat[0], input.x_hat[1]],
        [sc.goal.state[0], sc.goal.state[1]],
    ];
    let path: &[[f64; 2]] = if input.paths.is_empty() {
        if i > 0 {
            return Err(Error::InvalidInput(format!(
                "candidate {i}: the scenario has one candidate (the straight line)"
            )));
        }
        &straight
    } else {
        &input
            .paths
            .get(i)
            .ok_or_else(|| {
                Error::InvalidInput(format!(
                    "candidate {i}: the scenario has {} candidates",
                    input.paths.len()
                ))
            })?
            .points
    };
    let u = controls_along_path(model, &input.x_hat, &sc.goal.state, path, k, sc.dt);
    let p = input.request(sc).problem(&sc.planner, index, &u)?;
    Ok((p, u))
}

/// The spatial index a plan of the scenario builds (none without obstacles).
fn plan_index(sc: &Scenario) -> Option<ObstacleIndex> {
    (!sc.barrier_frames.is_empty())
        .then(|| ObstacleIndex::new(&sc.barrier_frames, &sc.planner.barrier))
}

/// A request like `input.request(sc)` restricted to the first `paths` initial paths.
fn request_with<'a>(
    sc: &'a Scenario,
    input: &'a FirstPlanInput,
    paths: &'a [InitialPath],
) -> PlanRequest<'a> {
    PlanRequest {
        paths,
        ..input.request(sc)
    }
}

/// Particles of the scenario's prior with `n` particles (seeded).
fn prior(sc: &Scenario, n: usize, seed: u64) -> Result<Particles> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    sc.belief.initial.sample(n, &mut rng)
}

/// Filter-update fixture: particles, a control and a reading at the true start after it.
struct FilterCase {
    particles: Particles,
    u: Vec<f64>,
    z: Vec<f64>,
    mask: Vec<bool>,
}

fn filter_case(sc: &Scenario, n: usize) -> Result<FilterCase> {
    let model = sc.robot.model.as_ref();
    let particles = prior(sc, n, 7)?;
    let u = vec![0.3; model.control_dim()];
    let mut x = vec![0.0; model.state_dim()];
    model.step(&sc.robot.start, &u, sc.dt, &mut x);
    let (z, mask) = sense(sc.sensor.as_ref(), &x, &mut ChaCha8Rng::seed_from_u64(8));
    Ok(FilterCase {
        particles,
        u,
        z,
        mask,
    })
}

/// Times one [`ParticleFilter::update`] (predict, reweight, resample if due) with `n`
/// particles of the scenario's prior.
fn filter_row(name: &str, sc: &Scenario, n: usize, budget: Budget) -> Result<BenchRow> {
    let case = filter_case(sc, n)?;
    let filter = ParticleFilter::new(sc.belief.filter)?;
    let model = sc.robot.model.as_ref();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut failure = None;
    let row = measure(
        name,
        budget,
        || case.particles.clone(),
        |mut p| {
            let r = filter.update(
                &mut p,
                model,
                sc.sensor.as_ref(),
                &case.u,
                sc.dt,
                &case.z,
                &case.mask,
                &mut rng,
            );
            if let Err(e) = r {
                failure = Some(e);
            }
            p
        },
    );
    failure.map_or(Ok(row), Err)
}

/// Times [`map_estimate`] on `n` particles of the scenario's prior.
fn map_row(name: &str, sc: &Scenario, n: usize, budget: Budget) -> Result<BenchRow> {
    let particles = prior(sc, n, 11)?;
    let model = sc.robot.model.as_ref();
    Ok(measure(
        name,
        budget,
        || (),
        |()| map_estimate(&particles, model),
    ))
}

/// Times one plan of `req` by a fresh planner (no warm start).
fn plan_row(name: &str, sc: &Scenario, req: &PlanRequest, budget: Budget) -> Result<BenchRow> {
    Planner::new(sc.planner.clone()).plan(req)?;
    Ok(measure(
        name,
        budget,
        || Planner::new(sc.planner.clone()),
        |mut pl| pl.plan(req).map(|p| p.chosen),
    ))
}

/// Times one cost + exact gradient evaluation of the first candidate's problem at its
/// initial guess.
fn cost_gradient_row(name: &str, p: &Problem, u: &[f64], budget: Budget) -> BenchRow {
    let mut ws = Workspace::new(p.nx(), p.nu(), p.horizon);
    let mut g = vec![0.0; u.len()];
    measure(
        name,
        budget,
        || (),
        |()| evaluate(p, u, &mut ws, Some(&mut g)).total,
    )
}

/// Times one evaluation of the cost with the stage derivatives Newton uses per iteration.
fn stage_derivatives_row(name: &str, p: &Problem, u: &[f64], budget: Budget) -> BenchRow {
    let mut ws = Workspace::new(p.nx(), p.nu(), p.horizon);
    let mut d = StageDerivatives::new(p.nx(), p.horizon);
    measure(
        name,
        budget,
        || (),
        |()| stage_derivatives(p, u, &mut ws, &mut d).total,
    )
}

/// Reach of the barrier (m) in the far-ellipse rows.
pub const FAR_REACH: f64 = 1.0;
/// Extra ellipses of the far-ellipse rows.
pub const FAR_ELLIPSES: usize = 500;

/// The barrier's cost against map size: the comparison scenario's chosen candidate with the
/// barrier's reach set to [`FAR_REACH`], evaluated (cost + gradient, and the stage
/// derivatives) as shipped and with [`FAR_ELLIPSES`] extra ellipses (copies of its own, on a
/// 25 × 20 grid 0.6 m apart, 30 m from the path), through the plan's spatial index.
fn far_ellipse_rows(budget: Budget) -> Result<Vec<BenchRow>> {
    let mut sc = shipped(COMPARISON, "comparison")?;
    sc.planner.barrier.reach = Some(FAR_REACH);
    let input = FirstPlanInput::new(&sc, sc.seed)?;
    let chosen = Planner::new(sc.planner.clone())
        .plan(&input.request(&sc))?
        .chosen;
    let mut far = sc.barrier_frames.clone();
    for ball in &mut far {
        for frame in ball.iter_mut() {
            let own = frame.clone();
            for i in 0..FAR_ELLIPSES {
                let Some(e) = own.get(i % own.len().max(1)) else {
                    break;
                };
                let c = e.ellipse.center;
                let to = [30.0 + 0.6 * (i % 25) as f64, 30.0 + 0.6 * (i / 25) as f64];
                frame.push(e.moved([c[0], c[1]], to, 0.0));
            }
        }
    }
    let mut rows = Vec::new();
    for (label, frames) in [("", &sc.barrier_frames), ("_500_far", &far)] {
        let index = ObstacleIndex::new(frames, &sc.planner.barrier);
        let mut with = sc.clone();
        with.barrier_frames = frames.clone();
        let (p, u0) = candidate_problem(&with, &input, Some(&index), chosen)?;
        rows.push(cost_gradient_row(
            &format!("barrier/cost_gradient_reach1m{label}"),
            &p,
            &u0,
            budget,
        ));
        rows.push(stage_derivatives_row(
            &format!("barrier/stage_derivatives_reach1m{label}"),
            &p,
            &u0,
            budget,
        ));
    }
    Ok(rows)
}

/// Times one bare solve of a problem from `u0` (the solver and its memory reused).
fn solve_row(name: &str, sc: &Scenario, p: &Problem, u0: &[f64], budget: Budget) -> BenchRow {
    let mut solver = solver_for(&sc.planner.solver);
    let n1 = p.goal.len();
    measure(
        name,
        budget,
        || Start::cold(u0.to_vec(), n1),
        |mut start| solver.solve(p, &mut start, None).map(|r| r.status),
    )
}

/// Times closed-loop steps of a scenario: runs of up to `steps` steps from the start are
/// repeated until the budget is spent, each step timed (plan + apply + observe + filter +
/// tracker), so the row is the distribution of a step over the first `steps` of a run.
fn closed_loop_row(name: &str, sc: &Scenario, steps: usize, budget: Budget) -> Result<BenchRow> {
    let mut times = Vec::new();
    let start = Instant::now();
    let mut first = true;
    while times.len() < budget.min_iters
        || (start.elapsed() < budget.time && times.len() < budget.max_iters)
    {
        let agent = Controller::new(sc, sc.seed)?;
        let mut sim = Simulation::new(sc, sc.seed, agent)?;
        for _ in 0..steps {
            let t0 = Instant::now();
            if black_box(sim.step()).is_none() {
                break;
            }
            if !first {
                times.push(t0.elapsed().as_secs_f64() * 1e3);
            }
            first = false;
            if times.len() >= budget.max_iters.max(budget.min_iters) {
                break;
            }
        }
        if let Some(slap::sim::StopReason::PlannerError { message }) = sim.stop_reason() {
            return Err(Error::Solver(format!("{name}: {message}")));
        }
        if sim.stop_reason().is_some() && times.is_empty() {
            return Err(Error::InvalidInput(format!(
                "{name}: the closed loop stops before a second step"
            )));
        }
    }
    let TimeStats {
        median: median_ms,
        p95: p95_ms,
        ..
    } = TimeStats::of(&times);
    Ok(BenchRow {
        name: name.into(),
        median_ms,
        p95_ms,
        iterations: times.len(),
    })
}

/// Where `youbot` (with `[planner.margin] sigmas = 1`) explores at step 20 of seed 1: the
/// estimate between its obstacles, on the way to the goal.
const YOUBOT_EXPLORE_FROM: [f64; 2] = [-0.3732, 1.9295];

/// Times the homotopy explorer on `youbot` from [`YOUBOT_EXPLORE_FROM`] to the goal (the
/// scenario's classes): around its ellipses, and around those of the largest belief margin
/// (`[planner.margin]`, `docs/barrier.md`), where the ellipses merge, fewer classes exist
/// than are asked for and Yen's enumeration runs to its cap (`docs/homotopy.md`).
fn explore_rows(budget: Budget) -> Result<Vec<BenchRow>> {
    let sc = shipped(
        &format!("{YOUBOT}\n[planner.margin]\nsigmas = 1.0\n"),
        "youbot",
    )?;
    let to = [sc.goal.state[0], sc.goal.state[1]];
    let top = sc.margin_layers.len();
    Ok([("youbot/explore", 0), ("youbot/explore_margin", top)]
        .into_iter()
        .map(|(name, level)| {
            let ellipses = sc.layer(level).homotopy_ellipses;
            let classes = sc.planner.homotopy_classes;
            measure(
                name,
                budget,
                || (),
                |()| {
                    candidate_paths(YOUBOT_EXPLORE_FROM, to, ellipses, classes)
                        .0
                        .len()
                },
            )
        })
        .collect())
}

/// Runs the fixed suite. `quick` repeats every row twice only (for tests): its numbers are
/// not measurements.
///
/// # Errors
/// A shipped scenario that fails to load or plan (a bug).
pub fn run_suite(quick: bool) -> Result<BenchReport> {
    let budget = Budget::new(quick);
    let mut rows = Vec::new();
    for (name, text) in [
        ("convex", CONVEX),
        ("comparison", COMPARISON),
        ("youbot", YOUBOT),
    ] {
        let sc = shipped(text, name)?;
        let input = FirstPlanInput::new(&sc, sc.seed)?;
        let req = input.request(&sc);
        let index = plan_index(&sc);
        // The candidate `slap plan` chooses; its initial path alone is "one candidate".
        let chosen = Planner::new(sc.planner.clone()).plan(&req)?.chosen;
        let (p, u0) = candidate_problem(&sc, &input, index.as_ref(), chosen)?;
        rows.push(cost_gradient_row(
            &format!("{name}/cost_gradient"),
            &p,
            &u0,
            budget,
        ));
        if input.paths.len() > 1 {
            for i in 0..input.paths.len() {
                let (p, u0) = candidate_problem(&sc, &input, index.as_ref(), i)?;
                rows.push(solve_row(
                    &format!("{name}/solve_candidate{i}"),
                    &sc,
                    &p,
                    &u0,
                    budget,
                ));
            }
            let one = request_with(&sc, &input, &input.paths[chosen..=chosen]);
            rows.push(plan_row(
                &format!("{name}/plan_one_candidate"),
                &sc,
                &one,
                budget,
            )?);
            rows.push(plan_row(
                &format!("{name}/plan_all_candidates"),
                &sc,
                &req,
                budget,
            )?);
        } else {
            rows.push(solve_row(&format!("{name}/solve"), &sc, &p, &u0, budget));
            rows.push(plan_row(&format!("{name}/plan"), &sc, &req, budget)?);
        }
    }
    rows.extend(far_ellipse_rows(budget)?);
    let dynamic = shipped(DYNAMIC, "dynamic")?;
    rows.push(closed_loop_row(
        "dynamic/closed_loop_step",
        &dynamic,
        10,
        budget,
    )?);
    let comparison = shipped(COMPARISON, "comparison")?;
    for n in SUITE_PARTICLES {
        rows.push(filter_row(
            &format!("filter/update_n{n}"),
            &comparison,
            n,
            budget,
        )?);
    }
    let youbot = shipped(YOUBOT, "youbot")?;
    for n in SUITE_PARTICLES {
        rows.push(map_row(&format!("map/n{n}"), &youbot, n, budget)?);
    }
    rows.extend(explore_rows(budget)?);
    Ok(BenchReport {
        provenance: BenchProvenance::now(quick),
        results: rows,
    })
}

/// The suite as a table.
pub fn format_table(r: &BenchReport) -> String {
    let p = &r.provenance;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "slap {} ({}), {} profile, {} mode",
        p.provenance.version, p.provenance.git_revision, p.profile, p.mode
    );
    let _ = writeln!(
        t,
        "host {}, CPU {} ({} logical CPUs), {}",
        p.provenance.host, p.cpu, p.cpus, p.provenance.date
    );
    let _ = writeln!(
        t,
        "{:<36} {:>11} {:>11} {:>10}",
        "name", "median_ms", "p95_ms", "iterations"
    );
    for row in &r.results {
        let _ = writeln!(
            t,
            "{:<36} {:>11.4} {:>11.4} {:>10}",
            row.name, row.median_ms, row.p95_ms, row.iterations
        );
    }
    let _ = write!(
        t,
        "filter: {} landmark(s) (comparison scenario); map: 3-D particles (youbot prior); dynamic: a step over the first 10 steps of a run",
        shipped(COMPARISON, "comparison").map_or(0, |s| s.landmarks.len())
    );
    t
}

// ---------------------------------------------------------------------------------------
// Scaling experiments.

/// One measured point of a scaling series.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScalingPoint {
    /// The swept quantity (`K` or `N`).
    pub x: f64,
    /// Median time (ms).
    pub median_ms: f64,
    /// 95th percentile (ms).
    pub p95_ms: f64,
    /// Solver iterations of one call, where that applies (Newton iterations of the plan's
    /// chosen candidate), else `null`.
    pub solver_iterations: Option<usize>,
}

/// A scaling series: what was swept and timed, the points and the fitted log-log slope.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScalingSeries {
    /// Name, e.g. `plan_vs_k/convex`.
    pub name: String,
    /// What was timed.
    pub description: String,
    /// The swept quantity: `"K"` or `"N"`.
    pub x_label: String,
    /// Points, in sweep order.
    pub points: Vec<ScalingPoint>,
    /// Least-squares slope of `ln median_ms` against `ln x`.
    pub log_log_slope: f64,
}

/// All scaling series with provenance (`DIR/scaling.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScalingReport {
    /// Provenance.
    #[serde(flatten)]
    pub provenance: BenchProvenance,
    /// The series.
    pub series: Vec<ScalingSeries>,
}

fn series(
    name: &str,
    description: &str,
    x_label: &str,
    points: Vec<ScalingPoint>,
) -> ScalingSeries {
    let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.x, p.median_ms)).collect();
    ScalingSeries {
        name: name.into(),
        description: description.into(),
        x_label: x_label.into(),
        log_log_slope: log_log_slope(&xy),
        points,
    }
}

/// The scenario with horizon `k` over the same duration `K₀·dt₀` (so the same path length).
fn with_horizon(sc: &Scenario, k: usize) -> Scenario {
    let mut s = sc.clone();
    let duration = sc.planner.horizon as f64 * sc.dt;
    s.planner.horizon = k;
    s.dt = duration / k as f64;
    s
}

/// The request restricted to the initial path of the candidate a full plan chooses (the
/// whole request when there are no paths).
fn chosen_only<'a>(sc: &'a Scenario, input: &'a FirstPlanInput) -> Result<PlanRequest<'a>> {
    let req = input.request(sc);
    if input.paths.is_empty() {
        return Ok(req);
    }
    let c = Planner::new(sc.planner.clone()).plan(&req)?.chosen;
    Ok(request_with(sc, input, &input.paths[c..=c]))
}

/// Plan time against `K` at the same path length and duration, for the chosen candidate.
fn plan_vs_k(sc: &Scenario, ks: &[usize], budget: Budget) -> Result<Vec<ScalingPoint>> {
    let mut out = Vec::new();
    for &k in ks {
        let s = with_horizon(sc, k);
        let input = FirstPlanInput::new(&s, s.seed)?;
        let req = chosen_only(&s, &input)?;
        let plan = Planner::new(s.planner.clone()).plan(&req)?;
        let row = plan_row("", &s, &req, budget)?;
        out.push(ScalingPoint {
            x: k as f64,
            median_ms: row.median_ms,
            p95_ms: row.p95_ms,
            solver_iterations: Some(plan.best().solve.inner_iterations),
        });
    }
    Ok(out)
}

/// The one-off `O(N n²)` part of a plan (estimate and `S_0`) and the plan itself (first
/// candidate alone) against `N`.
fn plan_vs_n(
    sc: &Scenario,
    ns: &[usize],
    budget: Budget,
) -> Result<(Vec<ScalingPoint>, Vec<ScalingPoint>)> {
    let model = sc.robot.model.as_ref();
    let (mut moments, mut plans) = (Vec::new(), Vec::new());
    for &n in ns {
        let mut s = sc.clone();
        s.belief.particles = n;
        let input = FirstPlanInput::new(&s, s.seed)?;
        let row = measure(
            "",
            budget,
            || (),
            |()| {
                let x = estimate(&input.particles, model, s.belief.estimator);
                input.particles.second_moment_about(&x, model)
            },
        );
        moments.push(ScalingPoint {
            x: n as f64,
            median_ms: row.median_ms,
            p95_ms: row.p95_ms,
            solver_iterations: None,
        });
        let req = chosen_only(&s, &input)?;
        let plan = Planner::new(s.planner.clone()).plan(&req)?;
        let row = plan_row("", &s, &req, budget)?;
        plans.push(ScalingPoint {
            x: n as f64,
            median_ms: row.median_ms,
            p95_ms: row.p95_ms,
            solver_iterations: Some(plan.best().solve.inner_iterations),
        });
    }
    Ok((moments, plans))
}

fn points_of(rows: Vec<(usize, BenchRow)>) -> Vec<ScalingPoint> {
    rows.into_iter()
        .map(|(n, r)| ScalingPoint {
            x: n as f64,
            median_ms: r.median_ms,
            p95_ms: r.p95_ms,
            solver_iterations: None,
        })
        .collect()
}

/// Horizons of the K sweep.
pub const SCALING_HORIZONS: [usize; 5] = [30, 60, 120, 240, 480];
/// Particle counts of the N sweeps.
pub const SCALING_PARTICLES: [usize; 7] = [100, 300, 1_000, 3_000, 10_000, 30_000, 100_000];

/// Runs the scaling experiments (`quick`: two repetitions per point and the small end of
/// each sweep only, for tests).
///
/// # Errors
/// A shipped scenario that fails to load or plan.
pub fn run_scaling(quick: bool) -> Result<ScalingReport> {
    let budget = Budget::new(quick);
    let ks: &[usize] = if quick {
        &SCALING_HORIZONS[..2]
    } else {
        &SCALING_HORIZONS
    };
    let ns: &[usize] = if quick {
        &SCALING_PARTICLES[..3]
    } else {
        &SCALING_PARTICLES
    };
    let convex = shipped(CONVEX, "convex")?;
    let comparison = shipped(COMPARISON, "comparison")?;
    let youbot = shipped(YOUBOT, "youbot")?;
    let mut out = vec![
        series(
            "plan_vs_k/convex",
            "one plan of the convex scenario (one candidate), K steps over the same 8 s",
            "K",
            plan_vs_k(&convex, ks, budget)?,
        ),
        series(
            "plan_vs_k/comparison",
            "one plan of the comparison scenario, the chosen homotopy candidate alone, K steps over the same 12 s",
            "K",
            plan_vs_k(&comparison, ks, budget)?,
        ),
    ];
    let (moments, plans) = plan_vs_n(&comparison, ns, budget)?;
    out.push(series(
        "moments_vs_n/comparison",
        "the one-off O(N n²) part of a plan: point estimate (MAP) and S_0",
        "N",
        moments,
    ));
    out.push(series(
        "plan_vs_n/comparison",
        "one plan of the comparison scenario (the chosen candidate alone) given S_0",
        "N",
        plans,
    ));
    let mut rows = Vec::new();
    for &n in ns {
        rows.push((n, filter_row("", &comparison, n, budget)?));
    }
    out.push(series(
        "filter_vs_n/comparison",
        "one particle-filter update (predict, reweight, resample when due), 1 landmark",
        "N",
        points_of(rows),
    ));
    for (label, sc) in [("2d", &comparison), ("3d", &youbot)] {
        let mut rows = Vec::new();
        for &n in ns {
            rows.push((n, map_row("", sc, n, budget)?));
        }
        out.push(series(
            &format!("map_vs_n/{label}"),
            &format!(
                "MAP estimate (exact or binned KDE, whichever the cost model picks), {label} prior"
            ),
            "N",
            points_of(rows),
        ));
    }
    // The K sweep's duration is the scenario's: fix the description to the measured one.
    for s in out.iter_mut().filter(|s| s.name == "plan_vs_k/convex") {
        s.description = format!(
            "one plan of the convex scenario (one candidate), K steps over the same {} s",
            convex.planner.horizon as f64 * convex.dt
        );
    }
    Ok(ScalingReport {
        provenance: BenchProvenance::now(quick),
        series: out,
    })
}

/// The scaling report as a table.
pub fn format_scaling(r: &ScalingReport) -> String {
    let mut t = String::new();
    for s in &r.series {
        let _ = writeln!(
            t,
            "{} (log-log slope {:.3}): {}",
            s.name, s.log_log_slope, s.description
        );
        for p in &s.points {
            let it = p
                .solver_iterations
                .map_or(String::new(), |i| format!("  iterations {i}"));
            let _ = writeln!(
                t,
                "  {} = {:>7}  median {:>10.4} ms  p95 {:>10.4} ms{it}",
                s.x_label, p.x, p.median_ms, p.p95_ms
            );
        }
    }
    t
}

/// Four log-log panels of the scaling series (time against K, N).
pub struct ScalingFigure<'a> {
    /// The report.
    pub report: &'a ScalingReport,
}

impl Drawable for ScalingFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 800)
    }

    fn draw_on<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), Box<dyn std::error::Error>>
    where
        DB::ErrorType: 'static,
    {
        use plotters::prelude::*;
        root.fill(&WHITE)?;
        let panels = root.split_evenly((2, 2));
        let groups: [(&str, &[&str]); 4] = [
            (
                "plan time vs horizon K (same path length)",
                &["plan_vs_k/convex", "plan_vs_k/comparison"],
            ),
            (
                "plan vs particles N",
                &["moments_vs_n/comparison", "plan_vs_n/comparison"],
            ),
            ("filter update vs N", &["filter_vs_n/comparison"]),
            ("MAP estimate vs N", &["map_vs_n/2d", "map_vs_n/3d"]),
        ];
        let colors = [
            RGBColor(30, 100, 220),
            RGBColor(220, 90, 20),
            RGBColor(20, 140, 60),
        ];
        for (panel, (title, names)) in panels.iter().zip(groups) {
            let ss: Vec<&ScalingSeries> = names
                .iter()
                .filter_map(|n| self.report.series.iter().find(|s| s.name == *n))
                .collect();
            let logs = |s: &ScalingSeries| -> Vec<(f64, f64)> {
                s.points
                    .iter()
                    .filter(|p| p.x > 0.0 && p.median_ms > 0.0)
                    .map(|p| (p.x.log10(), p.median_ms.log10()))
                    .collect()
            };
            let all: Vec<(f64, f64)> = ss.iter().flat_map(|s| logs(s)).collect();
            if all.is_empty() {
                continue;
            }
            let (x0, x1) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
                (a.0.min(p.0), a.1.max(p.0))
            });
            let (y0, y1) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
                (a.0.min(p.1), a.1.max(p.1))
            });
            let (x0, x1) = (x0 - 0.1, x1 + 0.1);
            let (y0, y1) = ((y0 - 0.3).floor(), (y1 + 0.3).ceil());
            let x_label = ss.first().map_or("", |s| s.x_label.as_str());
            let mut chart = ChartBuilder::on(panel)
                .caption(title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc(format!("{x_label} (log scale)"))
                .y_desc("median time [ms] (log scale)")
                .x_label_formatter(&|v| format!("{:.0}", 10f64.powf(*v)))
                .y_label_formatter(&|v| format!("{:.0e}", 10f64.powf(*v)))
                .light_line_style(WHITE.mix(0.0))
                .draw()?;
            for (s, c) in ss.iter().zip(colors) {
                let pts = logs(s);
                chart
                    .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?
                    .label(format!("{} (slope {:.2})", s.name, s.log_log_slope))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 14, y)], c.stroke_width(2))
                    });
                chart.draw_series(pts.iter().map(|p| Circle::new(*p, 3, c.filled())))?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperLeft)
                .draw()?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// Replay of one plan instance (IPOPT comparison).

/// Our side of the IPOPT comparison for one candidate of a scenario's first plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InstanceReport {
    /// Provenance.
    #[serde(flatten)]
    pub provenance: BenchProvenance,
    /// Scenario name.
    pub scenario: String,
    /// Candidate index (into `plan.json`'s `candidates`).
    pub candidate: usize,
    /// Horizon `K`.
    pub horizon: usize,
    /// Decision variables `K·n_u`.
    pub decision_variables: usize,
    /// Cost of the initial guess.
    pub initial_cost: CostBreakdown,
    /// Cost of our solution.
    pub cost: CostBreakdown,
    /// Solver iterations of one solve.
    pub iterations: usize,
    /// Cost evaluations of one solve (Newton: stage-derivative evaluations plus line-search
    /// trials; PANOC: 0, not counted).
    pub evaluations: usize,
    /// Status of one solve.
    pub status: String,
    /// Terminal residual of our solution (state units).
    pub terminal_residual: f64,
    /// Median over the repeated solves (ms).
    pub solve_median_ms: f64,
    /// 95th percentile (ms).
    pub solve_p95_ms: f64,
    /// Repeated solves timed.
    pub repeats: usize,
    /// Our cost function at the controls given with `--controls` (e.g. IPOPT's), if any.
    pub controls_evaluation: Option<ControlsEvaluation>,
}

/// Our cost and feasibility measures at a given control sequence.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControlsEvaluation {
    /// File the controls came from.
    pub file: String,
    /// Cost terms.
    pub cost: CostBreakdown,
    /// `‖x̂_K − x_g‖` (state units).
    pub terminal_residual: f64,
    /// Largest saturation violation (control units).
    pub max_saturation_violation: f64,
    /// Whether the rollout enters a barrier ellipse (dense check).
    pub enters_obstacle: bool,
}

/// Reads a control sequence: a JSON array of `K` controls, or an object with a `controls`
/// key holding one.
fn read_controls(path: &Path, k: usize, nu: usize) -> Result<Vec<f64>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |m: String| Error::InvalidInput(format!("{}: {m}", path.display()));
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let arr = v.get("controls").unwrap_or(&v);
    let rows: Vec<Vec<f64>> =
        serde_json::from_value(arr.clone()).map_err(|e| bad(format!("controls: {e}")))?;
    if rows.len() != k || rows.iter().any(|r| r.len() != nu) {
        return Err(bad(format!(
            "expected {k} controls of {nu} components, got {} rows",
            rows.len()
        )));
    }
    let flat: Vec<f64> = rows.concat();
    if flat.iter().any(|v| !v.is_finite()) {
        return Err(bad("controls must be finite".into()));
    }
    Ok(flat)
}

/// Replays candidate `candidate` of the first plan of the scenario in `file` (the instance
/// `slap plan` writes to `plan.json`): solves it `repeats` times from its initial guess and,
/// with `controls`, evaluates our cost at those controls.
///
/// # Errors
/// Scenario, candidate index, controls file and solver errors.
pub fn replay_instance(
    file: &Path,
    seed: Option<u64>,
    candidate: usize,
    controls: Option<&Path>,
    repeats: usize,
) -> Result<InstanceReport> {
    let sc = scenario::load(file)?;
    let input = FirstPlanInput::new(&sc, seed.unwrap_or(sc.seed))?;
    let index = plan_index(&sc);
    let (p, u0) = candidate_problem(&sc, &input, index.as_ref(), candidate)?;
    let (nx, nu, k) = (p.nx(), p.nu(), p.horizon);
    let mut ws = Workspace::new(nx, nu, k);
    let n1 = p.goal.len();
    let mut solver = solver_for(&sc.planner.solver);
    let initial_cost = evaluate(&p, &u0, &mut ws, None);
    let mut start = Start::cold(u0.clone(), n1);
    let report = solver.solve(&p, &mut start, None)?;
    let cost = evaluate(&p, &start.controls, &mut ws, None);
    let budget = Budget {
        time: Duration::ZERO,
        min_iters: repeats.max(1),
        max_iters: repeats.max(1),
    };
    let row = measure(
        "",
        budget,
        || Start::cold(u0.clone(), n1),
        |mut v| solver.solve(&p, &mut v, None).map(|r| r.status),
    );
    let controls_evaluation = match controls {
        None => None,
        Some(path) => {
            let v = read_controls(path, k, nu)?;
            let c = evaluate(&p, &v, &mut ws, None);
            let mut r = vec![0.0; n1];
            slap::planner::terminal_from_last_rollout(&p, &ws, &mut r);
            let sat = p.model.saturation();
            Some(ControlsEvaluation {
                file: path.display().to_string(),
                cost: c,
                terminal_residual: r.iter().map(|v| v * v).sum::<f64>().sqrt(),
                max_saturation_violation: v
                    .chunks(nu)
                    .map(|c| sat.violation(c))
                    .fold(0.0, f64::max),
                enters_obstacle: p.trajectory_enters_obstacle(&ws.xs),
            })
        }
    };
    Ok(InstanceReport {
        provenance: BenchProvenance::now(false),
        scenario: sc.name.clone(),
        candidate,
        horizon: k,
        decision_variables: p.n_decision(),
        initial_cost,
        cost,
        iterations: report.inner_iterations,
        evaluations: report.evaluations,
        status: format!("{:?}", report.status),
        terminal_residual: report.terminal_residual,
        solve_median_ms: row.median_ms,
        solve_p95_ms: row.p95_ms,
        repeats: row.iterations,
        controls_evaluation,
    })
}

/// What `slap bench` does.
#[derive(Debug, Clone, PartialEq)]
pub enum BenchMode {
    /// The fixed suite.
    Suite,
    /// The scaling experiments; JSON and figures into the directory.
    Scaling(PathBuf),
    /// Replay one plan instance.
    Instance {
        /// Scenario file.
        file: PathBuf,
        /// Seed of the initial particles (default: the scenario's).
        seed: Option<u64>,
        /// Candidate index.
        candidate: usize,
        /// Controls to evaluate with our cost.
        controls: Option<PathBuf>,
        /// Timed solves.
        repeats: usize,
    },
}

fn to_json<T: Serialize>(v: &T) -> Result<String> {
    serde_json::to_string_pretty(v).map_err(|e| Error::InvalidInput(format!("JSON: {e}")))
}

/// `slap bench`: runs `mode` and returns what to print (JSON with `json`).
///
/// # Errors
/// As [`run_suite`], [`run_scaling`], [`replay_instance`]; I/O errors writing figures.
pub fn bench_command(mode: &BenchMode, json: bool, quick: bool) -> Result<String> {
    match mode {
        BenchMode::Suite => {
            let r = run_suite(quick)?;
            if json {
                to_json(&r)
            } else {
                Ok(format_table(&r))
            }
        }
        BenchMode::Scaling(dir) => {
            let r = run_scaling(quick)?;
            slap::files::write_json(&dir.join("scaling.json"), &r)?;
            write_figure(&ScalingFigure { report: &r }, &dir.join("scaling"))?;
            let wrote = format!(
                "  wrote {}/scaling.json, scaling.svg, scaling.png",
                dir.display()
            );
            if json {
                to_json(&r)
            } else {
                Ok(format!("{}{wrote}", format_scaling(&r)))
            }
        }
        BenchMode::Instance {
            file,
            seed,
            candidate,
            controls,
            repeats,
        } => {
            let r = replay_instance(file, *seed, *candidate, controls.as_deref(), *repeats)?;
            to_json(&r)
        }
    }
}
