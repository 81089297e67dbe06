//! MVEE timings (SPEC §4 asks for well under 1 ms per polygon): an inflated quadrilateral
//! (the `wall1` obstacle of `tests/data/vectors/static3`, 4 vertices × k = 8 → 32 points) and 200
//! uniform random points (ChaCha8, seed 7), both at the default tolerance `1e-5`.

use criterion::{criterion_group, criterion_main, Criterion};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slap::geometry::{inflate, mvee, Polygon, DEFAULT_INFLATE_K, DEFAULT_MVEE_TOL};
use std::hint::black_box;

fn bench_mvee(c: &mut Criterion) {
    let wall1 = Polygon::new(
        "wall1",
        vec![
            [0.7272077938642145, 2.9899494936611664],
            [1.3989592359914347, 2.1060660171779824],
            [1.8939339828220179, 2.6010407640085655],
            [1.222182540694798, 3.2020815280171306],
        ],
    )
    .expect("valid quadrilateral");
    let inflated = inflate(&wall1, 0.1, DEFAULT_INFLATE_K).expect("valid inflation");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let random: Vec<[f64; 2]> = (0..200)
        .map(|_| [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)])
        .collect();

    for (name, pts) in [("inflated_quad_32", &inflated), ("random_200", &random)] {
        let iterations = mvee(name, pts, DEFAULT_MVEE_TOL).expect("mvee").iterations;
        println!("{name}: {iterations} WA-TY iterations");
        c.bench_function(&format!("mvee/{name}"), |b| {
            b.iter(|| mvee(name, black_box(pts), DEFAULT_MVEE_TOL))
        });
    }
}

criterion_group!(benches, bench_mvee);
criterion_main!(benches);
