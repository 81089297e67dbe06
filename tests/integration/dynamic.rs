//! Dynamic environments: the obstacle tracker's accuracy against the least-squares bound,
//! orientation tracking with a turn rate, the predicted barrier frames, the exact gradient
//! with time-varying frames, and the goal-blocked outcome of the closed loop.

use nalgebra::{DMatrix, Matrix2, Vector2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use slap::geometry::{Ellipse, Polygon};
use slap::model::{Holonomic2d, InfoAggregation, Landmark, NoiseGrowth, RangeBearing};
use slap::planner::{
    evaluate, BarrierEllipse, BarrierSettings, BodyBall, PlanRequest, PlannerSettings, Workspace,
};
use slap::sim::StopReason;
use slap::world::{Motion, Obstacle, Tracker, TrackerModel, TrackerSettings};
use std::path::Path;

fn square(c: [f64; 2], h: f64) -> Polygon {
    Polygon::new(
        "sq",
        vec![
            [c[0] - h, c[1] - h],
            [c[0] + h, c[1] - h],
            [c[0] + h, c[1] + h],
            [c[0] - h, c[1] + h],
        ],
    )
    .unwrap()
}

/// Runs the tracker on `obstacle` for `n` steps of `dt` from t = 0; returns it.
fn track(obstacle: &Obstacle, settings: TrackerSettings, n: usize, dt: f64, seed: u64) -> Tracker {
    let obstacles = std::slice::from_ref(obstacle);
    let mut tracker = Tracker::new(settings, 1);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for k in 0..n {
        let t = k as f64 * dt;
        let z = tracker.measure(obstacles, t, &mut rng);
        tracker.update(t, &z);
    }
    tracker
}

/// With (almost) no process noise the CV Kalman filter on `n` measurements of a truly
/// constant-velocity centroid is the least-squares line fit, whose end-point variance is
/// `σ_p² = σ²(4n − 2)/(n(n + 1))` and slope variance `σ_v² = 12σ²/(Δt² n(n² − 1))`. For
/// n = 30, σ = 0.02 m, Δt = 0.1 s: σ_p = 0.356σ = 7.1 mm, σ_v = 4.2 mm/s. The filter's own
/// covariance must equal these (the prior on the velocity, 1 m/s, is negligible), every one of
/// 200 seeds must lie within 5σ (the 2-D norm exceeds 5σ with probability e^(−12.5)), and the
/// normalised squared errors must average 1 (±0.3, 4 standard errors of 400 χ²₁ samples).
#[test]
fn cv_tracker_converges_to_the_least_squares_bound() {
    let (n, dt, sigma) = (30usize, 0.1, 0.02);
    let nf = n as f64;
    let sp = sigma * ((4.0 * nf - 2.0) / (nf * (nf + 1.0))).sqrt();
    let sv = sigma / dt * (12.0 / (nf * (nf * nf - 1.0))).sqrt();
    let v = [0.1, -0.2];
    let obstacle = Obstacle {
        polygon: square([1.0, 1.0], 0.1),
        motion: Motion::ConstantVelocity {
            velocity: v,
            turn_rate: 0.0,
        },
        appears_at: 0.0,
    };
    let settings = TrackerSettings {
        position_noise: sigma,
        process_noise: 1e-9,
        model: TrackerModel::ConstantVelocity,
        ..TrackerSettings::default()
    };
    let (mut nees_p, mut nees_v, mut count) = (0.0, 0.0, 0.0);
    for seed in 0..200 {
        let tracker = track(&obstacle, settings, n, dt, seed);
        let tr = tracker.tracks[0].as_ref().unwrap();
        let t_end = (n - 1) as f64 * dt;
        let truth = [1.0 + v[0] * t_end, 1.0 + v[1] * t_end];
        let ep = [tr.state[0] - truth[0], tr.state[1] - truth[1]];
        let ev = [tr.state[2] - v[0], tr.state[3] - v[1]];
        if seed == 0 {
            let (pp, pv) = (tr.covariance[(0, 0)].sqrt(), tr.covariance[(2, 2)].sqrt());
            assert!((pp / sp - 1.0).abs() < 0.01, "σ_p filter {pp} vs LS {sp}");
            assert!((pv / sv - 1.0).abs() < 0.01, "σ_v filter {pv} vs LS {sv}");
        }
        assert!(
            ep[0].hypot(ep[1]) < 5.0 * sp,
            "seed {seed}: position error {ep:?}"
        );
        assert!(
            ev[0].hypot(ev[1]) < 5.0 * sv,
            "seed {seed}: velocity error {ev:?}"
        );
        nees_p += (ep[0] * ep[0] + ep[1] * ep[1]) / (sp * sp);
        nees_v += (ev[0] * ev[0] + ev[1] * ev[1]) / (sv * sv);
        count += 2.0;
    }
    let (mp, mv) = (nees_p / count, nees_v / count);
    assert!(
        (mp - 1.0).abs() < 0.3 && (mv - 1.0).abs() < 0.3,
        "NEES {mp}, {mv}"
    );
}

/// A turning obstacle (ω = 0.5 rad/s, truly constant, so a small angular process noise of
/// 0.05 rad/s²): after 30 steps the estimated turn rate is within 4 standard deviations of its
/// own covariance, and the orientation predicted 1 s ahead is within 4 standard deviations of
/// the prediction's (`[1 h] P [1 h]ᵀ`), which is below 0.05 rad — on every one of 20 seeds.
#[test]
fn predicted_orientation_follows_a_turn_rate() {
    let w = 0.5;
    let obstacle = Obstacle {
        polygon: square([1.0, 1.0], 0.1),
        motion: Motion::ConstantVelocity {
            velocity: [0.2, 0.0],
            turn_rate: w,
        },
        appears_at: 0.0,
    };
    let settings = TrackerSettings {
        angle_process_noise: 0.05,
        ..TrackerSettings::default()
    };
    for seed in 0..20 {
        let tracker = track(&obstacle, settings, 30, 0.1, seed);
        let tr = tracker.tracks[0].as_ref().unwrap();
        let p = tr.turn_covariance;
        let sw = p[(1, 1)].sqrt();
        assert!(
            (tr.turn[1] - w).abs() < 4.0 * sw,
            "seed {seed}: ω̂ = {}",
            tr.turn[1]
        );
        let h = 1.0;
        let sa = (p[(0, 0)] + 2.0 * h * p[(0, 1)] + h * h * p[(1, 1)]).sqrt();
        assert!(sa < 0.05, "σ of the predicted angle {sa}");
        let ahead = tr.time + h;
        let pred = tr.predict(ahead);
        assert!(
            (pred.angle - w * ahead).abs() < 4.0 * sa,
            "seed {seed}: α̂ {} vs {}",
            pred.angle,
            w * ahead
        );
    }
}

/// The barrier frames for horizon step t are the rest ellipse moved rigidly to the
/// prediction for `now + t·dt`; obstacles not yet seen are absent.
#[test]
fn barrier_frames_follow_the_predictions() {
    let moving = Obstacle {
        polygon: square([0.0, 0.0], 0.2),
        motion: Motion::ConstantVelocity {
            velocity: [0.3, 0.0],
            turn_rate: 0.4,
        },
        appears_at: 0.0,
    };
    let late = Obstacle {
        polygon: square([3.0, 0.0], 0.2),
        motion: Motion::Static,
        appears_at: 100.0,
    };
    let obstacles = vec![moving, late];
    let world = slap::world::World {
        obstacles: obstacles.clone(),
        inflate_k: 8,
        mvee_tolerance: 1e-7,
        cover: Default::default(),
    };
    let balls = [BodyBall {
        offset: 0.0,
        radius: 0.05,
    }];
    let sets = world.ellipses(&balls, 4).unwrap();
    assert_eq!(sets.owner, vec![0, 1], "one ellipse per square");
    let rest: Vec<Vec<BarrierEllipse>> = sets.barrier_frames.iter().map(|f| f[0].clone()).collect();
    let mut tracker = Tracker::new(TrackerSettings::default(), 2);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for k in 0..20 {
        let t = k as f64 * 0.1;
        let z = tracker.measure(&obstacles, t, &mut rng);
        tracker.update(t, &z);
    }
    let now = 1.9;
    let frames = tracker.barrier_frames(&obstacles, &sets.owner, &rest, now, 6, 0.1);
    assert_eq!(frames.len(), 1);
    assert_eq!(frames[0].len(), 6);
    let tr = tracker.tracks[0].as_ref().unwrap();
    for (t, f) in frames[0].iter().enumerate() {
        assert_eq!(f.len(), 1, "the late obstacle is not known yet");
        let p = tr.predict(now + t as f64 * 0.1);
        let e = &f[0];
        // The rest ellipse moved rigidly: its centre's offset from the square's centroid
        // turned by α̂ and added to the prediction, and P conjugated by Rot(α̂).
        let (s, c) = p.angle.sin_cos();
        let r = Matrix2::new(c, -s, s, c);
        let centroid = obstacles[0].polygon.centroid();
        let offset = rest[0][0].ellipse.center - Vector2::new(centroid[0], centroid[1]);
        let want_centre = Vector2::new(p.centre[0], p.centre[1]) + r * offset;
        assert!((e.ellipse.center - want_centre).norm() < 1e-9);
        let want = r * rest[0][0].ellipse.p * r.transpose();
        assert!((e.ellipse.p - want).norm() < 1e-9);
        // Every axis point stays on the moved ellipse's axes (r ≤ 1 inside).
        for q in e.axis_points() {
            assert!(e.ellipse.value(q) <= 1.0 + 1e-9);
        }
    }
    // Distinct frames: the predicted obstacle moves.
    assert!((frames[0][5][0].ellipse.center - frames[0][0][0].ellipse.center).norm() > 0.1);
}

/// The exact gradient of J with K distinct barrier frames (a moving, turning ellipse next
/// to the path) matches central differences; the frames matter (a single frame gives a
/// different cost).
#[test]
fn cost_gradient_with_time_varying_frames_matches_central_differences() {
    let model = Holonomic2d {
        process_noise: [0.02, 0.02],
        u_max: 2.0,
    };
    let sensor = RangeBearing {
        landmarks: vec![Landmark {
            position: [1.0, 0.2],
        }],
        range: NoiseGrowth {
            sigma0: 0.01,
            kappa: 0.05,
        },
        bearing: NoiseGrowth {
            sigma0: 0.01,
            kappa: 0.05,
        },
        max_range: None,
        heading_index: None,
        aggregation: InfoAggregation::Sum,
    };
    let k = 6;
    let dt = 0.2;
    let rest = Ellipse::new(
        Vector2::new(0.5, 0.25),
        Matrix2::new(1.0 / 0.04, 0.0, 0.0, 1.0 / 0.01),
    );
    let base = BarrierEllipse::new(rest, 4);
    let frames: Vec<Vec<BarrierEllipse>> = (0..k)
        .map(|t| {
            let t = t as f64;
            vec![base.moved([0.5, 0.25], [0.5 + 0.05 * t, 0.25 + 0.06 * t], 0.2 * t)]
        })
        .collect();
    let s0 = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.01, 0.02]));
    let u: Vec<f64> = (0..k)
        .flat_map(|t| [0.8 + 0.05 * t as f64, 0.9 - 0.04 * t as f64])
        .collect();
    let balls = [BodyBall {
        offset: 0.0,
        radius: 0.0,
    }];
    let mut settings = PlannerSettings::new(2);
    settings.effort_weight = vec![2.0, 2.0];
    settings.barrier = BarrierSettings {
        weight: 10.0,
        axis_weight: 0.01,
        ..BarrierSettings::default()
    };
    let moving = [frames.clone()];
    let req = PlanRequest {
        model: &model,
        sensor: &sensor,
        dt,
        horizon: k,
        x_hat: &[0.0, 0.0],
        s0: &s0,
        goal: &[1.0, 1.0],
        balls: &balls,
        obstacles: &moving,
        paths: &[],
    };
    let p = req.problem(&settings, None, &u).expect("valid problem");
    let mut ws = Workspace::new(2, 2, k);
    let mut g = vec![0.0; 2 * k];
    let c = evaluate(&p, &u, &mut ws, Some(&mut g));
    assert!(c.obstacle > 1e-2, "the barrier must act: {c:?}");
    let h = 1e-6;
    for j in 0..2 * k {
        let (mut up, mut um) = (u.clone(), u.clone());
        up[j] += h;
        um[j] -= h;
        let fd = (evaluate(&p, &up, &mut ws, None).total - evaluate(&p, &um, &mut ws, None).total)
            / (2.0 * h);
        assert!(
            (g[j] - fd).abs() <= 1e-5 * (1.0 + fd.abs()),
            "∂J/∂u[{j}]: exact {} vs central {fd}",
            g[j]
        );
    }
    let still = [vec![frames[0].clone()]];
    let single = PlanRequest {
        obstacles: &still,
        ..req
    }
    .problem(&settings, None, &u)
    .expect("valid problem");
    let c1 = evaluate(&single, &u, &mut ws, None);
    assert!((c1.obstacle - c.obstacle).abs() > 1e-3 * c.obstacle);
}

/// An obstacle that moves onto the goal in the first second and stays there: the run ends
/// after `max_steps` with `GoalBlocked` naming it, without a collision, and the robot held
/// position while the goal was blocked.
#[test]
fn obstacle_parked_on_the_goal_gives_goal_blocked() {
    let text = r#"
name = "blocked"
dt = 0.2
max_steps = 15

[robot]
model = "holonomic2d"
start = [0.0, 0.0]
process_noise = 0.01
u_max = 0.5

[belief]
particles = 100
[[belief.initial]]
mean = [0.0, 0.0]
std = [0.05, 0.05]

[goal]
state = [2.0, 0.0]
radius = 0.15
probability = 0.9

[sensor]
range = { sigma0 = 0.01, kappa = 0.05 }
bearing = { sigma0 = 0.01, kappa = 0.05 }

[[landmarks]]
position = [1.0, 0.5]

[[obstacles]]
name = "sweeper"
polygon = [[1.85, 0.65], [2.15, 0.65], [2.15, 0.95], [1.85, 0.95]]
motion = { kind = "path", waypoints = [[0.0, 2.0, 0.8], [1.0, 2.0, 0.0]] }

[planner]
horizon = 25
min_horizon = 5
info_weight = 0.0
effort_weight = [2.0, 2.0]
"#;
    let sc = slap::scenario::from_toml(text, Path::new("blocked.toml")).unwrap();
    let run = slap::sim::run(&sc, 1).unwrap();
    let s = &run.summary;
    assert_eq!(
        s.stop_reason,
        StopReason::GoalBlocked {
            obstacle: "sweeper".into()
        },
        "{s:?}"
    );
    assert!(!s.success);
    assert_eq!(s.collisions, 0);
    assert!(s.goal_blocked_steps > 0);
    // Moving obstacles are recorded per step, with the tracker's centres.
    let last = run.steps.last().unwrap();
    assert_eq!(last.obstacles.len(), 1);
    let c = last.tracked_centres[0].unwrap();
    assert!((c[0] - 2.0).abs() < 0.05 && c[1].abs() < 0.05, "{c:?}");
}

/// The barrier's segment-length regulariser (`docs/barrier.md`, "The segment length"): at the
/// old default `ε = 1e-6` m the replans of `dynamic.toml` ran to the Newton iteration limit
/// (the curvature of `ℓ` is about `1/ε` on the near-zero segments of a shifted warm start); the
/// default 0.01 m needs far fewer iterations for the same outcome. Measured on seeds 1 and 2:
/// 593 + 919 Newton iterations at 1e-6 against 306 + 477 at 0.01.
#[test]
fn default_segment_length_regulariser_keeps_dynamic_replans_short() {
    let mut sc = slap::scenario::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/dynamic.toml"
    )))
    .unwrap();
    assert_eq!(sc.planner.barrier.eps, 0.01);
    let newton_iterations = |sc: &slap::scenario::Scenario| -> usize {
        [1, 2]
            .iter()
            .map(|&seed| {
                let run = slap::sim::run(sc, seed).unwrap();
                assert!(
                    run.summary.success,
                    "seed {seed}, eps {}",
                    sc.planner.barrier.eps
                );
                run.steps
                    .iter()
                    .filter_map(|s| s.plan.as_ref())
                    .map(|p| p.iterations)
                    .sum::<usize>()
            })
            .sum()
    };
    let default = newton_iterations(&sc);
    sc.planner.barrier.eps = 1e-6;
    let old = newton_iterations(&sc);
    assert!(
        4 * default <= 3 * old,
        "{default} vs {old} Newton iterations"
    );
}

/// The tracker's model keys are validated by name: a switching probability must lie in
/// (0, 1), the turn-rate noise be finite and ≥ 0, the model one of the two names; both
/// models load.
#[test]
fn the_tracker_model_keys_are_validated_by_name() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let base = std::fs::read_to_string(dir.join("dynamic.toml")).unwrap();
    for (extra, key) in [
        ("switch_probability = 0.0", "tracker.switch_probability"),
        ("switch_probability = 1.0", "tracker.switch_probability"),
        ("turn_rate_noise = -0.1", "tracker.turn_rate_noise"),
        ("turn_rate_noise = nan", "tracker.turn_rate_noise"),
    ] {
        let text = base.replacen("[tracker]\n", &format!("[tracker]\n{extra}\n"), 1);
        match slap::scenario::from_toml(&text, Path::new("f.toml")) {
            Err(slap::Error::Scenario { key: k, .. }) => assert_eq!(k, key, "{extra}"),
            other => panic!("{extra}: {other:?}"),
        }
    }
    let text = base.replacen("[tracker]\n", "[tracker]\nmodel = \"kalman\"\n", 1);
    let err = slap::scenario::from_toml(&text, Path::new("f.toml")).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("model") && msg.contains("imm"), "{msg}");
    for (name, model) in [
        ("imm", TrackerModel::Imm),
        ("constant_velocity", TrackerModel::ConstantVelocity),
    ] {
        let text = base.replacen(
            "[tracker]\n",
            &format!("[tracker]\nmodel = \"{name}\"\n"),
            1,
        );
        let sc = slap::scenario::from_toml(&text, Path::new("f.toml")).unwrap();
        assert_eq!(sc.tracker.model, model);
    }
    let sc = slap::scenario::from_toml(&base, Path::new("f.toml")).unwrap();
    assert_eq!(sc.tracker.model, TrackerModel::Imm, "the default");
}
