//! The Newton solver against PANOC (random convex point-robot instances and the static3
//! vector), on the mecanum base, the O(K)-per-iteration claim by counting (iterations and
//! evaluations stay bounded as K grows 16×), and the analytic barrier Hessians against
//! central differences of the exact gradients.

use nalgebra::{DMatrix, Matrix2, Vector2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slap::geometry::Ellipse;
use slap::model::{
    Holonomic2d, InfoAggregation, Landmark, Mecanum, MecanumGeometry, NoiseGrowth, RangeBearing,
};
use slap::model::{MotionModel, Sensor};
use slap::planner::{
    evaluate, solver_for, BarrierEllipse, BarrierSettings, BodyBall, PlanRequest, PlanStatus,
    PlannerSettings, Problem, SolveReport, SolverMethod, SolverSettings, Start, Workspace,
};

fn sensor(landmarks: &[[f64; 2]], heading: Option<usize>) -> RangeBearing {
    let noise = NoiseGrowth {
        sigma0: 0.01,
        kappa: 0.0,
    };
    RangeBearing {
        landmarks: landmarks
            .iter()
            .map(|l| Landmark { position: *l })
            .collect(),
        range: noise,
        bearing: noise,
        max_range: None,
        heading_index: heading,
        aggregation: InfoAggregation::Sum,
    }
}

fn point() -> BodyBall {
    BodyBall {
        offset: 0.0,
        radius: 0.0,
    }
}

/// What a problem borrows besides the model and the sensor.
struct Data {
    dt: f64,
    k: usize,
    x0: Vec<f64>,
    goal: Vec<f64>,
    s0: DMatrix<f64>,
    balls: Vec<BodyBall>,
    frames: Vec<Vec<Vec<BarrierEllipse>>>,
    settings: PlannerSettings,
}

impl Data {
    /// A point robot instance without obstacles, with the default barrier.
    fn new(dt: f64, k: usize, x0: &[f64], goal: &[f64], s0: DMatrix<f64>, nu: usize) -> Self {
        Self {
            dt,
            k,
            x0: x0.to_vec(),
            goal: goal.to_vec(),
            s0,
            balls: vec![point()],
            frames: vec![],
            settings: PlannerSettings::new(nu),
        }
    }

    /// The problem, with `S_t` propagated along `nominal` (for the point robot `S_t = S_0`).
    fn problem<'a>(
        &'a self,
        model: &'a dyn MotionModel,
        sensor: &'a dyn Sensor,
        nominal: &[f64],
    ) -> Problem<'a> {
        PlanRequest {
            model,
            sensor,
            dt: self.dt,
            horizon: self.k,
            x_hat: &self.x0,
            s0: &self.s0,
            goal: &self.goal,
            balls: &self.balls,
            obstacles: &self.frames,
            paths: &[],
        }
        .problem(&self.settings, None, nominal)
        .expect("valid problem")
    }
}

fn run(p: &Problem, u0: &[f64], method: SolverMethod) -> (Vec<f64>, f64, SolveReport) {
    let settings = SolverSettings {
        method,
        ..SolverSettings::default()
    };
    let mut solver = solver_for(&settings);
    let mut start = Start::cold(u0.to_vec(), p.goal.len());
    let rep = solver.solve(p, &mut start, None).expect("solve");
    let mut ws = Workspace::new(p.nx(), p.nu(), p.horizon);
    let cost = evaluate(p, &start.controls, &mut ws, None).total;
    (start.controls, cost, rep)
}

fn straight(d: &Data) -> Vec<f64> {
    let t = d.k as f64 * d.dt;
    let v = [(d.goal[0] - d.x0[0]) / t, (d.goal[1] - d.x0[1]) / t];
    (0..d.k).flat_map(|_| v).collect()
}

#[test]
fn newton_and_panoc_agree_on_random_convex_point_robot_instances() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for case in 0..6 {
        let k = rng.random_range(15..50);
        let dt = 0.1;
        let u_max = 1.0;
        // Goal between 30% and 90% of the reach: some cases saturate.
        let reach = k as f64 * dt * u_max;
        let d = reach * rng.random_range(0.3..0.9);
        let ang: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let landmarks: Vec<[f64; 2]> = (0..rng.random_range(1..4))
            .map(|_| [rng.random_range(-2.0..3.0), rng.random_range(-2.0..3.0)])
            .collect();
        let model = Holonomic2d {
            process_noise: [0.0; 2],
            u_max,
        };
        let sens = sensor(&landmarks, None);
        let a: f64 = rng.random_range(0.02..0.3);
        let b: f64 = rng.random_range(0.02..0.3);
        let c = rng.random_range(-0.5..0.5) * (a * b).sqrt();
        let s0 = DMatrix::from_row_slice(2, 2, &[a, c, c, b]);
        let goal = [d * ang.cos(), d * ang.sin()];
        let mut data = Data::new(dt, k, &[0.0, 0.0], &goal, s0, 2);
        data.settings.info_weight = rng.random_range(0.5..10.0);
        data.settings.effort_weight = vec![rng.random_range(0.5..3.0), rng.random_range(0.5..3.0)];
        let u0 = straight(&data);
        let p = data.problem(&model, &sens, &u0);
        let (_, cn, rn) = run(&p, &u0, SolverMethod::Newton);
        let (_, cp, rp) = run(&p, &u0, SolverMethod::Panoc);
        eprintln!(
            "case {case}: K {k}, newton {cn:.12} ({} it), panoc {cp:.12} ({} it)",
            rn.inner_iterations, rp.inner_iterations
        );
        assert_eq!(rn.method, SolverMethod::Newton, "case {case} fell back");
        // Same optimum to the vectors' 1e-6; Newton never worse (PANOC can stop at its
        // iteration limit a few 1e-8 above the optimum when the saturation is active).
        assert!(
            (cn - cp).abs() <= 1e-6 * cp.abs(),
            "case {case}: {cn} vs {cp}"
        );
        assert!(cn <= cp * (1.0 + 1e-9), "case {case}: {cn} vs {cp}");
        assert!(rn.terminal_residual < 1e-9 && rn.max_saturation_violation <= 1e-12);
        assert!(rn.inner_iterations < 40, "{}", rn.inner_iterations);
    }
}

/// The static3 vector (three ellipses with the barrier), loaded minimally.
fn static3() -> (Holonomic2d, RangeBearing, serde_json::Value) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/vectors/static3.instance.json"
    );
    let text = std::fs::read_to_string(path).expect("static3 vector");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let model = Holonomic2d {
        process_noise: [0.0; 2],
        u_max: v["u_max"].as_f64().expect("u_max"),
    };
    let lms: Vec<[f64; 2]> = v["landmarks"]
        .as_array()
        .expect("landmarks")
        .iter()
        .map(|l| [l[0].as_f64().expect("x"), l[1].as_f64().expect("y")])
        .collect();
    (model, sensor(&lms, None), v)
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().expect("number")
}

#[test]
fn newton_and_panoc_agree_on_static3() {
    let (model, sens, v) = static3();
    let k = v["K"].as_u64().expect("K") as usize;
    let s = &v["S0"];
    let s0 = DMatrix::from_row_slice(2, 2, &[f(&s[0][0]), f(&s[0][1]), f(&s[1][0]), f(&s[1][1])]);
    let b = &v["barrier"];
    let barrier = BarrierSettings {
        weight: f(&b["M"]),
        q: f(&b["q"]),
        axis_points: b["m"].as_u64().expect("m") as usize,
        line_samples: b["n_s"].as_u64().expect("n_s") as usize,
        eps: f(&b["eps"]),
        axis_weight: f(&b["axis_weight"]),
        reach: None,
    };
    let es = v["ellipses"]
        .as_array()
        .expect("ellipses")
        .iter()
        .map(|e| {
            let p = &e["P"];
            BarrierEllipse::new(
                Ellipse::new(
                    Vector2::new(f(&e["c"][0]), f(&e["c"][1])),
                    Matrix2::new(f(&p[0][0]), f(&p[0][1]), f(&p[1][0]), f(&p[1][1])),
                ),
                barrier.axis_points,
            )
        })
        .collect();
    let mut data = Data::new(
        f(&v["dt"]),
        k,
        &[f(&v["x0_hat"][0]), f(&v["x0_hat"][1])],
        &[f(&v["goal"][0]), f(&v["goal"][1])],
        s0,
        2,
    );
    data.settings.info_weight = f(&v["lambda_info"]);
    data.settings.effort_weight = vec![f(&v["V"][0]), f(&v["V"][1])];
    data.settings.barrier = barrier;
    data.frames = vec![vec![es]];
    let u0: Vec<f64> = v["u_init"]
        .as_array()
        .expect("u_init")
        .iter()
        .flat_map(|r| [f(&r[0]), f(&r[1])])
        .collect();
    let p = data.problem(&model, &sens, &u0);
    let (un, cn, rn) = run(&p, &u0, SolverMethod::Newton);
    let (up, cp, _) = run(&p, &u0, SolverMethod::Panoc);
    assert_eq!(rn.method, SolverMethod::Newton);
    assert!((cn - cp).abs() <= 1e-8 * cp, "{cn} vs {cp}");
    let du = un
        .iter()
        .zip(&up)
        .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(du < 1e-4, "controls differ by {du}");
    assert!(rn.inner_iterations <= 25, "{}", rn.inner_iterations);
}

#[test]
fn newton_converges_on_the_mecanum_base_with_a_goal_heading() {
    let model = Mecanum {
        geometry: MecanumGeometry::YOUBOT,
        process_noise: [0.01; 3],
        omega_max: 12.0,
    };
    let sens = sensor(&[[1.0, 0.5]], Some(2));
    let k = 50;
    let dt = 0.2;
    let s0 = DMatrix::identity(3, 3) * 0.01;
    let balls = vec![
        BodyBall {
            offset: 0.15,
            radius: 0.2,
        },
        BodyBall {
            offset: -0.15,
            radius: 0.2,
        },
    ];
    let mut data = Data::new(dt, k, &[0.0, 0.0, 0.0], &[2.0, 1.0, 0.3], s0, 4);
    data.settings.effort_weight = vec![0.01; 4];
    data.balls = balls;
    let u0 = slap::planner::controls_along_path(
        &model,
        &data.x0,
        &data.goal,
        &[[0.0, 0.0], [2.0, 1.0]],
        k,
        dt,
    );
    let p = data.problem(&model, &sens, &u0);
    let (_, cp, _) = run(&p, &u0, SolverMethod::Panoc);
    let (_, cn, rn) = run(&p, &u0, SolverMethod::Newton);
    eprintln!(
        "mecanum: newton {cn} ({} it), panoc {cp}",
        rn.inner_iterations
    );
    assert_eq!(rn.method, SolverMethod::Newton, "fell back to PANOC");
    assert!(rn.terminal_residual < 1e-9, "{}", rn.terminal_residual);
    assert!(rn.max_saturation_violation <= 1e-12);
    // A local method on a non-convex problem: no worse than PANOC from the same start.
    assert!(cn <= cp * (1.0 + 1e-6), "{cn} vs {cp}");
}

/// Work per Newton iteration is one stage-derivative pass and one Riccati sweep, both O(K);
/// so the whole solve is O(K) if iterations and evaluations stay bounded as K grows.
#[test]
fn iterations_and_evaluations_stay_bounded_as_the_horizon_grows() {
    let model = Holonomic2d {
        process_noise: [0.0; 2],
        u_max: 1.0,
    };
    let sens = sensor(&[[2.6, 0.2], [1.8, -0.8]], None);
    let s0 = DMatrix::from_row_slice(2, 2, &[0.131, -0.074, -0.074, 0.0806]);
    let mut counts = Vec::new();
    for k in [30, 60, 120, 240, 480] {
        let mut data = Data::new(4.0 / k as f64, k, &[0.0, 0.0], &[2.0, 2.0], s0.clone(), 2);
        data.settings.effort_weight = vec![2.0, 2.0];
        let u0 = straight(&data);
        let p = data.problem(&model, &sens, &u0);
        let (_, _, r) = run(&p, &u0, SolverMethod::Newton);
        assert_eq!(r.method, SolverMethod::Newton);
        counts.push((k, r.inner_iterations, r.evaluations));
    }
    eprintln!("{counts:?}");
    for &(k, it, ev) in &counts {
        assert!(it <= 20, "K {k}: {it} iterations");
        assert!(
            ev <= 2 * it + 4,
            "K {k}: {ev} evaluations for {it} iterations"
        );
    }
}

/// The first plan of `dynamic.toml` (four obstacles close to the straight line): without the
/// terminal penalty in the inertia test the full-space Hessian is indefinite at the
/// constrained minimum, the Levenberg–Marquardt shift takes over and Newton needed 40
/// iterations (measured); with it, 6. The bound leaves room for rounding differences.
#[test]
fn newton_converges_quickly_where_only_the_reduced_hessian_is_positive_definite() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let sc = slap::scenario::load(&dir.join("dynamic.toml")).expect("dynamic.toml");
    let input = slap::controller::FirstPlanInput::new(&sc, sc.seed).expect("prior");
    let mut planner = slap::planner::Planner::new(sc.planner.clone());
    let plan = planner.plan(&input.request(&sc)).expect("plan");
    let best = plan.best();
    assert_eq!(best.solve.method, SolverMethod::Newton);
    assert_eq!(best.solve.status, PlanStatus::Converged);
    assert!(
        best.solve.inner_iterations <= 12,
        "{} Newton iterations",
        best.solve.inner_iterations
    );
}

/// A Newton solve cut short by its iteration limit keeps its iterate when the terminal
/// constraint is met (no PANOC restart, deterministic), and reports why it stopped.
#[test]
fn newton_iterate_at_the_iteration_limit_is_kept_when_it_meets_the_goal() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let sc = slap::scenario::load(&dir.join("comparison.toml")).expect("comparison.toml");
    let input = slap::controller::FirstPlanInput::new(&sc, sc.seed).expect("prior");
    let mut settings = sc.planner.clone();
    let mut full = slap::planner::Planner::new(settings.clone());
    let converged = full.plan(&input.request(&sc)).expect("plan");
    settings.solver.max_newton_iterations = 4;
    let mut short = slap::planner::Planner::new(settings);
    let plan = short.plan(&input.request(&sc)).expect("plan");
    for (c, reference) in plan.candidates.iter().zip(&converged.candidates) {
        assert_eq!(c.solve.method, SolverMethod::Newton, "{}", c.label);
        assert_eq!(c.solve.status, PlanStatus::IterationLimit, "{}", c.label);
        assert_eq!(c.solve.inner_iterations, 4);
        assert!(c.solve.terminal_residual <= 1e-9, "{}", c.label);
        // Four iterations are not the optimum: the cost is above the converged one.
        assert!(c.cost.total >= reference.cost.total - 1e-9, "{}", c.label);
    }
}

/// The youBot's heading curvature `λᵀ∂²f` (exact Newton, `exact_hessian`, the default) on the
/// first plans of the two youBot scenarios: the Hessian with it is indefinite away from the
/// minimum (the inertia correction handles that), both variants converge to the same local
/// minimum, and the exact one needs no more iterations than Gauss–Newton in total.
#[test]
fn exact_newton_on_the_mecanum_base_matches_gauss_newton_in_fewer_iterations() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let (mut exact_total, mut gn_total) = (0, 0);
    for name in ["youbot.toml", "youbot_convex.toml"] {
        let sc = slap::scenario::load(&dir.join(name)).expect(name);
        let input = slap::controller::FirstPlanInput::new(&sc, sc.seed).expect("prior");
        let mut plans = Vec::new();
        for exact in [true, false] {
            let mut settings = sc.planner.clone();
            settings.solver.exact_hessian = exact;
            settings.time_budget_ms = None;
            let mut planner = slap::planner::Planner::new(settings);
            plans.push(planner.plan(&input.request(&sc)).expect("plan"));
        }
        for (e, g) in plans[0].candidates.iter().zip(&plans[1].candidates) {
            eprintln!(
                "{name} {}: exact {} it ({:?}, cost {}), gauss-newton {} it ({:?}, cost {})",
                e.label,
                e.solve.inner_iterations,
                e.solve.status,
                e.cost.total,
                g.solve.inner_iterations,
                g.solve.status,
                g.cost.total
            );
            assert_eq!(e.solve.method, SolverMethod::Newton, "{name} {}", e.label);
            if e.solve.status == PlanStatus::Converged && g.solve.status == PlanStatus::Converged {
                let rel = (e.cost.total - g.cost.total).abs() / g.cost.total.abs().max(1.0);
                assert!(
                    rel < 1e-6,
                    "{name} {}: {} vs {}",
                    e.label,
                    e.cost.total,
                    g.cost.total
                );
            }
            exact_total += e.solve.inner_iterations;
            gn_total += g.solve.inner_iterations;
        }
    }
    eprintln!("iterations: exact {exact_total}, gauss-newton {gn_total}");
    assert!(
        exact_total <= gn_total,
        "exact {exact_total} vs gauss-newton {gn_total}"
    );
}

/// The first plan of the shipped scenario `file` from the prior sampled with `seed` (the
/// scenario's own without one), without a time budget (deterministic), on the paper's cost
/// (the belief clearance off), as the measurements below have it.
fn first_plan(file: &str, seed: Option<u64>) -> slap::planner::Plan {
    first_plan_on(file, seed, false)
}

/// As [`first_plan`], with the belief clearance as the scenario has it when `clearance`.
fn first_plan_on(file: &str, seed: Option<u64>, clearance: bool) -> slap::planner::Plan {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut sc = slap::scenario::load(&dir.join(file)).expect(file);
    sc.planner.time_budget_ms = None;
    if !clearance {
        sc.planner.clearance.sigmas = 0.0;
    }
    let input = slap::controller::FirstPlanInput::new(&sc, seed.unwrap_or(sc.seed)).expect("prior");
    slap::planner::Planner::new(sc.planner.clone())
        .plan(&input.request(&sc))
        .expect("plan")
}

/// The youBot scenario's first plan, without a time budget (deterministic).
fn youbot_first_plan() -> slap::planner::Plan {
    first_plan("youbot.toml", None)
}

/// `plan`'s first candidate, checked to be class 0 and converged within `max_iterations`.
fn converged_class_0(
    plan: &slap::planner::Plan,
    max_iterations: usize,
) -> &slap::planner::Candidate {
    let c = &plan.candidates[0];
    assert_eq!(c.label.to_string(), "class_0");
    let iterations = c.solve.inner_iterations;
    assert_eq!(c.solve.status, PlanStatus::Converged, "{iterations}");
    assert!(iterations <= max_iterations, "{iterations} iterations");
    c
}

/// The step-length-driven damping (`docs/solver.md`): the youBot's first plan, class 0, took
/// Newton steps the line search cut to 1/16…1/128 and stopped at the 100-iteration limit;
/// with the damping it converges (80 iterations measured; 32 since the second-order
/// correction, tested below), to a cost no higher.
#[test]
fn youbot_class_0_first_plan_converges_with_step_length_damping() {
    let plan = youbot_first_plan();
    let c = converged_class_0(&plan, 90);
    // The iterate the limit used to return cost 794.75.
    assert!(c.cost.total < 794.7, "{}", c.cost.total);
}

/// The second-order correction (`docs/solver.md`, "Second-order correction"): on the youBot's
/// first plan, class 0, the full Newton step raises the terminal residual (the heading turns
/// the goal residual) and the merit rejects it; without the correction the solve took 80
/// iterations and 265 cost evaluations, mostly steps cut to 1/4 at a constant shift (measured
/// at `02bf544`). With one correction per line search: 43 iterations, 134 evaluations; with up
/// to four (IPOPT's `max_soc`): 32 and 93, the same cost. A correction is repeated only after
/// one that halved the residual (`κ_soc = 0.5`): 33 iterations and 84 evaluations, against 99
/// with IPOPT's 0.99 (which repeats corrections that gain 1–2 %).
#[test]
fn youbot_class_0_first_plan_converges_faster_with_second_order_corrections() {
    let plan = youbot_first_plan();
    let c = converged_class_0(&plan, 40);
    let evaluations = c.solve.evaluations;
    assert!(evaluations <= 90, "{evaluations} evaluations");
    // The optimum of `02bf544` (794.651538) to 1e-8 relative.
    assert!(
        (c.cost.total - 794.651_537_7).abs() <= 1e-8 * 794.65,
        "{}",
        c.cost.total
    );
}

/// The guarded stall (`docs/solver.md`, "Stall"): on BARN world 0 as `slap import` writes it,
/// the first plan's class 2 is held by the homotopy guard at an ellipse's edge and crawled
/// along it for 19 iterations and 197 cost evaluations, each step gaining a fraction of the
/// last (2.0e-4, 4.4e-5, … 1.5e-13 relative), before the damping ran out (measured before the
/// rule). A guard-held step that gains less than 1e-5 now counts toward the stall: the solve
/// ends after about half the evaluations, at the cost the crawl reached (238.32).
#[test]
fn a_guard_held_crawl_on_a_barn_world_stops_as_stalled() {
    use slap::scenario::{import_scenario, write_scenario, ImportOptions, ImportSource};
    let dir = crate::common::temp_dir("guard-stall");
    let out = dir.join("world_0.toml");
    let opts = ImportOptions {
        source: ImportSource::Gazebo(crate::common::repo("tests/data/barn/world_0.world")),
        start: [-2.25, 3.0],
        goal: [-2.25, 13.0],
        landmarks: vec![[0.5, 3.0], [0.5, 13.0]],
        body_radius: 0.25,
        goal_radius: Some(1.0),
        unknown: slap::import::UnknownCells::Occupied,
        name: None,
    };
    let (spec, _) = import_scenario(&opts, &out).expect("import");
    write_scenario(&spec, &out, "world_0.world").expect("write");
    let mut sc = slap::scenario::load(&out).expect("load");
    // The paper's cost, as measured.
    sc.planner.clearance.sigmas = 0.0;
    let input = slap::controller::FirstPlanInput::new(&sc, sc.seed).expect("prior");
    let plan = slap::planner::Planner::new(sc.planner.clone())
        .plan(&input.request(&sc))
        .expect("plan");
    let c = plan
        .candidates
        .iter()
        .find(|c| c.label.to_string() == "class_2")
        .expect("three classes");
    assert_eq!(c.solve.status, PlanStatus::Stalled, "{:?}", c.solve);
    assert!(c.solve.evaluations <= 120, "{}", c.solve.evaluations);
    assert!(c.cost.total <= 238.33, "{}", c.cost.total);
    // The classes that converge are not cut short.
    assert_eq!(plan.candidates[0].solve.status, PlanStatus::Converged);
}

/// The inertia correction on the states (`docs/solver.md`, "Regularisation"): the first plan
/// of `comparison.toml` with seed 4, class 0, is a long curved valley. With the shift on the
/// controls only, the solve stopped at the 100-iteration limit at cost 228.1862, while
/// CasADi + IPOPT (multiple shooting, every primal variable shifted) converged in 45
/// iterations to 228.110194577 (`bench/ipopt/compare.py --candidate 0`, measured). With the
/// states shifted too: converged in 62 iterations at IPOPT's cost.
#[test]
fn comparison_seed_4_class_0_converges_to_the_ipopt_optimum_with_the_state_shift() {
    let plan = first_plan("comparison.toml", Some(4));
    let c = converged_class_0(&plan, 80);
    let ipopt = 228.110194577;
    assert!(
        (c.cost.total - ipopt).abs() <= 1e-8 * ipopt,
        "{} against IPOPT's {ipopt}",
        c.cost.total
    );
}

/// The default cost, with the belief clearance, against an independent model: CasADi +
/// IPOPT with the clearance written out in `bench/ipopt/compare.py` (its cost equals slap's to
/// 1e-15 relative at the initial guess and at slap's solution) converged on the first plan of
/// `comparison.toml` (seed 1) to 220.937423205 for class 0 (67 iterations) and 117.324341369
/// for class 1, the chosen one (15 iterations; `compare.py --candidate 0`, and without,
/// measured). Class 0's optimum pays the clearance (220.524368 on the paper's cost), class
/// 1's does not. slap converges to both.
#[test]
fn comparison_first_plan_with_the_belief_clearance_reaches_the_ipopt_optima() {
    let plan = first_plan_on("comparison.toml", None, true);
    assert_eq!(plan.chosen, 1);
    for (c, ipopt) in plan.candidates.iter().zip([220.937423205, 117.324341369]) {
        assert_eq!(c.solve.status, PlanStatus::Converged, "{}", c.label);
        assert!(
            (c.cost.total - ipopt).abs() <= 1e-8 * ipopt,
            "{}: {} against IPOPT's {ipopt}",
            c.label,
            c.cost.total
        );
    }
}

/// Barrier Hessians kept across small steps (`docs/solver.md`, "Barrier Hessians kept
/// across small steps"): on the first plans of the shipped scenarios with obstacles, every
/// candidate ends with the status of the solve that evaluates the Hessians afresh at every
/// iterate and, when both converge, at its cost to 1e-8 relative; the iterations in total
/// grow by at most 5 % (measured: 234 → 237). The gradient and the stopping test are exact
/// either way, so only the path to the optimum may differ.
#[test]
fn kept_barrier_hessians_reach_the_optima_of_fresh_ones() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let (mut kept_total, mut fresh_total) = (0, 0);
    for name in [
        "appear.toml",
        "comparison.toml",
        "comparison_no_info.toml",
        "dynamic.toml",
        "mirror_beacons.toml",
        "spiral.toml",
        "twin_corridor.toml",
        "youbot.toml",
    ] {
        let mut sc = slap::scenario::load(&dir.join(name)).expect(name);
        sc.planner.time_budget_ms = None;
        let input = slap::controller::FirstPlanInput::new(&sc, sc.seed).expect("prior");
        let mut plans = Vec::new();
        for step in [SolverSettings::default().stale_hessian_step, 0.0] {
            let mut settings = sc.planner.clone();
            settings.solver.stale_hessian_step = step;
            plans.push(
                slap::planner::Planner::new(settings)
                    .plan(&input.request(&sc))
                    .expect("plan"),
            );
        }
        assert!(SolverSettings::default().stale_hessian_step > 0.0);
        assert_eq!(
            plans[0].candidates.len(),
            plans[1].candidates.len(),
            "{name}"
        );
        for (k, f) in plans[0].candidates.iter().zip(&plans[1].candidates) {
            eprintln!(
                "{name} {}: kept {} it ({:?}, cost {}), fresh {} it ({:?}, cost {})",
                k.label,
                k.solve.inner_iterations,
                k.solve.status,
                k.cost.total,
                f.solve.inner_iterations,
                f.solve.status,
                f.cost.total
            );
            assert_eq!(k.solve.status, f.solve.status, "{name} {}", k.label);
            if k.solve.status == PlanStatus::Converged {
                let rel = (k.cost.total - f.cost.total).abs() / f.cost.total.abs();
                assert!(rel <= 1e-8, "{name} {}: {rel:e}", k.label);
            }
            kept_total += k.solve.inner_iterations;
            fresh_total += f.solve.inner_iterations;
        }
    }
    eprintln!("iterations: kept {kept_total}, fresh {fresh_total}");
    assert!(
        kept_total as f64 <= 1.05 * fresh_total as f64,
        "kept {kept_total} vs fresh {fresh_total}"
    );
}

/// Newton iterations of the chosen candidates over every plan of `file`'s closed-loop runs
/// for `seeds`, sorted, with the trust-region step on or off.
fn closed_loop_iterations(
    file: &str,
    seeds: std::ops::RangeInclusive<u64>,
    trust: bool,
) -> Vec<usize> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut sc = slap::scenario::load(&dir.join(file)).expect(file);
    sc.planner.time_budget_ms = None;
    sc.planner.solver.trust_region = trust;
    // The paper's cost, as measured (with the belief clearance the replans of `dynamic`
    // reach the iteration limit at the 95th percentile either way: docs/barrier.md).
    sc.planner.clearance.sigmas = 0.0;
    let mut its: Vec<usize> = seeds
        .flat_map(|seed| {
            let run = slap::sim::run(&sc, seed).expect("run");
            run.steps
                .into_iter()
                .filter_map(|s| s.plan.map(|p| p.iterations))
                .collect::<Vec<_>>()
        })
        .collect();
    its.sort_unstable();
    its
}

/// Where a moving obstacle has crossed the shifted warm start, the replan starts inside an
/// ellipse (the homotopy guard off) and the soft barrier's Hessian there is indefinite by
/// 10³–10⁶: the inertia shift alone turns Newton into short gradient steps at every
/// iteration. The trust-region shift ([`SolverSettings::trust_region`]) lets the step
/// lengthen along the negative curvature: on `dynamic.toml` and `faults_tracking.toml`,
/// seeds 1–12, fewer iterations in all and at the 95th percentile (measured: 20 seeds,
/// −8 % and −11 % in all, p95 51 → 38 and 56 → 37; `docs/solver.md`).
#[test]
fn the_trust_region_step_shortens_the_replans_that_start_inside_an_ellipse() {
    assert!(SolverSettings::default().trust_region);
    for file in ["dynamic.toml", "faults_tracking.toml"] {
        let with = closed_loop_iterations(file, 1..=12, true);
        let without = closed_loop_iterations(file, 1..=12, false);
        let p95 = |v: &[usize]| v[(v.len() * 95).div_ceil(100) - 1];
        let (sw, so) = (with.iter().sum::<usize>(), without.iter().sum::<usize>());
        eprintln!(
            "{file}: with {sw} (p95 {}), without {so} (p95 {})",
            p95(&with),
            p95(&without)
        );
        assert!((sw as f64) < 0.97 * so as f64, "{file}: {sw} vs {so}");
        assert!(p95(&with) < p95(&without), "{file}");
    }
}
