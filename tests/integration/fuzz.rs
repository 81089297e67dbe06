//! Hostile input: generated and mutated scenario files through the library functions behind
//! `slap check` ([`slap::scenario::from_bytes`], what `scenario::load` does after reading the
//! file) and `slap plan` ([`slap::controller::first_plan`]).
//!
//! Two proptest strategies with fixed seeds (reproducible):
//! * **structured**: a shipped scenario parsed into its TOML tree, then 0–4 edits — a key
//!   removed, a value replaced by a random one of any type (huge, NaN, ±∞, negative, zero,
//!   strings, booleans, empty arrays and tables), a number scaled by 10^k or negated, an
//!   unknown key added — and written back as TOML;
//! * **bytes**: a shipped scenario file with 1–8 byte-level mutations (flip, insert, delete,
//!   duplicate a range, splice in a TOML token, truncate).
//!
//! Every case must finish within [`CASE_BOUND`] on a watchdog, must not panic
//! (`catch_unwind`), and must give either a validated scenario or [`Error::Scenario`]; every
//! scenario that validates is planned, which must give a plan with finite numbers or a typed
//! error. Counts of every outcome are printed (`cargo test --test integration fuzz:: -- --nocapture`)
//! and quoted in docs/reliability.md.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use slap::Error;
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Cases of each strategy (≥ 10,000 together).
const STRUCTURED_CASES: u32 = 5_000;
const BYTE_CASES: u32 = 6_000;
/// Wall-clock bound of one case (check and plan together); a case beyond it is a hang.
const CASE_BOUND: Duration = Duration::from_secs(20);
/// Share of the structured cases that are planned when they validate (a plan costs
/// 10–400 ms, a check well under one; every validated byte-mutated case is planned).
const PLAN_SHARE: f64 = 0.3;

fn scenario_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

/// What one case did.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
enum Outcome {
    /// Refused by validation: `scenario` error with this top-level key.
    Refused(String),
    /// Validated (not planned: the structured strategy plans a sample, see [`PLAN_SHARE`]).
    Checked,
    /// Validated, then planned: plan status.
    Planned(String),
    /// Validated, then the plan failed with this error kind.
    PlanError(String),
    /// The case could not be written as TOML (structured strategy only).
    Unserialisable,
}

fn kind(e: &Error) -> &'static str {
    match e {
        Error::Scenario { .. } => "scenario",
        Error::GoalUnreachable { .. } => "goal_unreachable",
        Error::InvalidInput(_) => "invalid_input",
        Error::NonFinite { .. } => "non_finite",
        Error::Geometry(_) => "geometry",
        Error::Solver(_) => "solver",
        Error::Io { .. } => "io",
        Error::OutputExists { .. } => "output_exists",
        Error::Import(_) => "import",
        Error::OutputPath { .. } => "output_path",
    }
}

fn finite(v: &[Vec<f64>]) -> bool {
    v.iter().flatten().all(|x| x.is_finite())
}

/// Check, then plan what validates. `Err` is a contract violation (not a typed result).
/// Top-level keys of a scenario file; an error about any other is counted as `<unknown>`.
const TOP_KEYS: &[&str] = &[
    "<file>",
    "<root>",
    "name",
    "seed",
    "dt",
    "max_steps",
    "robot",
    "belief",
    "goal",
    "sensor",
    "landmarks",
    "obstacles",
    "planner",
    "tracker",
    "output",
    "faults",
];

fn check_and_plan(bytes: Vec<u8>, plan: bool) -> Result<Outcome, String> {
    let path = Path::new("fuzz.toml");
    let sc = match slap::scenario::from_bytes(bytes, path) {
        Ok(sc) => sc,
        Err(Error::Scenario { file, key, message }) => {
            if file != path || key.is_empty() || message.is_empty() {
                return Err(format!(
                    "scenario error without file/key/message: {key:?} {message:?}"
                ));
            }
            let top = key.split(['.', '[']).next().unwrap_or_default();
            let top = if TOP_KEYS.contains(&top) {
                top
            } else {
                "<unknown>"
            };
            return Ok(Outcome::Refused(top.to_string()));
        }
        Err(e) => return Err(format!("check gave a non-scenario error: {e}")),
    };
    if !plan {
        return Ok(Outcome::Checked);
    }
    match slap::controller::first_plan(&sc, sc.seed) {
        Ok((plan, ..)) => {
            let best = plan.best();
            if !(best.cost.total.is_finite() && finite(&best.controls) && finite(&best.trajectory))
            {
                return Err(format!("plan {:?} with non-finite numbers", plan.status));
            }
            Ok(Outcome::Planned(format!("{:?}", plan.status)))
        }
        Err(e) => {
            if std::env::var_os("SLAP_FUZZ_VERBOSE").is_some() {
                eprintln!("plan error: {e}");
            }
            Ok(Outcome::PlanError(kind(&e).to_string()))
        }
    }
}

/// Runs cases on a worker thread so a hang is caught by the watchdog, and tallies outcomes.
struct Harness {
    jobs: mpsc::Sender<(Vec<u8>, bool)>,
    results: mpsc::Receiver<std::thread::Result<Result<Outcome, String>>>,
    counts: Mutex<BTreeMap<Outcome, usize>>,
    slowest: Mutex<Duration>,
}

impl Harness {
    fn new() -> Self {
        let (jobs, rx) = mpsc::channel::<(Vec<u8>, bool)>();
        let (tx, results) = mpsc::channel();
        std::thread::spawn(move || {
            for (bytes, plan) in rx {
                let r = catch_unwind(AssertUnwindSafe(|| check_and_plan(bytes, plan)));
                if tx.send(r).is_err() {
                    break;
                }
            }
        });
        Self {
            jobs,
            results,
            counts: Mutex::new(BTreeMap::new()),
            slowest: Mutex::new(Duration::ZERO),
        }
    }

    fn case(&self, bytes: Vec<u8>, plan: bool) -> Result<(), TestCaseError> {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let t0 = Instant::now();
        self.jobs.send((bytes, plan)).unwrap();
        let r = match self.results.recv_timeout(CASE_BOUND) {
            Ok(r) => r,
            // The worker is stuck: report the case and stop everything.
            Err(_) => panic!("case exceeded {CASE_BOUND:?} (hang):\n{text}"),
        };
        let dt = t0.elapsed();
        let mut slowest = self.slowest.lock().unwrap();
        *slowest = (*slowest).max(dt);
        match r {
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                Err(TestCaseError::fail(format!("panic: {msg}\n{text}")))
            }
            Ok(Err(violation)) => Err(TestCaseError::fail(format!("{violation}\n{text}"))),
            Ok(Ok(o)) => {
                *self.counts.lock().unwrap().entry(o).or_default() += 1;
                Ok(())
            }
        }
    }

    fn report(&self, name: &str, cases: u32, t: Duration) {
        let counts = self.counts.lock().unwrap();
        let total: usize = counts.values().sum();
        println!(
            "fuzz {name}: {total} cases in {:.1} s, slowest {:.0} ms, 0 panics, 0 hangs",
            t.as_secs_f64(),
            self.slowest.lock().unwrap().as_secs_f64() * 1e3
        );
        for (o, n) in counts.iter() {
            println!("  {n:6}  {o:?}");
        }
        assert_eq!(total, cases as usize);
    }
}

fn runner(cases: u32, seed: u8) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 200,
        ..Config::default()
    };
    TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]),
    )
}

// ---------------------------------------------------------------------------------------
// Structured strategy.

#[derive(Debug, Clone)]
enum Seg {
    Key(String),
    Idx(usize),
}

/// Every node of a TOML tree (tables, arrays, leaves), as paths from the root.
fn paths(v: &toml::Value, at: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, c) in t {
                at.push(Seg::Key(k.clone()));
                out.push(at.clone());
                paths(c, at, out);
                at.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                at.push(Seg::Idx(i));
                out.push(at.clone());
                paths(c, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

fn node<'a>(root: &'a mut toml::Value, path: &[Seg]) -> Option<&'a mut toml::Value> {
    let mut v = root;
    for s in path {
        v = match (s, v) {
            (Seg::Key(k), toml::Value::Table(t)) => t.get_mut(k)?,
            (Seg::Idx(i), toml::Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(v)
}

#[derive(Debug, Clone)]
enum Edit {
    /// Remove the node.
    Remove,
    /// Replace it with a random value.
    Set(toml::Value),
    /// Numbers: multiply by `10^k` (integers saturate), or negate with `k = 0`.
    Scale(i32),
    /// Add an unknown key next to it (in its table) or inside it (a table).
    Extra(String, toml::Value),
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e3..1e3f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
        1 => Just(-1.0),
        1 => Just(1e308),
        1 => Just(-1e308),
        1 => Just(5e-324),
        2 => (-30i32..30).prop_map(|k| 10f64.powi(k)),
    ]
}

fn int() -> impl Strategy<Value = i64> {
    prop_oneof![
        4 => -10i64..1_000,
        1 => Just(i64::MAX),
        1 => Just(i64::MIN),
        1 => Just(0),
        1 => Just(-1),
        2 => (0u32..19).prop_map(|k| 10i64.pow(k)),
    ]
}

fn value() -> impl Strategy<Value = toml::Value> {
    let leaf = prop_oneof![
        3 => float().prop_map(toml::Value::Float),
        3 => int().prop_map(toml::Value::Integer),
        1 => any::<bool>().prop_map(toml::Value::Boolean),
        2 => prop_oneof![
            Just(String::new()),
            Just("holonomic2d".to_string()),
            Just("mecanum".to_string()),
            Just("gaussian".to_string()),
            Just("uniform".to_string()),
            Just("receding".to_string()),
            Just("softmin".to_string()),
            Just("spiral".to_string()),
            "[a-z_]{1,12}",
            "\\PC{0,20}",
        ]
        .prop_map(toml::Value::String),
    ];
    leaf.prop_recursive(2, 12, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(toml::Value::Array),
            prop::collection::btree_map("[a-z_]{1,10}", inner, 0..3)
                .prop_map(|m| toml::Value::Table(m.into_iter().collect())),
        ]
    })
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        2 => Just(Edit::Remove),
        4 => value().prop_map(Edit::Set),
        4 => (-12i32..13).prop_map(Edit::Scale),
        1 => ("[a-z_]{1,12}", value()).prop_map(|(k, v)| Edit::Extra(k, v)),
    ]
}

fn apply(root: &mut toml::Value, path: &[Seg], e: &Edit) {
    let Some((last, parent_path)) = path.split_last() else {
        return;
    };
    match e {
        Edit::Remove => match (node(root, parent_path), last) {
            (Some(toml::Value::Table(t)), Seg::Key(k)) => {
                t.remove(k);
            }
            (Some(toml::Value::Array(a)), Seg::Idx(i)) if *i < a.len() => {
                a.remove(*i);
            }
            _ => {}
        },
        Edit::Set(v) => {
            if let Some(n) = node(root, path) {
                *n = v.clone();
            }
        }
        Edit::Scale(k) => match node(root, path) {
            Some(toml::Value::Float(x)) => {
                *x = if *k == 0 { -*x } else { *x * 10f64.powi(*k) };
            }
            Some(toml::Value::Integer(x)) => {
                *x = if *k == 0 {
                    x.saturating_neg()
                } else if *k > 0 {
                    x.saturating_mul(10i64.saturating_pow(*k as u32))
                } else {
                    *x / 10i64.saturating_pow(k.unsigned_abs())
                };
            }
            _ => {}
        },
        Edit::Extra(key, v) => match node(root, path) {
            Some(toml::Value::Table(t)) => {
                t.insert(key.clone(), v.clone());
            }
            _ => {
                if let Some(toml::Value::Table(t)) = node(root, parent_path) {
                    t.insert(key.clone(), v.clone());
                }
            }
        },
    }
}

#[test]
fn structured_scenarios_never_panic_or_hang() {
    let bases: Vec<(toml::Value, Vec<Vec<Seg>>)> = scenario_files()
        .iter()
        .map(|f| {
            let v: toml::Value = toml::from_str(&std::fs::read_to_string(f).unwrap()).unwrap();
            let mut out = Vec::new();
            paths(&v, &mut Vec::new(), &mut out);
            (v, out)
        })
        .collect();
    let n = bases.len();
    let strategy = (
        0..n,
        prop::collection::vec((any::<prop::sample::Index>(), edit()), 0..5),
        prop::bool::weighted(PLAN_SHARE),
    );
    let h = Harness::new();
    let t0 = Instant::now();
    let unserialisable = Mutex::new(0usize);
    runner(STRUCTURED_CASES, 7)
        .run(&strategy, |(b, edits, plan)| {
            let (base, all) = &bases[b];
            let mut doc = base.clone();
            for (at, e) in &edits {
                let p: &Vec<Seg> = at.get(all);
                apply(&mut doc, p, e);
            }
            match toml::to_string(&doc) {
                Ok(text) => h.case(text.into_bytes(), plan),
                Err(_) => {
                    // Not expressible as TOML (e.g. a table after a value in an array): the
                    // case is counted and skipped.
                    *unserialisable.lock().unwrap() += 1;
                    *h.counts
                        .lock()
                        .unwrap()
                        .entry(Outcome::Unserialisable)
                        .or_default() += 1;
                    Ok(())
                }
            }
        })
        .unwrap();
    h.report("structured", STRUCTURED_CASES, t0.elapsed());
    let counts = h.counts.lock().unwrap();
    // The strategy is worth something only if it reaches both sides of validation.
    let planned: usize = counts
        .iter()
        .filter(|(o, _)| matches!(o, Outcome::Planned(_) | Outcome::PlanError(_)))
        .map(|(_, n)| n)
        .sum();
    assert!(
        planned > 200,
        "only {planned} structured cases were planned"
    );
    assert!(*unserialisable.lock().unwrap() < STRUCTURED_CASES as usize / 10);
}

// ---------------------------------------------------------------------------------------
// Byte mutations.

#[derive(Debug, Clone)]
enum Mutation {
    Flip(prop::sample::Index, u8),
    Insert(prop::sample::Index, u8),
    Delete(prop::sample::Index, usize),
    Duplicate(prop::sample::Index, usize),
    Splice(prop::sample::Index, &'static str),
    Truncate(prop::sample::Index),
}

const TOKENS: &[&str] = &[
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    "=",
    "\"",
    "'",
    ",",
    ".",
    "\n",
    "#",
    "nan",
    "inf",
    "-inf",
    "1e999",
    "-1",
    "0",
    "18446744073709551616",
    "9223372036854775807",
    "true",
    "\"\"",
    "[]",
    "{}",
    "[[obstacles]]\npolygon = [[0,0],[1,0],[0,1]]\n",
    "[[landmarks]]\nposition = [0, 0]\n",
    "\u{feff}",
    "é",
    "\u{0}",
    "\\u00",
    "\"\"\"",
    "1979-05-27T07:32:00Z",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    let i = any::<prop::sample::Index>;
    prop_oneof![
        3 => (i(), any::<u8>()).prop_map(|(a, b)| Mutation::Flip(a, b)),
        2 => (i(), any::<u8>()).prop_map(|(a, b)| Mutation::Insert(a, b)),
        2 => (i(), 1usize..40).prop_map(|(a, n)| Mutation::Delete(a, n)),
        1 => (i(), 1usize..200).prop_map(|(a, n)| Mutation::Duplicate(a, n)),
        3 => (i(), prop::sample::select(TOKENS)).prop_map(|(a, t)| Mutation::Splice(a, t)),
        1 => i().prop_map(Mutation::Truncate),
    ]
}

fn mutate(bytes: &mut Vec<u8>, m: &Mutation) {
    let at = |ix: &prop::sample::Index, len: usize| ix.index(len + 1).min(len);
    match m {
        Mutation::Flip(ix, b) if !bytes.is_empty() => {
            let k = ix.index(bytes.len());
            bytes[k] ^= b | 1;
        }
        Mutation::Flip(..) => {}
        Mutation::Insert(ix, b) => {
            let k = at(ix, bytes.len());
            bytes.insert(k, *b);
        }
        Mutation::Delete(ix, n) => {
            let k = at(ix, bytes.len());
            let end = (k + n).min(bytes.len());
            bytes.drain(k..end);
        }
        Mutation::Duplicate(ix, n) => {
            let k = at(ix, bytes.len());
            let end = (k + n).min(bytes.len());
            let piece: Vec<u8> = bytes[k..end].to_vec();
            bytes.splice(k..k, piece);
        }
        Mutation::Splice(ix, t) => {
            let k = at(ix, bytes.len());
            bytes.splice(k..k, t.bytes());
        }
        Mutation::Truncate(ix) => {
            let k = at(ix, bytes.len());
            bytes.truncate(k);
        }
    }
}

#[test]
fn mutated_files_never_panic_or_hang() {
    let bases: Vec<Vec<u8>> = scenario_files()
        .iter()
        .map(|f| std::fs::read(f).unwrap())
        .collect();
    let n = bases.len();
    let strategy = (0..n, prop::collection::vec(mutation(), 1..9));
    let h = Harness::new();
    let t0 = Instant::now();
    runner(BYTE_CASES, 11)
        .run(&strategy, |(b, ms)| {
            let mut bytes = bases[b].clone();
            for m in &ms {
                mutate(&mut bytes, m);
            }
            h.case(bytes, true)
        })
        .unwrap();
    h.report("bytes", BYTE_CASES, t0.elapsed());
}
