//! The obstacles of one plan as the planner sees them: barrier ellipses per body ball and
//! horizon frame (`[ball][t][i]`; a single frame means static obstacles), borrowed from the
//! request and shared by every candidate, and the dense collision check every optimised plan
//! must pass.
//!
//! An obstacle may be covered by several ellipses: the barrier sums over ellipses and the
//! check fails on any of them, so a cover is simply more ellipses in the frame.

use super::barrier::BarrierEllipse;
use super::problem::BodyBall;
use crate::model::MotionModel;
use nalgebra::Vector2;

/// Sub-steps per horizon step for the dense obstacle check of a trajectory.
pub const CHECK_SUBSTEPS: usize = 8;

/// The barrier ellipses of one plan, `[ball][t][i]` for horizon steps `t = 0..K−1` (a single
/// frame `[ball][0]` for static obstacles; frames past the last repeat it). Empty: no
/// obstacles.
#[derive(Debug, Clone, Copy)]
pub struct Obstacles<'a> {
    frames: &'a [Vec<Vec<BarrierEllipse>>],
}

impl<'a> Obstacles<'a> {
    /// The obstacles given as frames `[ball][t][i]`.
    pub fn new(frames: &'a [Vec<Vec<BarrierEllipse>>]) -> Self {
        Self { frames }
    }

    /// No obstacles at all.
    pub fn none() -> Self {
        Self { frames: &[] }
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
                for s in 1..=CHECK_SUBSTEPS {
                    let cur = centre(xa, s as f64 / CHECK_SUBSTEPS as f64, xb, ball.offset);
                    if es.iter().any(|e| e.ellipse.segment_intersects(&prev, &cur)) {
                        return true;
                    }
                    prev = cur;
                }
            }
        }
        false
    }
}
