//! `slap compare`: the same Monte Carlo (same scenario, same run seeds) for several planners,
//! and one table of the results with paired comparisons against the first planner
//! (`docs/evaluation.md`).

use super::montecarlo::{monte_carlo, Experiment, McOptions, McResult, PlannerChoice, StopCounts};
use super::provenance::Provenance;
use super::stats::{MeanStats, Proportion};
use crate::scenario::Scenario;
use crate::sim::TimeStats;
use crate::{Error, Result};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// How [`compare`] schedules its Monte Carlos (none of this changes the results).
#[derive(Debug, Clone, Copy, Default)]
pub struct CompareOptions {
    /// Worker threads of each Monte Carlo (`None`: one per core).
    pub jobs: Option<usize>,
    /// Show a progress bar on stderr (only drawn when stderr is a terminal).
    pub progress: bool,
}

/// Paired comparison of a planner with the reference planner over the run indices both have
/// (the same seeds: the same prior sample and the same noise streams).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Paired {
    /// The reference planner (the first of the list).
    pub reference: PlannerChoice,
    /// Per run, `estimation_error(planner) − estimation_error(reference)` (m), over the runs where both
    /// are finite; its mean and Student-t interval.
    pub estimation_error_difference: MeanStats,
    /// Runs where this planner succeeded without a collision and the reference did not
    /// (success as in [`super::RunOutcome::collision_free_success`]).
    pub success_only_this: usize,
    /// Runs where the reference succeeded without a collision and this planner did not.
    pub success_only_reference: usize,
    /// Exact two-sided McNemar p-value of the success difference: the binomial test of the
    /// discordant pairs, `min(1, 2·P[B ≤ min(b, c)])`, `B ~ Bin(b + c, ½)`; 1 without
    /// discordant pairs.
    pub mcnemar_p: f64,
}

/// One planner's line of the comparison: the key numbers of its `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannerRow {
    /// Planner.
    pub planner: PlannerChoice,
    /// Runs aggregated.
    pub runs: usize,
    /// Success rate (Wilson 95%).
    pub success_rate: Proportion,
    /// Collision rate (Wilson 95%).
    pub collision_rate: Proportion,
    /// Success without a collision (Wilson 95%): what the table and the paired test count.
    pub collision_free_success_rate: Proportion,
    /// Runs whose true mode reached 95% of the belief (Wilson 95%).
    pub disambiguated: Proportion,
    /// The step at which it did (runs that disambiguated).
    pub disambiguation_step: MeanStats,
    /// Why the runs stopped.
    pub stop_reasons: StopCounts,
    /// Final estimation error (m).
    pub estimation_error: MeanStats,
    /// True path length (m).
    pub path_length: MeanStats,
    /// Control effort `Σ uᵀVu`.
    pub effort: MeanStats,
    /// Steps.
    pub steps: MeanStats,
    /// Plan (or path) time per step (ms): median, p95, max.
    pub plan_time_ms: TimeStats,
    /// Against the reference planner (`null` for the reference itself).
    pub paired: Option<Paired>,
}

/// `compare.json`: the comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Scenario name.
    pub scenario: String,
    /// `fnv1a64:<hex>` of the scenario file.
    pub scenario_hash: String,
    /// The scenario's master seed; run `i` of every planner uses `run_seed(seed, i)`.
    pub scenario_seed: u64,
    /// Runs per planner.
    pub runs_per_planner: usize,
    /// One row per planner, in the order asked for; the first is the paired reference.
    pub planners: Vec<PlannerRow>,
    /// Wall-clock time of the whole comparison (s).
    pub wall_time_s: f64,
    /// Code, host and date.
    pub provenance: Provenance,
}

/// Exact two-sided McNemar p-value for `b` and `c` discordant pairs (see [`Paired`]).
///
/// ```
/// assert_eq!(slap::eval::mcnemar_exact(0, 0), 1.0);
/// // 0 vs 6 discordant: 2·(1/2)^6 = 0.03125.
/// assert!((slap::eval::mcnemar_exact(0, 6) - 0.03125).abs() < 1e-15);
/// ```
pub fn mcnemar_exact(b: usize, c: usize) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    // ln C(n, k) − n ln 2, summed up to min(b, c), in log space (no underflow for large n).
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    let mut ln_c = 0.0; // ln C(n, 0)
    let mut tail = 0.0;
    for k in 0..=b.min(c) {
        if k > 0 {
            ln_c += ((n - k + 1) as f64).ln() - (k as f64).ln();
        }
        tail += (ln_c + ln_half_n).exp();
    }
    (2.0 * tail).min(1.0)
}

fn paired(reference: &McResult, this: &McResult) -> Paired {
    let by_index: std::collections::BTreeMap<usize, &super::RunOutcome> = reference
        .lines
        .iter()
        .map(|l| (l.index, &l.summary))
        .collect();
    let mut diffs = Vec::new();
    let (mut only_this, mut only_ref) = (0, 0);
    // Lines are sorted by index, so the differences are summed in index order.
    for l in &this.lines {
        let Some(r) = by_index.get(&l.index) else {
            continue;
        };
        diffs.push(match (l.summary.estimation_error, r.estimation_error) {
            (Some(a), Some(b)) => Some(a - b),
            _ => None,
        });
        match (
            l.summary.collision_free_success(),
            r.collision_free_success(),
        ) {
            (true, false) => only_this += 1,
            (false, true) => only_ref += 1,
            _ => {}
        }
    }
    Paired {
        reference: reference.summary.experiment.planner,
        estimation_error_difference: MeanStats::of(diffs),
        success_only_this: only_this,
        success_only_reference: only_ref,
        mcnemar_p: mcnemar_exact(only_this, only_ref),
    }
}

/// Runs [`monte_carlo`] of `runs` runs for each of `planners` (in order, into
/// `dir/<planner>/`, the same seeds for all) and compares them; the first planner is the
/// reference of the paired comparisons.
///
/// # Errors
/// [`Error::InvalidInput`] for an empty or repeated planner list (and as [`monte_carlo`]);
/// a Monte Carlo's errors.
pub fn compare(
    scenario: &Scenario,
    scenario_hash: &str,
    planners: &[PlannerChoice],
    runs: usize,
    opts: &CompareOptions,
    dir: &Path,
) -> Result<(Comparison, Vec<McResult>)> {
    let t0 = Instant::now();
    if planners.is_empty() {
        return Err(Error::InvalidInput(
            "compare needs at least one planner".into(),
        ));
    }
    for (i, p) in planners.iter().enumerate() {
        if planners[..i].contains(p) {
            return Err(Error::InvalidInput(format!(
                "planner `{p}` is listed twice"
            )));
        }
    }
    let mut results = Vec::with_capacity(planners.len());
    for &planner in planners {
        let experiment = Experiment {
            scenario: scenario.name.clone(),
            scenario_hash: scenario_hash.to_string(),
            scenario_seed: scenario.seed,
            planner,
            runs_requested: runs,
        };
        let mc_opts = McOptions {
            jobs: opts.jobs,
            shard: None,
            progress: opts.progress,
        };
        results.push(monte_carlo(
            scenario,
            &experiment,
            &mc_opts,
            &dir.join(planner.name()),
        )?);
    }
    let rows = results
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let s = &r.summary;
            PlannerRow {
                planner: s.experiment.planner,
                runs: s.runs,
                success_rate: s.success_rate,
                collision_rate: s.collision_rate,
                collision_free_success_rate: s.collision_free_success_rate,
                disambiguated: s.disambiguated,
                disambiguation_step: s.disambiguation_step,
                stop_reasons: s.stop_reasons,
                estimation_error: s.estimation_error,
                path_length: s.path_length,
                effort: s.effort,
                steps: s.steps,
                plan_time_ms: s.timing.plan_time_ms,
                paired: (i > 0).then(|| paired(&results[0], r)),
            }
        })
        .collect();
    Ok((
        Comparison {
            scenario: scenario.name.clone(),
            scenario_hash: scenario_hash.to_string(),
            scenario_seed: scenario.seed,
            runs_per_planner: runs,
            planners: rows,
            wall_time_s: t0.elapsed().as_secs_f64(),
            provenance: Provenance::now(),
        },
        results,
    ))
}

fn num(v: Option<f64>, d: usize) -> String {
    v.map(|x| format!("{x:.d$}")).unwrap_or_else(|| "–".into())
}

fn with_interval(v: Option<f64>, ci: Option<[f64; 2]>, d: usize) -> String {
    match (v, ci) {
        (Some(x), Some([a, b])) => format!("{x:.d$} [{a:.d$}, {b:.d$}]"),
        (Some(x), None) => format!("{x:.d$}"),
        _ => "–".into(),
    }
}

impl Comparison {
    /// The comparison table (Markdown), as printed and written to `compare.md`.
    pub fn table(&self) -> String {
        let reference = self
            .planners
            .first()
            .map(|r| r.planner.name())
            .unwrap_or("–");
        let mut t = String::new();
        let _ = writeln!(
            t,
            "| planner | collision-free success [Wilson 95%] | collisions | estimation error [m], mean [95% t] | median | Δ error vs {reference} (paired) [95% t] | successes only this / only {reference} (McNemar p) | disambiguated (step median) | path length [m] | steps | plan time median / p95 [ms] |"
        );
        let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|---|---|");
        for r in &self.planners {
            let p = &r.collision_free_success_rate;
            let dis = format!(
                "{}/{} ({})",
                r.disambiguated.count,
                r.disambiguated.n,
                num(r.disambiguation_step.median, 0)
            );
            let (delta, disc) = match &r.paired {
                Some(pd) => (
                    with_interval(
                        pd.estimation_error_difference.mean,
                        pd.estimation_error_difference.ci95,
                        4,
                    ),
                    format!(
                        "{} / {} (p = {:.3})",
                        pd.success_only_this, pd.success_only_reference, pd.mcnemar_p
                    ),
                ),
                None => ("(reference)".into(), "(reference)".into()),
            };
            let _ = writeln!(
                t,
                "| {} | {}/{} = {} | {}/{} | {} | {} | {delta} | {disc} | {dis} | {} | {} | {:.3} / {:.3} |",
                r.planner,
                p.count,
                p.n,
                with_interval(p.rate, p.wilson95, 3),
                r.collision_rate.count,
                r.collision_rate.n,
                with_interval(r.estimation_error.mean, r.estimation_error.ci95, 4),
                num(r.estimation_error.median, 4),
                with_interval(r.path_length.mean, r.path_length.ci95, 3),
                with_interval(r.steps.mean, r.steps.ci95, 1),
                r.plan_time_ms.median,
                r.plan_time_ms.p95,
            );
        }
        t
    }

    /// What the paired comparisons say, one mechanical sentence per planner and metric
    /// (95% level): lower/higher estimation error when the paired interval excludes 0, and the
    /// success difference with its exact McNemar p-value.
    pub fn reading(&self) -> String {
        let mut t = String::new();
        let Some(first) = self.planners.first() else {
            return t;
        };
        let reference = first.planner;
        let _ = writeln!(t, "\nPaired against `{reference}` on the same seeds:\n");
        for r in &self.planners[1..] {
            let Some(pd) = &r.paired else { continue };
            let d = &pd.estimation_error_difference;
            let error = match d.ci95 {
                Some([a, b]) if b < 0.0 => format!(
                    "lower estimation error than `{reference}` (mean difference {:.4} m, 95% CI [{a:.4}, {b:.4}])",
                    d.mean.unwrap_or(f64::NAN)
                ),
                Some([a, b]) if a > 0.0 => format!(
                    "higher estimation error than `{reference}` (mean difference {:+.4} m, 95% CI [{a:.4}, {b:.4}])",
                    d.mean.unwrap_or(f64::NAN)
                ),
                Some([a, b]) => format!(
                    "no detectable difference in estimation error from `{reference}` (95% CI of the mean difference [{a:.4}, {b:.4}] m contains 0)"
                ),
                None => "too few paired runs to compare estimation errors".into(),
            };
            let verdict = if pd.mcnemar_p < 0.05 {
                "a difference at the 5% level"
            } else {
                "no difference at the 5% level"
            };
            let _ = writeln!(
                t,
                "- `{}`: {error}; collision-free successes on different seeds: {} only with `{}`, {} only with `{reference}` (exact McNemar p = {:.3}: {verdict}).",
                r.planner, pd.success_only_this, r.planner, pd.success_only_reference, pd.mcnemar_p
            );
        }
        t
    }

    /// `compare.md`: a title, the table, stop reasons and provenance.
    pub fn to_markdown(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(t, "# Comparison: {}\n", self.scenario);
        let _ = writeln!(
            t,
            "{} runs per planner, the same seeds for every planner (scenario seed {}, {}). Success counts a run with any collision as a failure. Intervals: Wilson 95% for rates, Student t 95% for means; Δ error is the per-run difference to the first planner on the same seed; \"disambiguated\" counts the runs whose true mode (the belief mass within belief.mode_radius of the true position) reached 95%, with the median step.\n",
            self.runs_per_planner, self.scenario_seed, self.scenario_hash
        );
        t.push_str(&self.table());
        let _ = writeln!(
            t,
            "\n| planner | stopped by goal probability | max steps | goal blocked | stuck | goal uncertain | planner errors |\n|---|---|---|---|---|---|---|"
        );
        for r in &self.planners {
            let s = &r.stop_reasons;
            let _ = writeln!(
                t,
                "| {} | {} | {} | {} | {} | {} | {} |",
                r.planner,
                s.goal_probability_reached,
                s.max_steps,
                s.goal_blocked,
                s.stuck,
                s.goal_uncertain,
                s.planner_error
            );
        }
        t.push_str(&self.reading());
        let p = &self.provenance;
        let _ = writeln!(
            t,
            "\nslap {} (git {}), {}, {}; {:.1} s wall-clock.",
            p.version, p.git_revision, p.host, p.date, self.wall_time_s
        );
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mcnemar_matches_the_binomial_test() {
        // b = 2, c = 8: 2·P[B ≤ 2], B ~ Bin(10, ½) = 2·(1 + 10 + 45)/1024.
        assert!((mcnemar_exact(2, 8) - 112.0 / 1024.0).abs() < 1e-14);
        assert_eq!(mcnemar_exact(8, 2), mcnemar_exact(2, 8));
        assert_eq!(mcnemar_exact(5, 5), 1.0);
        // Large counts: 2^-2000 underflows, the log-space sum does not.
        let p = mcnemar_exact(1000, 1000);
        assert!((p - 1.0).abs() < 1e-12, "{p}");
        let p = mcnemar_exact(10, 200);
        assert!(p > 0.0 && p < 1e-40, "{p}");
    }
}
