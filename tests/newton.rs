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
use slap::planner::barrier::{phi, segment_cost};
use slap::planner::problem::{phi_hessian, segment_hessian};
use slap::planner::{
    evaluate, solve, BarrierEllipse, BarrierSettings, BodyBall, Problem, SolveReport, SolverCache,
    SolverMethod, SolverSettings, Workspace,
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

fn run(p: &Problem, u0: &[f64], method: SolverMethod) -> (Vec<f64>, f64, SolveReport) {
    let settings = SolverSettings {
        method,
        ..SolverSettings::default()
    };
    let (nx, nu) = (p.nx(), p.nu());
    let mut ws = Workspace::new(nx, nu, p.horizon);
    let mut cache = SolverCache::new(p.n_decision(), p.goal.len(), &settings);
    let mut u = u0.to_vec();
    let rep = solve(
        p,
        &mut u,
        &vec![0.0; p.goal.len()],
        &settings,
        &mut cache,
        &mut ws,
    )
    .expect("solve");
    let cost = evaluate(p, &u, &mut ws, None).total;
    (u, cost, rep)
}

fn straight(p: &Problem) -> Vec<f64> {
    let t = p.horizon as f64 * p.dt;
    let v = [(p.goal[0] - p.x0[0]) / t, (p.goal[1] - p.x0[1]) / t];
    (0..p.horizon).flat_map(|_| v).collect()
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
        let p = Problem {
            model: &model,
            sensor: &sens,
            dt,
            horizon: k,
            x0: vec![0.0, 0.0],
            goal: vec![d * ang.cos(), d * ang.sin()],
            info_weight: rng.random_range(0.5..10.0),
            effort_weight: vec![rng.random_range(0.5..3.0), rng.random_range(0.5..3.0)],
            moments: vec![s0; k],
            balls: vec![point()],
            obstacles: vec![],
            barrier: BarrierSettings::default(),
        };
        p.validate().expect("valid");
        let u0 = straight(&p);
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
    let p = Problem {
        model: &model,
        sensor: &sens,
        dt: f(&v["dt"]),
        horizon: k,
        x0: vec![f(&v["x0_hat"][0]), f(&v["x0_hat"][1])],
        goal: vec![f(&v["goal"][0]), f(&v["goal"][1])],
        info_weight: f(&v["lambda_info"]),
        effort_weight: vec![f(&v["V"][0]), f(&v["V"][1])],
        moments: vec![s0; k],
        balls: vec![point()],
        obstacles: vec![vec![es]],
        barrier,
    };
    let u0: Vec<f64> = v["u_init"]
        .as_array()
        .expect("u_init")
        .iter()
        .flat_map(|r| [f(&r[0]), f(&r[1])])
        .collect();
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
    let p = Problem {
        model: &model,
        sensor: &sens,
        dt,
        horizon: k,
        x0: vec![0.0, 0.0, 0.0],
        goal: vec![2.0, 1.0, 0.3],
        info_weight: 1.0,
        effort_weight: vec![0.01; 4],
        moments: Problem::propagate_moments(&model, &[0.0; 3], &s0, &vec![0.0; 4 * k], dt),
        balls,
        obstacles: vec![],
        barrier: BarrierSettings::default(),
    };
    p.validate().expect("valid");
    let u0 = slap::planner::controls_along_path(
        &model,
        &p.x0,
        &p.goal,
        &[[0.0, 0.0], [2.0, 1.0]],
        k,
        dt,
    );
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
        let p = Problem {
            model: &model,
            sensor: &sens,
            dt: 4.0 / k as f64,
            horizon: k,
            x0: vec![0.0, 0.0],
            goal: vec![2.0, 2.0],
            info_weight: 1.0,
            effort_weight: vec![2.0, 2.0],
            moments: vec![s0.clone(); k],
            balls: vec![point()],
            obstacles: vec![],
            barrier: BarrierSettings::default(),
        };
        let (_, _, r) = run(&p, &straight(&p), SolverMethod::Newton);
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

fn ellipses() -> Vec<BarrierEllipse> {
    let e1 = Ellipse::new(Vector2::new(1.3, 2.6), Matrix2::new(2.3, 0.97, 0.97, 2.5));
    let e2 = Ellipse::new(Vector2::new(2.0, 2.0), Matrix2::new(2.1, 0.85, 0.85, 2.3));
    vec![BarrierEllipse::new(e1, 10), BarrierEllipse::new(e2, 10)]
}

#[test]
fn phi_hessian_matches_differences_of_the_gradient() {
    let es = ellipses();
    for q in [1.0, 1.5, 2.0, 3.0] {
        let s = BarrierSettings {
            q,
            ..Default::default()
        };
        for x in [
            Vector2::new(0.3, 0.2),
            Vector2::new(1.9, 1.2),
            Vector2::new(1.33, 2.61),
        ] {
            let (mut g, mut h) = (Vector2::zeros(), Matrix2::zeros());
            let val = phi_hessian(&x, &es, &s, &mut g, &mut h);
            let mut g0 = Vector2::zeros();
            assert!((val - phi(&x, &es, &s, Some(&mut g0))).abs() <= 1e-12 * val.abs());
            assert!((g - g0).norm() <= 1e-10 * g0.norm().max(1.0));
            for k in 0..2 {
                let step = 1e-6;
                let (mut gp, mut gm) = (Vector2::zeros(), Vector2::zeros());
                let mut xp = x;
                xp[k] += step;
                phi(&xp, &es, &s, Some(&mut gp));
                let mut xm = x;
                xm[k] -= step;
                phi(&xm, &es, &s, Some(&mut gm));
                let col = (gp - gm) / (2.0 * step);
                for r in 0..2 {
                    assert!(
                        (h[(r, k)] - col[r]).abs() <= 1e-5 * col[r].abs().max(1.0),
                        "q {q} x {x:?} ({r},{k}): {} vs {}",
                        h[(r, k)],
                        col[r]
                    );
                }
            }
        }
    }
}

#[test]
fn segment_hessian_matches_differences_of_the_gradient() {
    let es = ellipses();
    let s = BarrierSettings {
        q: 1.5,
        ..Default::default()
    };
    let xa = Vector2::new(0.9, 1.5);
    let xb = Vector2::new(1.1, 1.75);
    let (val, d) = segment_hessian(&xa, &xb, &es, &s);
    assert!((val - segment_cost(&xa, &xb, &es, &s, None)).abs() <= 1e-12 * val);
    let grad = |a: &Vector2<f64>, b: &Vector2<f64>| {
        let (mut ga, mut gb) = (Vector2::zeros(), Vector2::zeros());
        segment_cost(a, b, &es, &s, Some((&mut ga, &mut gb)));
        [ga[0], ga[1], gb[0], gb[1]]
    };
    let g0 = grad(&xa, &xb);
    let ours = [d.ga[0], d.ga[1], d.gb[0], d.gb[1]];
    for i in 0..4 {
        assert!((ours[i] - g0[i]).abs() <= 1e-10 * g0[i].abs().max(1.0));
    }
    let full = |r: usize, c: usize| -> f64 {
        let blk = match (r < 2, c < 2) {
            (true, true) => d.haa,
            (true, false) => d.hab,
            (false, true) => d.hab.transpose(),
            (false, false) => d.hbb,
        };
        blk[(r % 2, c % 2)]
    };
    for c in 0..4 {
        let step = 1e-6;
        let (mut ap, mut am, mut bp, mut bm) = (xa, xa, xb, xb);
        if c < 2 {
            ap[c] += step;
            am[c] -= step;
        } else {
            bp[c - 2] += step;
            bm[c - 2] -= step;
        }
        let (gp, gm) = (grad(&ap, &bp), grad(&am, &bm));
        for r in 0..4 {
            let num = (gp[r] - gm[r]) / (2.0 * step);
            assert!(
                (full(r, c) - num).abs() <= 1e-5 * num.abs().max(1.0),
                "({r},{c}): {} vs {num}",
                full(r, c)
            );
        }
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
    assert_eq!(best.solve.status, slap::planner::SolveStatus::Converged);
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
        assert_eq!(
            c.solve.status,
            slap::planner::SolveStatus::IterationLimit,
            "{}",
            c.label
        );
        assert_eq!(c.solve.inner_iterations, 4);
        assert!(c.solve.terminal_residual <= 1e-9, "{}", c.label);
        // Four iterations are not the optimum: the cost is above the converged one.
        assert!(c.cost.total >= reference.cost.total - 1e-9, "{}", c.label);
    }
}
