//! The scenario generator of the robustness suite: deterministic, every scenario validates
//! (in code and from the file `slap gen` writes), the manifest says what was drawn.

use slap::scenario::generate::{generate, scenario_name, Family, GENERATOR_VERSION};
use slap::scenario::{self, ScenarioSpec};
use std::path::Path;

/// Indices checked per family and seed (a few seconds in all).
const INDICES: usize = 3;

#[test]
fn every_family_is_deterministic_and_validates() {
    for family in Family::ALL {
        for seed in [1, 2] {
            for index in 0..INDICES {
                let a = generate(family, seed, index).unwrap();
                let b = generate(family, seed, index).unwrap();
                let text = a.spec.to_toml().unwrap();
                assert_eq!(text, b.spec.to_toml().unwrap(), "{family} {seed} {index}");
                assert_eq!(a.entry, b.entry, "{family} {seed} {index}");
                assert_eq!(a.entry.name, scenario_name(family, seed, index));
                // The file as `slap gen` writes it validates, and reads back to the same spec.
                let path = Path::new("generated.toml");
                let parsed: ScenarioSpec = scenario::parse(&text, path).unwrap();
                assert_eq!(parsed, a.spec, "{family} {seed} {index}: TOML round trip");
                let sc = scenario::from_toml(&text, path)
                    .unwrap_or_else(|e| panic!("{family} {seed} {index}: {e}"));
                assert_eq!(sc.name, a.entry.name);
                // Every refused attempt comes before the accepted one, with a reason.
                assert_eq!(a.entry.refused.len(), a.entry.attempt);
                assert!(a.entry.refused.iter().all(|r| !r.message.is_empty()));
                assert!(a.entry.params.contains_key("dt"), "{:?}", a.entry.params);
            }
        }
    }
}

#[test]
fn families_differ_and_seeds_differ() {
    let first = |f, s| generate(f, s, 0).unwrap().spec;
    let strip = |mut s: ScenarioSpec| {
        s.name.clear();
        s
    };
    let convex = strip(first(Family::Convex, 1));
    assert_ne!(convex, strip(first(Family::Convex, 2)));
    assert_ne!(convex, strip(first(Family::ConvexFarLandmarks, 1)));
    assert_ne!(
        generate(Family::Convex, 1, 0).unwrap().spec,
        generate(Family::Convex, 1, 1).unwrap().spec
    );
}

/// The files of the suite are pinned: a deliberate change of the generator bumps
/// `GENERATOR_VERSION` and updates this fingerprint (FNV-1a of the first scenario of every
/// family with seed 1); an accidental one (a changed draw, a dependency) fails here.
#[test]
fn the_generated_files_are_pinned() {
    let mut all = String::new();
    for family in Family::ALL {
        all.push_str(&generate(family, 1, 0).unwrap().spec.to_toml().unwrap());
    }
    assert_eq!(GENERATOR_VERSION, 1);
    assert_eq!(
        slap::eval::scenario_hash(all.as_bytes()),
        "fnv1a64:1e03b2f367e5bfdb"
    );
}

#[test]
fn family_properties_hold() {
    for index in 0..6 {
        let far = generate(Family::ConvexFarLandmarks, 3, index).unwrap();
        let d = far.entry.solvability.goal_landmark_distance.unwrap();
        assert!(
            d >= 3.0,
            "convex-far-landmarks: landmark {d} m from the goal"
        );
        assert!(far.spec.obstacles.is_empty());

        let clutter = generate(Family::Clutter, 3, index).unwrap().spec;
        assert!((15..=40).contains(&clutter.obstacles.len()));

        let dynamic = generate(Family::Dynamic, 3, index).unwrap().spec;
        let movers = dynamic
            .obstacles
            .iter()
            .filter(|o| o.motion.is_some())
            .count();
        assert!((1..=4).contains(&movers), "{movers} movers");

        let two = generate(Family::TwoMode, 3, index).unwrap().spec;
        assert_eq!(two.belief.initial.len(), 2);

        let lu = generate(Family::LuShapes, 3, index).unwrap().spec;
        assert!(
            lu.obstacles.iter().any(|o| o.polygon.len() >= 6),
            "a concave shape"
        );

        let near = generate(Family::NearObstacles, 3, index).unwrap();
        let s = &near.entry.solvability;
        let close = |c: Option<f64>| c.is_some_and(|c| c <= 0.31);
        assert!(
            close(s.start_clearance) || close(s.goal_clearance),
            "near-obstacles: start {:?}, goal {:?}",
            s.start_clearance,
            s.goal_clearance
        );
    }
}

#[test]
fn unknown_family_names_the_families() {
    assert_eq!("two-mode".parse::<Family>().unwrap(), Family::TwoMode);
    let e = "wall".parse::<Family>().unwrap_err().to_string();
    assert!(e.contains("walls") && e.contains("near-obstacles"), "{e}");
}

fn slap(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_slap"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn gen_command_writes_files_that_check_and_refuses_to_overwrite() {
    let scratch = crate::common::temp_dir("gen");
    let dir = scratch.join("out");
    let d = dir.to_str().unwrap();
    let gen = |force: bool| {
        let mut args = vec!["gen", "walls", "--count", "2", "--seed", "5", "--out", d];
        if force {
            args.push("--force");
        }
        slap(&args)
    };
    let out = gen(false);
    assert!(out.status.success(), "{out:?}");
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("2 scenarios"), "{said}");
    for i in 0..2 {
        let file = dir.join(format!("{}.toml", scenario_name(Family::Walls, 5, i)));
        let check = slap(&["check", file.to_str().unwrap()]);
        assert!(check.status.success(), "{check:?}");
        // The certainty bound, as `scenario::certify` computes it, on its own line.
        let sc = slap::scenario::load(&file).unwrap();
        let bound = slap::scenario::certify::certainty_bound_of(&sc).unwrap();
        let said = String::from_utf8_lossy(&check.stdout);
        assert!(
            said.contains(&format!(
                "\n  goal probability {bound:.3} at best (goal.probability {}",
                sc.goal.probability
            )),
            "{said}"
        );
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.starts_with("# Generated by `slap gen walls --seed 5`"));
    }
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["family"], "walls");
    assert_eq!(manifest["seed"], 5);
    assert_eq!(manifest["scenarios"].as_array().unwrap().len(), 2);
    assert!(manifest["scenarios"][0]["solvability"]["solvable"].is_boolean());
    let again = gen(false);
    assert_eq!(again.status.code(), Some(2), "{again:?}");
    assert!(gen(true).status.success());
    let _ = std::fs::remove_dir_all(&dir);
}
