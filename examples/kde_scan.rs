//! Times the two evaluations of the MAP estimate — exact pairwise KDE and binned — on a
//! scenario's prior for a range of particle counts, with the one
//! [`KdeEvaluation::Auto`] resolves to and whether the two pick the same particle. The cost
//! model behind `Auto` (`src/belief/kde.rs`) was calibrated from this output; run it to
//! check the model on another machine or for your own motion model's prior.
//!
//! Run: `cargo run --release --example kde_scan -- scenarios/convex.toml scenarios/youbot.toml`

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use slap::belief::{kde_map_index, KdeEvaluation};
use std::path::Path;
use std::time::Instant;

/// Milliseconds per call of `f`: the fastest of 5 batches of at least 20 ms each.
fn time_ms(f: &dyn Fn()) -> f64 {
    let mut reps = 1usize;
    loop {
        let t = Instant::now();
        (0..reps).for_each(|_| f());
        if t.elapsed().as_secs_f64() > 0.02 {
            break;
        }
        reps *= 2;
    }
    (0..5)
        .map(|_| {
            let t = Instant::now();
            (0..reps).for_each(|_| f());
            t.elapsed().as_secs_f64() * 1e3 / reps as f64
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let files: Vec<String> = std::env::args().skip(1).collect();
    let files = if files.is_empty() {
        vec!["scenarios/convex.toml".to_string()]
    } else {
        files
    };
    println!("scenario\tN\texact_ms\tbinned_ms\tauto\tsame_pick");
    for name in files {
        let sc = slap::scenario::load(Path::new(&name))?;
        let model = sc.robot.model.as_ref();
        for n in [50, 100, 200, 500, 700, 1000, 2000, 5000, 10_000, 100_000] {
            let p = sc
                .belief
                .initial
                .sample(n, &mut ChaCha8Rng::seed_from_u64(11))?;
            let pick = |e| kde_map_index(&p, model, e);
            // The exact evaluation is quadratic: skip it where it would take seconds.
            let exact = (n <= 5000).then(|| {
                time_ms(&|| {
                    std::hint::black_box(pick(KdeEvaluation::Exact));
                })
            });
            let binned = time_ms(&|| {
                std::hint::black_box(pick(KdeEvaluation::Binned));
            });
            let auto = KdeEvaluation::Auto.resolve(&p, model);
            let same = (n <= 5000)
                .then(|| (pick(KdeEvaluation::Exact) == pick(KdeEvaluation::Binned)).to_string());
            println!(
                "{name}\t{n}\t{}\t{binned:.4}\t{auto:?}\t{}",
                exact.map_or("-".to_string(), |e| format!("{e:.4}")),
                same.unwrap_or_else(|| "-".to_string())
            );
        }
    }
    Ok(())
}
