//! The obstacles of one plan as the planner sees them: barrier ellipses per body ball and
//! horizon frame (`[ball][t][i]`; a single frame means static obstacles), borrowed from the
//! request and shared by every candidate, and the dense collision check every optimised plan
//! must pass.
//!
//! An obstacle may be covered by several ellipses: the barrier sums over ellipses and the
//! check fails on any of them, so a cover is simply more ellipses in the frame.

use super::barrier::BarrierEllipse;
use super::index::ObstacleIndex;
use super::problem::BodyBall;
use crate::model::MotionModel;
use nalgebra::Vector2;

/// Sub-steps per horizon step for the dense obstacle check of a trajectory.
pub const CHECK_SUBSTEPS: usize = 8;

/// The barrier ellipses of one plan, `[ball][t][i]` for horizon steps `t = 0..K−1` (a single
/// frame `[ball][0]` for static obstacles; frames past the last repeat it), with an optional
/// spatial index ([`ObstacleIndex`]) that lets the barrier and the check skip far ellipses.
/// Empty: no obstacles.
#[derive(Debug, Clone, Copy)]
pub struct Obstacles<'a> {
    frames: &'a [Vec<Vec<BarrierEllipse>>],
    index: Option<&'a ObstacleIndex>,
}

/// The ellipses a segment's barrier involves: all of a frame, or those a spatial index found
/// within reach (in index order).
#[derive(Debug, Clone)]
pub(crate) enum Near<'a> {
    /// Every ellipse of the frame, in order.
    All(std::slice::Iter<'a, BarrierEllipse>),
    /// The listed ellipses of the frame.
    Listed {
        frame: &'a [BarrierEllipse],
        ids: std::slice::Iter<'a, u32>,
    },
}

impl<'a> Iterator for Near<'a> {
    type Item = &'a BarrierEllipse;
    #[inline]
    fn next(&mut self) -> Option<&'a BarrierEllipse> {
        match self {
            Near::All(it) => it.next(),
            Near::Listed { frame, ids } => ids.next().and_then(|&i| frame.get(i as usize)),
        }
    }
}

impl<'a> Obstacles<'a> {
    /// The obstacles given as frames `[ball][t][i]`, without an index (every segment's
    /// barrier sums over every ellipse of its frame).
    pub fn new(frames: &'a [Vec<Vec<BarrierEllipse>>]) -> Self {
        Self {
            frames,
            index: None,
        }
    }

    /// The frames with their spatial index (built from these frames:
    /// [`ObstacleIndex::fits`] is checked when a problem is validated).
    pub fn indexed(frames: &'a [Vec<Vec<BarrierEllipse>>], index: &'a ObstacleIndex) -> Self {
        Self {
            frames,
            index: Some(index),
        }
    }

    /// No obstacles at all.
    pub fn none() -> Self {
        Self {
            frames: &[],
            index: None,
        }
    }

    /// The spatial index, if any.
    pub fn index(&self) -> Option<&'a ObstacleIndex> {
        self.index
    }

    /// The ellipses of frame `t` of `ball` whose barrier reaches the segment `a→b`: through
    /// the index when the barrier's reach is finite (ids into `scratch`), else all.
    pub(crate) fn near<'s>(
        &self,
        ball: usize,
        t: usize,
        a: &Vector2<f64>,
        b: &Vector2<f64>,
        scratch: &'s mut Vec<u32>,
    ) -> Near<'s>
    where
        'a: 's,
    {
        let frame = self.frame(ball, t);
        match self.index {
            Some(idx) if idx.near_segment(ball, t, a, b, scratch) => Near::Listed {
                frame,
                ids: scratch.iter(),
            },
            _ => Near::All(frame.iter()),
        }
    }

    /// Whether there are no frames (no obstacles).
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Number of body balls the frames are given for.
    pub fn balls(&self) -> usize {
        self.frames.len()
    }

    /// The frames as given.
    pub fn frames(&self) -> &'a [Vec<Vec<BarrierEllipse>>] {
        self.frames
    }

    /// The ellipses that ball `ball` sees at horizon step `t` (empty when there are none).
    pub fn frame(&self, ball: usize, t: usize) -> &'a [BarrierEllipse] {
        match self.frames.get(ball) {
            Some(frames) if !frames.is_empty() => &frames[t.min(frames.len() - 1)],
            _ => &[],
        }
    }

    /// Whether the body balls' centres, interpolated at [`CHECK_SUBSTEPS`] points per step
    /// along the flat trajectory `xs` (`(K + 1)·n_x` states), enter any barrier ellipse of the
    /// matching time frame (exact segment–ellipse tests between sub-samples).
    /// Allocation-free.
    ///
    /// The barrier is soft (SPEC §3): this is the hard check every optimised plan must pass,
    /// and the solvers use it to refuse steps that carry a collision-free iterate into an
    /// obstacle.
    pub fn trajectory_enters(
        &self,
        model: &dyn MotionModel,
        xs: &[f64],
        balls: &[BodyBall],
    ) -> bool {
        let nx = model.state_dim();
        let heading = model.heading_index();
        let steps = xs.len() / nx;
        let centre = |x: &[f64], a: f64, y: &[f64], off: f64| -> Vector2<f64> {
            let px = x[0] + a * (y[0] - x[0]);
            let py = x[1] + a * (y[1] - x[1]);
            match heading {
                Some(h) if off != 0.0 => {
                    let th = x[h] + a * crate::model::wrap_angle(y[h] - x[h]);
                    let (s, c) = th.sin_cos();
                    Vector2::new(px + c * off, py + s * off)
                }
                _ => Vector2::new(px, py),
            }
        };
        for (bi, ball) in balls.iter().enumerate() {
            if self.frames.get(bi).is_none_or(|f| f.is_empty()) {
                continue;
            }
            for t in 1..steps {
                let es = self.frame(bi, t - 1);
                let (xa, xb) = (&xs[(t - 1) * nx..t * nx], &xs[t * nx..(t + 1) * nx]);
                let mut prev = centre(xa, 0.0, xb, ball.offset);
                // Every sub-sample (and every chord between them) lies within `reach` of the
                // step's first centre: `‖c(a) − c(0)‖ ≤ a‖Δp‖ + a|offset|·|Δθ|`. A step whose
                // disk misses every ellipse's circumcircle (radius: the semi-major axis) cannot
                // enter one, and is passed without sub-sampling.
                let turn = match heading {
                    Some(h) if ball.offset != 0.0 => {
                        ball.offset.abs() * crate::model::wrap_angle(xb[h] - xa[h]).abs()
                    }
                    _ => 0.0,
                };
                let reach = (xb[0] - xa[0]).hypot(xb[1] - xa[1]) + turn;
                if !self.step_may_enter(bi, t - 1, es, &prev, reach) {
                    continue;
                }
                for s in 1..=CHECK_SUBSTEPS {
                    let cur = centre(xa, s as f64 / CHECK_SUBSTEPS as f64, xb, ball.offset);
                    let hit = |e: &BarrierEllipse| e.ellipse.segment_intersects(&prev, &cur);
                    let found = match self.index {
                        Some(idx) => idx
                            .any_near(bi, t - 1, &prev, &cur, |i| {
                                es.get(i as usize).is_some_and(hit)
                            })
                            .unwrap_or_else(|| es.iter().any(hit)),
                        None => es.iter().any(hit),
                    };
                    if found {
                        return true;
                    }
                    prev = cur;
                }
            }
        }
        false
    }

    /// Whether the disk of radius `reach` about `c` meets the circumcircle of an ellipse of
    /// `es` (frame `t` of `ball`), through the index when the frame has one: a conservative
    /// test (a relative slack of 1e-9 covers rounding), so `false` proves that no point of
    /// the disk is in an ellipse.
    fn step_may_enter(
        &self,
        ball: usize,
        t: usize,
        es: &[BarrierEllipse],
        c: &Vector2<f64>,
        reach: f64,
    ) -> bool {
        let near = |e: &BarrierEllipse| {
            (c - e.ellipse.center).norm() <= (reach + e.circumradius) * (1.0 + 1e-9) + 1e-12
        };
        let r = Vector2::new(reach, reach);
        match self.index {
            Some(idx) => idx
                .any_near(ball, t, &(c - r), &(c + r), |i| {
                    es.get(i as usize).is_some_and(near)
                })
                .unwrap_or_else(|| es.iter().any(near)),
            None => es.iter().any(near),
        }
    }
}

/// The centre `p + Rot(θ)·(offset, 0)` of body ball `ball` with the robot at state `x` (no
/// rotation for a model without heading).
pub(crate) fn ball_centre_at(model: &dyn MotionModel, x: &[f64], ball: &BodyBall) -> Vector2<f64> {
    let heading = model
        .heading_index()
        .map_or(0.0, |h| x.get(h).copied().unwrap_or(0.0));
    Vector2::new(x[0], x[1]) + nalgebra::Rotation2::new(heading) * Vector2::new(ball.offset, 0.0)
}

/// Whether a body ball of the robot at state `x` lies in (or on) one of the ellipses of the
/// first frame `frames[ball][0]` whose index `j` passes `counts`.
pub(crate) fn body_in_ellipses(
    model: &dyn MotionModel,
    x: &[f64],
    balls: &[BodyBall],
    frames: &[Vec<Vec<BarrierEllipse>>],
    counts: impl Fn(usize) -> bool,
) -> bool {
    balls.iter().zip(frames).any(|(ball, frames)| {
        let c = ball_centre_at(model, x, ball);
        frames
            .first()
            .into_iter()
            .flatten()
            .enumerate()
            .any(|(j, e)| counts(j) && e.ellipse.value(&c) <= 1.0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Ellipse;
    use crate::planner::derivatives::{
        stage_derivatives, stage_derivatives_with, StageDerivatives,
    };
    use crate::planner::fixtures::{models, sensor};
    use crate::planner::{
        evaluate, BarrierSettings, ObstacleIndex, PlanRequest, PlannerSettings, Workspace,
    };
    use nalgebra::{DMatrix, Matrix2};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `n` random ellipses in `[lo, hi]²`, moving and turning over `frames` frames.
    fn field(
        rng: &mut ChaCha8Rng,
        n: usize,
        lo: f64,
        hi: f64,
        frames: usize,
    ) -> Vec<Vec<BarrierEllipse>> {
        let base: Vec<(BarrierEllipse, [f64; 2], f64)> = (0..n)
            .map(|_| {
                let c = Vector2::new(rng.random_range(lo..hi), rng.random_range(lo..hi));
                let (a, b) = (rng.random_range(0.08..0.5), rng.random_range(0.08..0.5));
                let e = Ellipse::new(c, Matrix2::new(1.0 / (a * a), 0.0, 0.0, 1.0 / (b * b)));
                let be = BarrierEllipse::new(e.moved(c, rng.random_range(0.0..3.0)), 10);
                let v = [rng.random_range(-0.05..0.05), rng.random_range(-0.05..0.05)];
                (be, v, rng.random_range(-0.05..0.05))
            })
            .collect();
        (0..frames)
            .map(|t| {
                let t = t as f64;
                base.iter()
                    .map(|(be, v, w)| {
                        let c = [be.ellipse.center[0], be.ellipse.center[1]];
                        be.moved(c, [c[0] + v[0] * t, c[1] + v[1] * t], w * t)
                    })
                    .collect()
            })
            .collect()
    }

    /// The body: two offset balls on the mecanum base, a point on the point robot.
    fn body(mecanum: bool) -> Vec<BodyBall> {
        if mecanum {
            vec![
                BodyBall {
                    offset: 0.14,
                    radius: 0.2,
                },
                BodyBall {
                    offset: -0.14,
                    radius: 0.2,
                },
            ]
        } else {
            vec![BodyBall {
                offset: 0.0,
                radius: 0.0,
            }]
        }
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
    }

    /// Stage derivatives with a stale obstacle Hessian (the Newton solver's chord step): the
    /// value to the last bit and the gradient of a fresh evaluation at the new controls, the
    /// obstacle Hessian blocks of the old ones exactly, and the information term's Hessian of
    /// the new ones; on random instances of the point robot and the two-ball mecanum base.
    #[test]
    fn stale_stage_derivatives_keep_the_old_obstacle_hessian_and_nothing_else() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (holo, mec) = models();
        let (s2, s3) = (sensor(None), sensor(Some(2)));
        for case in 0..4 {
            let mecanum = case % 2 == 1;
            let (model, sens): (&dyn MotionModel, &dyn crate::model::Sensor) =
                if mecanum { (&mec, &s3) } else { (&holo, &s2) };
            let (nx, nu, k) = (model.state_dim(), model.control_dim(), 20);
            let balls = body(mecanum);
            let one = field(&mut rng, 30, -1.0, 6.0, 1);
            let frames: Vec<Vec<Vec<BarrierEllipse>>> = balls.iter().map(|_| one.clone()).collect();
            let (x0, goal, s0) = (vec![0.0; nx], [4.0, 3.5], DMatrix::identity(nx, nx) * 0.01);
            let scale = if mecanum { 5.0 } else { 0.6 };
            let u0: Vec<f64> = (0..k * nu)
                .map(|i| scale * (0.6 + 0.4 * ((i as f64) * 0.37 + case as f64).sin()))
                .collect();
            let u1: Vec<f64> = u0
                .iter()
                .map(|v| v + 0.05 * scale * rng.random_range(-1.0..1.0))
                .collect();
            let settings = PlannerSettings::new(nu);
            let req = PlanRequest {
                model,
                sensor: sens,
                dt: 0.5,
                horizon: k,
                x_hat: &x0,
                s0: &s0,
                goal: &goal,
                balls: &balls,
                obstacles: &frames,
                paths: &[],
            };
            let p = req.problem(&settings, None, &u0).expect("valid");
            let mut ws = Workspace::new(nx, nu, k);
            let [mut old, mut new, mut stale] = [0; 3].map(|_| StageDerivatives::new(nx, k));
            stage_derivatives(&p, &u0, &mut ws, &mut old);
            let fresh = stage_derivatives(&p, &u1, &mut ws, &mut new);
            let kept = stage_derivatives_with(&p, &u1, &mut ws, &mut stale, Some(&old), None);
            assert!(fresh.obstacle > 0.0, "case {case}: the barrier must act");
            assert_eq!(fresh.total.to_bits(), kept.total.to_bits(), "case {case}");
            let gmax = new.gx.iter().fold(0.0_f64, |a, g| a.max(g.abs()));
            for (a, b) in new.gx.iter().zip(&stale.gx) {
                assert!((a - b).abs() <= 1e-12 * gmax, "case {case}: {a} vs {b}");
            }
            assert_eq!(stale.ohxx, old.ohxx, "case {case}");
            assert_eq!(stale.hcross, old.hcross, "case {case}");
            assert_ne!(
                new.ohxx, old.ohxx,
                "case {case}: the step must move the Hessian"
            );
            let hmax = new.hxx.iter().fold(0.0_f64, |a, h| a.max(h.abs()));
            for i in 0..new.hxx.len() {
                let info_new = new.hxx[i] - new.ohxx[i];
                let info_stale = stale.hxx[i] - stale.ohxx[i];
                assert!(
                    (info_new - info_stale).abs() <= 1e-12 * hmax,
                    "case {case} {i}: {info_new} vs {info_stale}"
                );
            }
        }
    }

    /// Culled (through the index) and full barrier agree to 1e-9 relative in the cost, the
    /// gradient and the stage Hessians, and the dense check gives the same answer, on random
    /// instances: point robot and two-ball mecanum base, static and moving frames, with the
    /// reach finite (the index culls) and unbounded (it must not change anything).
    #[test]
    fn culled_and_full_barrier_agree_on_random_instances() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let (holo, mec) = models();
        let (s2, s3) = (sensor(None), sensor(Some(2)));
        let mut culled_somewhere = false;
        for case in 0..12 {
            let mecanum = case % 3 == 2;
            let (model, sens): (&dyn MotionModel, &dyn crate::model::Sensor) =
                if mecanum { (&mec, &s3) } else { (&holo, &s2) };
            let (nx, nu, k) = (model.state_dim(), model.control_dim(), 25);
            let frames_per_ball = if case % 2 == 0 { 1 } else { k };
            let n = [5, 40, 200][case % 3];
            let balls = body(mecanum);
            let one = field(&mut rng, n, -1.0, 6.0, frames_per_ball);
            let frames: Vec<Vec<Vec<BarrierEllipse>>> = balls.iter().map(|_| one.clone()).collect();
            let x0 = vec![0.0; nx];
            let goal = [4.0, 3.5];
            let s0 = DMatrix::identity(nx, nx) * 0.01;
            let u: Vec<f64> = (0..k * nu)
                .map(|i| {
                    let base = if mecanum { 5.0 } else { 0.6 };
                    base * (0.6 + 0.4 * ((i as f64) * 0.37 + case as f64).sin())
                })
                .collect();
            for reach in [Some(rng.random_range(0.5..2.0)), None] {
                let mut settings = PlannerSettings::new(nu);
                settings.barrier = BarrierSettings {
                    reach,
                    q: [1.0, 1.5, 2.0][case % 3],
                    ..BarrierSettings::default()
                };
                let req = PlanRequest {
                    model,
                    sensor: sens,
                    dt: 0.5,
                    horizon: k,
                    x_hat: &x0,
                    s0: &s0,
                    goal: &goal,
                    balls: &balls,
                    obstacles: &frames,
                    paths: &[],
                };
                let index = ObstacleIndex::new(&frames, &settings.barrier);
                let full = req.problem(&settings, None, &u).expect("valid");
                let culled = req.problem(&settings, Some(&index), &u).expect("valid");
                let mut ws = Workspace::new(nx, nu, k);
                let (mut gf, mut gc) = (vec![0.0; k * nu], vec![0.0; k * nu]);
                let cf = evaluate(&full, &u, &mut ws, Some(&mut gf));
                let enters_full = full.trajectory_enters_obstacle(&ws.xs);
                let cc = evaluate(&culled, &u, &mut ws, Some(&mut gc));
                let enters_culled = culled.trajectory_enters_obstacle(&ws.xs);
                assert!(cf.obstacle > 0.0, "case {case}: the barrier must act");
                assert!(
                    rel(cf.total, cc.total) <= 1e-9,
                    "case {case} {reach:?}: {cf:?} vs {cc:?}"
                );
                let gmax = gf.iter().fold(0.0_f64, |a, g| a.max(g.abs()));
                for (a, b) in gf.iter().zip(&gc) {
                    assert!(
                        (a - b).abs() <= 1e-9 * gmax,
                        "case {case} {reach:?}: {a} vs {b}"
                    );
                }
                assert_eq!(enters_full, enters_culled, "case {case} {reach:?}");
                let (mut df, mut dc) = (StageDerivatives::new(nx, k), StageDerivatives::new(nx, k));
                let tf = stage_derivatives(&full, &u, &mut ws, &mut df).total;
                let tc = stage_derivatives(&culled, &u, &mut ws, &mut dc).total;
                assert!(rel(tf, tc) <= 1e-9, "case {case}: {tf} vs {tc}");
                // The Newton line search takes a backtracking trial's merit from the cost
                // alone and the accepted iterate's from its stage derivatives: the two
                // totals must be the same to the last bit, culled or not.
                for (prob, t_derivatives) in [(&full, tf), (&culled, tc)] {
                    let value_only = evaluate(prob, &u, &mut ws, None).total;
                    assert_eq!(
                        value_only.to_bits(),
                        t_derivatives.to_bits(),
                        "case {case} {reach:?}: {value_only} vs {t_derivatives}"
                    );
                }
                let hmax = df.hxx.iter().fold(0.0_f64, |a, h| a.max(h.abs()));
                for (a, b) in df
                    .hxx
                    .iter()
                    .zip(&dc.hxx)
                    .chain(df.hcross.iter().zip(&dc.hcross))
                {
                    assert!((a - b).abs() <= 1e-9 * hmax, "case {case}: {a} vs {b}");
                }
                if reach.is_some() {
                    // The index left out ellipses for some segment.
                    let mut near = Vec::new();
                    evaluate(&full, &u, &mut ws, None);
                    culled_somewhere |= (1..=k).any(|t| {
                        let (a, b) = (&ws.xs[(t - 1) * nx..], &ws.xs[t * nx..]);
                        let (a, b) = (Vector2::new(a[0], a[1]), Vector2::new(b[0], b[1]));
                        index.near_segment(0, t - 1, &a, &b, &mut near) && near.len() < n
                    });
                } else {
                    assert_eq!(cf, cc, "case {case}: an unbounded reach must not cull");
                }
            }
        }
        assert!(culled_somewhere, "no instance exercised the culling");
    }

    /// The check with its per-step culling gives the answer of plain sub-sampling (every
    /// sub-segment against every ellipse), with and without the index, for a two-ball base
    /// that turns up to ±3 rad per step near moving ellipses, and for short steps whose disks
    /// only just reach an ellipse; both answers occur often.
    #[test]
    fn culling_steps_by_their_disk_never_changes_the_check() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (_, mec) = models();
        let balls = [
            BodyBall {
                offset: 0.3,
                radius: 0.2,
            },
            BodyBall {
                offset: -0.3,
                radius: 0.2,
            },
        ];
        let plain = |frames: &[Vec<Vec<BarrierEllipse>>], xs: &[f64]| {
            let steps = xs.len() / 3;
            balls.iter().zip(frames).any(|(ball, frames)| {
                (1..steps).any(|t| {
                    let es = &frames[(t - 1).min(frames.len() - 1)];
                    let (xa, xb) = (&xs[(t - 1) * 3..t * 3], &xs[t * 3..(t + 1) * 3]);
                    let centre = |a: f64| {
                        let th = xa[2] + a * crate::model::wrap_angle(xb[2] - xa[2]);
                        Vector2::new(
                            xa[0] + a * (xb[0] - xa[0]) + th.cos() * ball.offset,
                            xa[1] + a * (xb[1] - xa[1]) + th.sin() * ball.offset,
                        )
                    };
                    (1..=CHECK_SUBSTEPS).any(|s| {
                        let a = (s - 1) as f64 / CHECK_SUBSTEPS as f64;
                        let b = s as f64 / CHECK_SUBSTEPS as f64;
                        let (p, q) = (centre(a), centre(b));
                        es.iter().any(|e| e.ellipse.segment_intersects(&p, &q))
                    })
                })
            })
        };
        let (mut hits, mut misses) = (0, 0);
        for case in 0..3000 {
            let field_ = field(&mut rng, 1 + case % 40, 0.0, 4.0, 1 + case % 4);
            let frames = vec![field_.clone(), field_];
            let index = ObstacleIndex::new(&frames, &BarrierSettings::default());
            let mut xs = vec![
                rng.random_range(0.0..4.0),
                rng.random_range(0.0..4.0),
                rng.random_range(-3.0..3.0),
            ];
            // Short steps too: their disks are small, so the culling is tight.
            let (reach, turn) = [(0.4, 3.0), (0.05, 0.3), (0.01, 0.05)][case % 3];
            for t in 0..4 {
                let step = [
                    rng.random_range(-reach..reach),
                    rng.random_range(-reach..reach),
                    rng.random_range(-turn..turn),
                ];
                for k in 0..3 {
                    xs.push(xs[3 * t + k] + step[k]);
                }
            }
            let want = plain(&frames, &xs);
            let scan = Obstacles::new(&frames).trajectory_enters(&mec, &xs, &balls);
            let indexed = Obstacles::indexed(&frames, &index).trajectory_enters(&mec, &xs, &balls);
            assert_eq!(scan, want, "case {case}: {xs:?}");
            assert_eq!(indexed, want, "case {case}: {xs:?}");
            if want {
                hits += 1;
            } else {
                misses += 1;
            }
        }
        assert!(hits > 300 && misses > 300, "{hits} hits, {misses} misses");
    }

    /// On random trajectories through a dense field the indexed check agrees with the scan.
    #[test]
    fn indexed_and_scanned_collision_checks_agree() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let (model, _) = models();
        let frames = vec![field(&mut rng, 300, 0.0, 8.0, 1)];
        let index = ObstacleIndex::new(&frames, &BarrierSettings::default());
        let balls = [BodyBall {
            offset: 0.0,
            radius: 0.0,
        }];
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..300 {
            let mut xs = vec![rng.random_range(0.0..8.0), rng.random_range(0.0..8.0)];
            for t in 0..5 {
                let step = [rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3)];
                xs.push(xs[2 * t] + step[0]);
                xs.push(xs[2 * t + 1] + step[1]);
            }
            let full = Obstacles::new(&frames).trajectory_enters(&model, &xs, &balls);
            let culled = Obstacles::indexed(&frames, &index).trajectory_enters(&model, &xs, &balls);
            assert_eq!(full, culled, "{xs:?}");
            if full {
                hits += 1;
            } else {
                misses += 1;
            }
        }
        assert!(hits > 20 && misses > 20, "{hits} hits, {misses} misses");
    }
}
