//! The early verdict of `slap check` and `slap run`: is there any way from the start to the
//! goal for the robot's body, in the free space the planner sees (outside every barrier
//! ellipse of the obstacles that are there from the start and never move)? A corridor walled
//! off by obstacles is an error before step 0 — naming the obstacles that wall it off —
//! instead of hundreds of steps held still.
//!
//! The search is the homotopy explorer's visibility graph ([`crate::planner::homotopy`])
//! with a finer node ring than the planner's (nodes on each ellipse scaled by
//! [`NODE_MARGIN`], so a gap is only called closed when it is narrower than that), run from
//! `robot.start` and from the centre of every prior component. The blocking obstacles are the
//! groups of overlapping ellipses whose removal opens a path.

use super::Scenario;
use crate::geometry::Ellipse;
use crate::planner::homotopy::{explore, HomotopyError, HomotopySettings};
use crate::{Error, Result};
use nalgebra::Vector2;

/// Relative margin of the visibility nodes around each ellipse in the verdict's search.
pub const NODE_MARGIN: f64 = 0.02;
/// Nodes per ellipse in the verdict's search (`(1 + NODE_MARGIN)·cos(π/n) > 1`).
pub const NODES_PER_ELLIPSE: usize = 32;
/// Above this many fixed ellipses the verdict is not computed (the visibility graph grows
/// quadratically); the closed loop still stops a run that stays stuck
/// (`planner.max_held_steps`).
pub const MAX_VERDICT_ELLIPSES: usize = 200;

fn settings() -> HomotopySettings {
    HomotopySettings {
        classes: 1,
        nodes_per_ellipse: NODES_PER_ELLIPSE,
        margin: NODE_MARGIN,
        ..HomotopySettings::default()
    }
}

/// `Ok` when a path exists from `robot.start` and from every prior component's centre to
/// the goal around the fixed obstacles (or when there are more than
/// [`MAX_VERDICT_ELLIPSES`] of them).
///
/// # Errors
/// [`Error::Scenario`] with key `robot.start` (or `belief.initial[i]`) when that point lies
/// inside an obstacle's barrier ellipse, and with key `obstacles` naming the obstacles that
/// wall the goal off when no path exists.
pub fn check_free_path(sc: &Scenario) -> Result<()> {
    // Ellipse `j` covers obstacle `ellipse_owner[j]` (an obstacle's cover may have several).
    let fixed: Vec<(String, Ellipse)> = sc
        .homotopy_ellipses
        .iter()
        .zip(&sc.ellipse_owner)
        .filter_map(|(e, &i)| {
            let o = sc.world.obstacles.get(i)?;
            o.is_map().then(|| (o.polygon.name().to_string(), *e))
        })
        .collect();
    if fixed.is_empty() || fixed.len() > MAX_VERDICT_ELLIPSES {
        return Ok(());
    }
    let ellipses: Vec<Ellipse> = fixed.iter().map(|(_, e)| *e).collect();
    let goal = [sc.goal.state[0], sc.goal.state[1]];
    let mut starts = vec![(
        "robot.start".to_string(),
        [sc.robot.start[0], sc.robot.start[1]],
    )];
    for (i, c) in sc.belief.initial.components.iter().enumerate() {
        let p = match &c.kind {
            crate::belief::ComponentKind::Gaussian { mean, .. } => [mean[0], mean[1]],
            crate::belief::ComponentKind::Uniform { low, high } => {
                [(low[0] + high[0]) / 2.0, (low[1] + high[1]) / 2.0]
            }
        };
        starts.push((format!("belief.initial[{i}]"), p));
    }
    let fail = |key: &str, message: String| Error::Scenario {
        file: sc.source.clone(),
        key: key.to_string(),
        message,
    };
    for (key, start) in starts {
        match explore(start, goal, &ellipses, &settings()) {
            Ok(_) => {}
            Err(HomotopyError::StartInsideObstacle { index, value, .. }) => {
                // A prior component's centre inside an ellipse is allowed (the belief may be
                // wrong); the true start is not: no plan can leave an ellipse.
                if key == "robot.start" {
                    return Err(fail(
                        &key,
                        format!(
                            "{start:?} lies inside the barrier ellipse of obstacle `{}` \
                             ((x − c)ᵀP(x − c) = {value:.3} ≤ 1): the ellipse covers the obstacle \
                             inflated by the body, and no plan can start inside it; move the \
                             start away from the obstacle",
                            fixed[index].0
                        ),
                    ));
                }
            }
            Err(HomotopyError::NoPath { .. }) => {
                let names = blockers(start, goal, &fixed);
                return Err(fail(
                    "obstacles",
                    format!(
                        "the goal {goal:?} cannot be reached from {key} {start:?}: no path \
                         for the body around the obstacles' barrier ellipses; {}",
                        if names.is_empty() {
                            "they wall it off together".to_string()
                        } else {
                            format!("it is walled off by {}", names.join(", "))
                        }
                    ),
                ));
            }
            // Goal inside an ellipse is refused by validation; other errors say nothing
            // about reachability.
            Err(_) => {}
        }
    }
    Ok(())
}

/// The names (quoted) of the obstacles in the groups of overlapping ellipses whose removal
/// opens a path from `start` to `goal`.
fn blockers(start: [f64; 2], goal: [f64; 2], fixed: &[(String, Ellipse)]) -> Vec<String> {
    let groups = overlap_groups(fixed.iter().map(|(_, e)| e).collect::<Vec<_>>().as_slice());
    let mut names = Vec::new();
    for group in &groups {
        let rest: Vec<Ellipse> = fixed
            .iter()
            .enumerate()
            .filter(|(i, _)| !group.contains(i))
            .map(|(_, (_, e))| *e)
            .collect();
        if explore(start, goal, &rest, &settings()).is_ok() {
            for &i in group {
                let name = format!("`{}`", fixed[i].0);
                if !names.contains(&name) {
                    names.push(name);
                }
            }
        }
    }
    names
}

/// Connected groups of ellipses that overlap (judged at 64 boundary points of each against
/// the other, and the centres), as sorted index lists.
fn overlap_groups(ellipses: &[&Ellipse]) -> Vec<Vec<usize>> {
    let n = ellipses.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let touches = |a: &Ellipse, b: &Ellipse| {
        b.value(&a.center) <= 1.0
            || (0..64).any(|k| {
                let q: Vector2<f64> =
                    a.boundary_point(k as f64 / 64.0 * std::f64::consts::TAU, 1.0);
                b.value(&q) <= 1.0
            })
    };
    for i in 0..n {
        for j in i + 1..n {
            if touches(ellipses[i], ellipses[j]) || touches(ellipses[j], ellipses[i]) {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                parent[a] = b;
            }
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in 0..n {
        let r = root(&mut parent, i);
        groups.entry(r).or_default().push(i);
    }
    groups.into_values().collect()
}
