//! Criterion timings of the belief and the closed loop: one particle-filter update and one
//! MAP estimate at N = 10²…10⁵, one plan of the comparison scenario per homotopy candidate,
//! and one closed-loop step of the dynamic scenario (plan + filter + tracker).
//!
//! Run: `cargo bench --bench belief_loop`. `slap bench` runs the same operations as a fixed
//! suite with provenance (docs/performance.md).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use slap::belief::{map_estimate, ParticleFilter};
use slap::controller::Controller;
use slap::controller::FirstPlanInput;
use slap::planner::{PlanRequest, Planner};
use slap::scenario::Scenario;
use slap::sim::{sense, Simulation};
use std::hint::black_box;

fn scenario(name: &str) -> Scenario {
    let path = format!("{}/../scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    slap::scenario::load(std::path::Path::new(&path)).expect("shipped scenario")
}

const NS: [usize; 4] = [100, 1_000, 10_000, 100_000];

fn bench_filter(c: &mut Criterion) {
    let sc = scenario("comparison");
    let model = sc.robot.model.as_ref();
    let filter = ParticleFilter::new(sc.belief.filter).expect("settings");
    let u = [0.3, 0.3];
    let mut x = [0.0; 2];
    model.step(&sc.robot.start, &u, sc.dt, &mut x);
    let (z, mask) = sense(sc.sensor.as_ref(), &x, &mut ChaCha8Rng::seed_from_u64(8));
    let mut g = c.benchmark_group("filter");
    g.sample_size(20);
    for n in NS {
        let particles = sc
            .belief
            .initial
            .sample(n, &mut ChaCha8Rng::seed_from_u64(7))
            .expect("prior");
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        g.bench_function(format!("update_n{n}"), |b| {
            b.iter_batched(
                || particles.clone(),
                |mut p| {
                    filter
                        .update(
                            &mut p,
                            model,
                            sc.sensor.as_ref(),
                            &u,
                            sc.dt,
                            &z,
                            &mask,
                            &mut rng,
                        )
                        .map(|r| r.ess_before_resample)
                },
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

fn bench_map(c: &mut Criterion) {
    let mut g = c.benchmark_group("map");
    g.sample_size(10);
    for name in ["comparison", "youbot"] {
        let sc = scenario(name);
        let model = sc.robot.model.as_ref();
        for n in NS {
            let p = sc
                .belief
                .initial
                .sample(n, &mut ChaCha8Rng::seed_from_u64(11))
                .expect("prior");
            g.bench_function(format!("{name}_n{n}"), |b| {
                b.iter(|| map_estimate(black_box(&p), model))
            });
        }
    }
    g.finish();
}

fn bench_candidates(c: &mut Criterion) {
    let sc = scenario("comparison");
    let input = FirstPlanInput::new(&sc, sc.seed).expect("prior");
    let mut g = c.benchmark_group("comparison");
    g.sample_size(10);
    for i in 0..input.paths.len() {
        let req = PlanRequest {
            paths: &input.paths[i..=i],
            ..input.request(&sc)
        };
        g.bench_function(format!("plan_candidate{i}"), |b| {
            b.iter(|| {
                Planner::new(sc.planner.clone())
                    .plan(&req)
                    .map(|p| p.chosen)
            })
        });
    }
    g.finish();
}

fn bench_closed_loop(c: &mut Criterion) {
    let sc = scenario("dynamic");
    let mut g = c.benchmark_group("dynamic");
    g.sample_size(10);
    // The step after one warm-up step (the planner holds a warm start, the tracker a track).
    g.bench_function("closed_loop_step", |b| {
        b.iter_batched(
            || {
                let agent = Controller::new(&sc, sc.seed).expect("controller");
                let mut s = Simulation::new(&sc, sc.seed, agent).unwrap();
                s.step().expect("first step");
                s
            },
            |mut s| s.step().and_then(|r| r.plan.map(|p| p.status)),
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(
    benches,
    bench_filter,
    bench_map,
    bench_candidates,
    bench_closed_loop
);
criterion_main!(benches);
