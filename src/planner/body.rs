//! The robot's body as the barrier sees it: balls along the body's long axis (after CHOMP).

/// A ball of the robot's body, centred at `p + Rot(θ)·(offset, 0)` (after CHOMP).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BodyBall {
    /// Offset along the body's long axis (m); 0 for a point robot.
    pub offset: f64,
    /// Radius (m); the barrier uses ellipses of polygons inflated by it.
    pub radius: f64,
}
