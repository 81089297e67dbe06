//! The commands behind the CLI, as library functions returning the text they print (so they
//! are testable without a process).

use crate::belief::estimate;
use crate::output::plot::{bodies_along, draw_svg, run_figure, Figure, PathLayer};
use crate::output::write_json;
use crate::planner::{candidate_paths, Plan, PlanRequest, Planner};
use crate::scenario::{self, Scenario};
use crate::sim::record::EllipseRecord;
use crate::sim::{self, RunRecord};
use crate::{Error, Result};
use plotters::style::RGBColor;
use rand::SeedableRng;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn out_dir(out: Option<&Path>, sc: &Scenario) -> PathBuf {
    out.map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("out").join(&sc.name))
}

/// One-screen summary of a run.
pub fn summarize(run: &RunRecord) -> String {
    let s = &run.summary;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "scenario {} (model {}, seed {})",
        run.scenario, run.model, run.seed
    );
    let _ = writeln!(t, "  success          {}", s.success);
    let _ = writeln!(t, "  stop reason      {:?}", s.stop_reason);
    let _ = writeln!(
        t,
        "  steps            {} ({:.1} s)",
        s.steps,
        s.steps as f64 * run.dt
    );
    let _ = writeln!(t, "  goal probability {:.3}", s.final_goal_probability);
    let _ = writeln!(t, "  final error      {:.4} m", s.final_error);
    let _ = writeln!(t, "  path length      {:.3} m", s.path_length);
    let _ = writeln!(t, "  effort           {:.3}", s.effort);
    let _ = writeln!(t, "  collisions       {}", s.collisions);
    if s.goal_blocked_steps > 0 {
        let _ = writeln!(t, "  goal blocked     {} steps", s.goal_blocked_steps);
    }
    let _ = write!(
        t,
        "  plan time        median {:.3} ms, p95 {:.3} ms, max {:.3} ms",
        s.plan_time_ms.median, s.plan_time_ms.p95, s.plan_time_ms.max
    );
    t
}

/// `slap run`: the closed loop; writes `run.json` and `run.svg`.
///
/// # Errors
/// Scenario and I/O errors.
pub fn run_command(file: &Path, seed: Option<u64>, out: Option<&Path>) -> Result<String> {
    let sc = scenario::load(file)?;
    let run = sim::run(&sc, seed.unwrap_or(sc.seed))?;
    let dir = out_dir(out, &sc);
    write_json(&dir.join("run.json"), &run)?;
    draw_svg(&run_figure(&run), &dir.join("run.svg"))?;
    Ok(format!(
        "{}\n  wrote {}/run.json, run.svg",
        summarize(&run),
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
    saturation: crate::model::Saturation,
    info_weight: f64,
    effort_weight: &'a [f64],
    landmarks: Vec<[f64; 2]>,
    info_aggregation: crate::model::InfoAggregation,
    barrier: crate::planner::BarrierSettings,
    balls: &'a [crate::planner::BodyBall],
    particles: Vec<Vec<f64>>,
    weights: &'a [f64],
}

#[derive(Serialize)]
struct PlanFile<'a> {
    scenario: &'a str,
    seed: u64,
    status: crate::planner::PlanStatus,
    cost: crate::planner::CostBreakdown,
    terminal_residual: f64,
    max_saturation_violation: f64,
    plan_time_ms: f64,
    controls: &'a [Vec<f64>],
    map_trajectory: &'a [Vec<f64>],
    chosen: usize,
    candidates: &'a [crate::planner::Candidate],
    instance: Instance<'a>,
}

fn matrix_rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect())
        .collect()
}

/// Makes the first plan of a scenario from its initial belief (seeded as in `run`).
///
/// # Errors
/// Sampling and planning errors.
pub fn first_plan(
    sc: &Scenario,
    seed: u64,
) -> Result<(
    Plan,
    crate::belief::Particles,
    Vec<f64>,
    nalgebra::DMatrix<f64>,
)> {
    let model = sc.robot.model.as_ref();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(0);
    let particles = sc.belief.initial.sample(sc.belief.particles, &mut rng)?;
    let x_hat = estimate(&particles, model, sc.belief.estimator);
    let s0 = particles.second_moment_about(&x_hat, model);
    let mut planner = Planner::new(sc.planner.clone());
    let (paths, _) = candidate_paths(
        [x_hat[0], x_hat[1]],
        [sc.goal.state[0], sc.goal.state[1]],
        &sc.homotopy_ellipses,
        sc.planner.homotopy_classes,
    );
    let req = PlanRequest {
        model,
        sensor: &sc.sensor,
        dt: sc.dt,
        horizon: sc.planner.horizon,
        x_hat: &x_hat,
        s0: &s0,
        goal: &sc.goal.state,
        balls: &sc.robot.balls,
        obstacles: &sc.barrier_frames,
        paths: &paths,
    };
    let plan = planner.plan(&req)?;
    Ok((plan, particles, x_hat, s0))
}

/// `slap plan`: one plan from the initial belief; writes `plan.json` and `plan.svg`.
///
/// # Errors
/// Scenario, planning and I/O errors.
pub fn plan_command(file: &Path, seed: Option<u64>, out: Option<&Path>) -> Result<String> {
    let sc = scenario::load(file)?;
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
            landmarks: sc.sensor.landmarks.iter().map(|l| l.position).collect(),
            info_aggregation: sc.sensor.aggregation,
            barrier: sc.planner.barrier,
            balls: &sc.robot.balls,
            particles: (0..particles.len())
                .map(|i| particles.state(i).to_vec())
                .collect(),
            weights: particles.weights(),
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
        landmarks: sc.sensor.landmarks.iter().map(|l| l.position).collect(),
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
        "scenario {}: plan {:?}, cost {:.6} (info {:.6}, effort {:.6}, obstacle {:.6}), residual {:.2e}, saturation violation {:.2e}, {} candidates, {} iterations, {:.3} ms\n  wrote {}/plan.json, plan.svg",
        sc.name,
        plan.status,
        best.cost.total,
        best.cost.info,
        best.cost.effort,
        best.cost.obstacle,
        best.solve.terminal_residual,
        best.solve.max_saturation_violation,
        plan.candidates.len(),
        best.solve.inner_iterations,
        plan.plan_time_ms,
        dir.display()
    ))
}

/// `slap check`: validation only.
///
/// # Errors
/// The scenario's first problem.
pub fn check_command(file: &Path) -> Result<String> {
    let sc = scenario::load(file)?;
    Ok(format!(
        "{}: ok (model {}, {} particles, {} landmarks, horizon {}, {} steps max)",
        file.display(),
        sc.robot.model.name(),
        sc.belief.particles,
        sc.sensor.landmarks.len(),
        sc.planner.horizon,
        sc.max_steps
    ))
}

/// `slap demo`: every `*.toml` under `scenarios` (sorted), each into `out/<name>/`.
///
/// # Errors
/// I/O errors listing the directory; a failing scenario is reported and the others still run,
/// then the command fails.
pub fn demo_command(scenarios: &Path, out: &Path) -> Result<String> {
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
    let mut text = String::new();
    let mut failures = Vec::new();
    for f in &files {
        let stem = f
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        match run_command(f, None, Some(&out.join(&stem))) {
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
