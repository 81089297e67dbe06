//! The shared test vectors (`tests/data/vectors`): the cost of a given control sequence must
//! match to 1e-9 relative, and the planner started from `u_init` must reach the independent
//! solver's optimum to 1e-6 relative (or lower) with terminal residual and saturation
//! violation below 1e-8.

use nalgebra::{DMatrix, Matrix2, Vector2};
use serde_json::Value;
use slap::geometry::Ellipse;
use slap::model::{Holonomic2d, InfoAggregation, Landmark, NoiseGrowth, RangeBearing};
use slap::planner::{
    evaluate, solver_for, BarrierEllipse, BarrierSettings, BodyBall, PlanRequest, PlannerSettings,
    Problem, SolverSettings, Start, Workspace,
};

fn load(name: &str) -> Value {
    let path = format!("{}/tests/data/vectors/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).expect("valid JSON")
}

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}
fn v2(v: &Value) -> [f64; 2] {
    [f(&v[0]), f(&v[1])]
}

struct Instance {
    model: Holonomic2d,
    sensor: RangeBearing,
    inst: Value,
    expected: Value,
    data: Data,
}

/// What the problem borrows besides the model and the sensor.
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

impl Instance {
    fn new(name: &str) -> Self {
        let inst = load(&format!("{name}.instance.json"));
        let expected = load(&format!("{name}.expected.json"));
        let model = Holonomic2d {
            process_noise: [0.0, 0.0],
            u_max: f(&inst["u_max"]),
        };
        let landmarks = inst["landmarks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| Landmark { position: v2(l) })
            .collect();
        let noise = NoiseGrowth {
            sigma0: 0.01,
            kappa: 0.0,
        };
        let sensor = RangeBearing {
            landmarks,
            range: noise,
            bearing: noise,
            max_range: None,
            heading_index: None,
            aggregation: InfoAggregation::Sum,
        };
        let data = Self::data(&inst);
        Self {
            model,
            sensor,
            inst,
            expected,
            data,
        }
    }

    fn data(i: &Value) -> Data {
        let k = i["K"].as_u64().unwrap() as usize;
        let s0 = &i["S0"];
        let s0 = DMatrix::from_row_slice(
            2,
            2,
            &[f(&s0[0][0]), f(&s0[0][1]), f(&s0[1][0]), f(&s0[1][1])],
        );
        let b = &i["barrier"];
        let barrier = BarrierSettings {
            weight: f(&b["M"]),
            q: f(&b["q"]),
            axis_points: b["m"].as_u64().unwrap() as usize,
            line_samples: b["n_s"].as_u64().unwrap() as usize,
            eps: f(&b["eps"]),
            axis_weight: f(&b["axis_weight"]),
            reach: None,
        };
        let ellipses: Vec<BarrierEllipse> = i["ellipses"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| {
                let c = v2(&e["c"]);
                let p = &e["P"];
                let pm = Matrix2::new(f(&p[0][0]), f(&p[0][1]), f(&p[1][0]), f(&p[1][1]));
                BarrierEllipse::new(
                    Ellipse::new(Vector2::new(c[0], c[1]), pm),
                    barrier.axis_points,
                )
            })
            .collect();
        let mut settings = PlannerSettings::new(2);
        settings.info_weight = f(&i["lambda_info"]);
        settings.effort_weight = v2(&i["V"]).to_vec();
        settings.barrier = barrier;
        Data {
            dt: f(&i["dt"]),
            k,
            x0: v2(&i["x0_hat"]).to_vec(),
            goal: v2(&i["goal"]).to_vec(),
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

    /// The problem (validated; `S_t = S_0` for the point robot whatever the nominal).
    fn problem(&self) -> Problem<'_> {
        let d = &self.data;
        PlanRequest {
            model: &self.model,
            sensor: &self.sensor,
            dt: d.dt,
            horizon: d.k,
            x_hat: &d.x0,
            s0: &d.s0,
            goal: &d.goal,
            balls: &d.balls,
            obstacles: &d.frames,
            paths: &[],
        }
        .problem(&d.settings, None, &self.u_init())
        .expect("valid problem")
    }

    fn u_init(&self) -> Vec<f64> {
        self.inst["u_init"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(v2)
            .collect()
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn check_initial_guess(name: &str) {
    let ins = Instance::new(name);
    let p = ins.problem();
    let mut ws = Workspace::new(2, 2, p.horizon);
    let c = evaluate(&p, &ins.u_init(), &mut ws, None);
    let e = &ins.expected["initial_guess"];
    for (got, key) in [
        (c.total, "cost"),
        (c.info, "info"),
        (c.effort, "effort"),
        (c.obstacle, "obstacle"),
    ] {
        let want = f(&e[key]);
        let err = if want == 0.0 {
            got.abs()
        } else {
            rel(got, want)
        };
        assert!(
            err < 1e-9,
            "{name} {key}: got {got}, expected {want} (rel {err:e})"
        );
    }
}

fn check_optimum(name: &str) {
    let ins = Instance::new(name);
    let p = ins.problem();
    let mut ws = Workspace::new(2, 2, p.horizon);
    let mut start = Start::cold(ins.u_init(), 2);
    let rep = solver_for(&SolverSettings::default())
        .solve(&p, &mut start, None)
        .unwrap();
    let c = evaluate(&p, &start.controls, &mut ws, None);
    let want = f(&ins.expected["optimum"]["cost"]);
    eprintln!(
        "{name}: cost {} vs {} (rel {:e}), residual {:e}, sat {:e}, status {:?}, outer {}, inner {}, {:.3} ms",
        c.total,
        want,
        (c.total - want) / want,
        rep.terminal_residual,
        rep.max_saturation_violation,
        rep.status,
        rep.outer_iterations,
        rep.inner_iterations,
        rep.solve_time_ms
    );
    assert!(
        c.total <= want * (1.0 + 1e-6),
        "{name}: cost {} above optimum {want}",
        c.total
    );
    assert!(
        rep.terminal_residual < 1e-8,
        "{name}: terminal residual {}",
        rep.terminal_residual
    );
    assert!(
        rep.max_saturation_violation < 1e-8,
        "{name}: saturation violation {}",
        rep.max_saturation_violation
    );
}

#[test]
fn convex_initial_guess_cost_matches() {
    check_initial_guess("convex");
}

#[test]
fn static3_initial_guess_cost_matches() {
    check_initial_guess("static3");
}

#[test]
fn convex_planner_reaches_the_global_optimum() {
    check_optimum("convex");
}

#[test]
fn static3_planner_reaches_the_reference_local_optimum() {
    check_optimum("static3");
}
