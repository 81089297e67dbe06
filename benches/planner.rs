//! Planner timings on the shared vectors (`tests/data/vectors`, SPEC §3): one cost+gradient
//! evaluation, one full solve (Newton, the default), a before/after table against PANOC, and
//! a K-scaling sweep of the convex instance (K = 30…480 at the same path length and duration,
//! `dt = 4 s / K`), printed as medians with iteration counts.
//!
//! Run: `cargo bench --bench planner`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{DMatrix, Matrix2, Vector2};
use serde_json::Value;
use slap::geometry::Ellipse;
use slap::model::{Holonomic2d, InfoAggregation, Landmark, NoiseGrowth, RangeBearing};
use slap::planner::{
    evaluate, solver_for, BarrierEllipse, BarrierSettings, BodyBall, PlanRequest, PlannerSettings,
    Problem, SolveReport, SolverMethod, SolverSettings, Start, Workspace,
};
use std::hint::black_box;
use std::time::Instant;

/// One shared vector instance, owned.
struct Vector {
    model: Holonomic2d,
    sensor: RangeBearing,
    inst: Value,
}

/// What a problem of one horizon borrows.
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

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}
fn pair(v: &Value) -> [f64; 2] {
    [num(&v[0]), num(&v[1])]
}

impl Vector {
    fn load(name: &str) -> Self {
        let path = format!(
            "{}/../tests/data/vectors/{name}.instance.json",
            env!("CARGO_MANIFEST_DIR")
        );
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let inst: Value = serde_json::from_str(&text).expect("valid JSON");
        let noise = NoiseGrowth {
            sigma0: 0.01,
            kappa: 0.0,
        };
        let landmarks = inst["landmarks"]
            .as_array()
            .expect("landmarks")
            .iter()
            .map(|l| Landmark { position: pair(l) })
            .collect();
        Self {
            model: Holonomic2d {
                process_noise: [0.0; 2],
                u_max: num(&inst["u_max"]),
            },
            sensor: RangeBearing {
                landmarks,
                range: noise,
                bearing: noise,
                max_range: None,
                heading_index: None,
                aggregation: InfoAggregation::Sum,
            },
            inst,
        }
    }

    /// The instance's data with horizon `k` and step `dt` (the file's when `None`).
    fn data(&self, k_dt: Option<(usize, f64)>) -> Data {
        let i = &self.inst;
        let (k, dt) = k_dt.unwrap_or((i["K"].as_u64().expect("K") as usize, num(&i["dt"])));
        let s = &i["S0"];
        let s0 = DMatrix::from_row_slice(
            2,
            2,
            &[num(&s[0][0]), num(&s[0][1]), num(&s[1][0]), num(&s[1][1])],
        );
        let b = &i["barrier"];
        let barrier = BarrierSettings {
            weight: num(&b["M"]),
            q: num(&b["q"]),
            axis_points: b["m"].as_u64().expect("m") as usize,
            line_samples: b["n_s"].as_u64().expect("n_s") as usize,
            eps: num(&b["eps"]),
            axis_weight: num(&b["axis_weight"]),
            reach: None,
        };
        let ellipses: Vec<BarrierEllipse> = i["ellipses"]
            .as_array()
            .expect("ellipses")
            .iter()
            .map(|e| {
                let c = pair(&e["c"]);
                let p = &e["P"];
                let pm = Matrix2::new(num(&p[0][0]), num(&p[0][1]), num(&p[1][0]), num(&p[1][1]));
                BarrierEllipse::new(
                    Ellipse::new(Vector2::new(c[0], c[1]), pm),
                    barrier.axis_points,
                )
            })
            .collect();
        let mut settings = PlannerSettings::new(2);
        settings.info_weight = num(&i["lambda_info"]);
        settings.effort_weight = pair(&i["V"]).to_vec();
        settings.barrier = barrier;
        Data {
            dt,
            k,
            x0: pair(&i["x0_hat"]).to_vec(),
            goal: pair(&i["goal"]).to_vec(),
            s0,
            balls: vec![BodyBall {
                offset: 0.0,
                radius: 0.0,
            }],
            frames: if ellipses.is_empty() {
                vec![]
            } else {
                vec![vec![ellipses]]
            },
            settings,
        }
    }

    /// The problem of `data` (`S_t = S_0` for the point robot).
    fn problem<'a>(&'a self, data: &'a Data, nominal: &[f64]) -> Problem<'a> {
        PlanRequest {
            model: &self.model,
            sensor: &self.sensor,
            dt: data.dt,
            horizon: data.k,
            x_hat: &data.x0,
            s0: &data.s0,
            goal: &data.goal,
            balls: &data.balls,
            obstacles: &data.frames,
            paths: &[],
        }
        .problem(&data.settings, None, nominal)
        .expect("valid problem")
    }

    fn u_init(&self) -> Vec<f64> {
        self.inst["u_init"]
            .as_array()
            .expect("u_init")
            .iter()
            .flat_map(pair)
            .collect()
    }
}

/// Constant-speed straight line to the goal.
fn straight(d: &Data) -> Vec<f64> {
    let t = d.k as f64 * d.dt;
    let v = [(d.goal[0] - d.x0[0]) / t, (d.goal[1] - d.x0[1]) / t];
    (0..d.k).flat_map(|_| v).collect()
}

fn run(p: &Problem, u0: &[f64], settings: &SolverSettings) -> (SolveReport, f64) {
    let mut solver = solver_for(settings);
    let mut start = Start::cold(u0.to_vec(), 2);
    let t = Instant::now();
    let rep = solver.solve(p, &mut start, None).expect("solve");
    (rep, t.elapsed().as_secs_f64() * 1e3)
}

fn median_ms(
    p: &Problem,
    u0: &[f64],
    settings: &SolverSettings,
    reps: usize,
) -> (SolveReport, f64) {
    let mut times = Vec::with_capacity(reps);
    let mut last = None;
    for _ in 0..reps {
        let (r, ms) = run(p, u0, settings);
        times.push(ms);
        last = Some(r);
    }
    times.sort_by(f64::total_cmp);
    (last.expect("reps ≥ 1"), times[reps / 2])
}

fn bench_planner(c: &mut Criterion) {
    let newton = SolverSettings::default();
    let panoc = SolverSettings {
        method: SolverMethod::Panoc,
        ..SolverSettings::default()
    };
    println!("vector   method  median_ms  outer  inner  evaluations");
    for name in ["convex", "static3"] {
        let v = Vector::load(name);
        let data = v.data(None);
        let u0 = v.u_init();
        let p = v.problem(&data, &u0);
        for (label, s, reps) in [("newton", &newton, 51), ("panoc", &panoc, 3)] {
            let (r, ms) = median_ms(&p, &u0, s, reps);
            println!(
                "{name:8} {label:7} {ms:9.3}  {:5}  {:5}  {:11}",
                r.outer_iterations, r.inner_iterations, r.evaluations
            );
        }
        let mut ws = Workspace::new(2, 2, p.horizon);
        let mut grad = vec![0.0; p.n_decision()];
        c.bench_function(&format!("planner/{name}/cost_gradient"), |b| {
            b.iter(|| evaluate(&p, black_box(&u0), &mut ws, Some(&mut grad)).total)
        });
        let mut solver = solver_for(&newton);
        let mut start = Start::cold(u0.clone(), 2);
        c.bench_function(&format!("planner/{name}/solve_newton"), |b| {
            b.iter(|| {
                start.controls.copy_from_slice(&u0);
                solver.solve(&p, &mut start, None).map(|r| r.status)
            })
        });
    }
    // K-scaling: the convex instance over the same 4 s, straight-line start.
    let v = Vector::load("convex");
    println!("K-scaling (convex, 4 s horizon, straight start)");
    println!("    K  median_ms  us_per_iter  iterations  evaluations");
    for k in [30, 60, 120, 240, 480] {
        let data = v.data(Some((k, 4.0 / k as f64)));
        let u0 = straight(&data);
        let p = v.problem(&data, &u0);
        let (r, ms) = median_ms(&p, &u0, &newton, 51);
        println!(
            "{k:5}  {ms:9.4}  {:11.2}  {:10}  {:11}",
            1e3 * ms / r.inner_iterations.max(1) as f64,
            r.inner_iterations,
            r.evaluations
        );
    }
}

/// One plan of a shipped scenario from its initial belief (all homotopy candidates, cold).
fn bench_scenarios(c: &mut Criterion) {
    use slap::planner::{candidate_paths, Planner};
    for name in ["convex", "comparison", "youbot"] {
        let path = format!("{}/../scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let sc = slap::scenario::load(std::path::Path::new(&path)).expect("shipped scenario");
        let input = slap::controller::FirstPlanInput::new(&sc, sc.seed).expect("prior");
        let req = input.request(&sc);
        let (x_hat, goal) = (&input.x_hat, [sc.goal.state[0], sc.goal.state[1]]);
        let plan = Planner::new(sc.planner.clone()).plan(&req).expect("plan");
        let iters: Vec<usize> = plan
            .candidates
            .iter()
            .map(|c| c.solve.inner_iterations)
            .collect();
        println!(
            "{name}: {} candidates, iterations per candidate {iters:?}, status {:?}",
            plan.candidates.len(),
            plan.status
        );
        c.bench_function(&format!("plan/{name}/all_candidates"), |b| {
            b.iter(|| {
                Planner::new(sc.planner.clone())
                    .plan(black_box(&req))
                    .map(|p| p.chosen)
            })
        });
        c.bench_function(&format!("explore/{name}/homotopy"), |b| {
            b.iter(|| {
                candidate_paths(
                    [x_hat[0], x_hat[1]],
                    goal,
                    &sc.homotopy_ellipses,
                    sc.planner.homotopy_classes,
                )
                .0
                .len()
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench_planner, bench_scenarios
}
criterion_main!(benches);
