//! Obstacle geometry (SPEC §4): MVEE, polygon inflation, ellipse axes, segment tests.

mod ellipse;

pub use ellipse::{Axes, Ellipse};

/// Degenerate or invalid obstacle geometry; every variant names the obstacle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// Too few affinely independent points for an ellipse.
    #[error(
        "obstacle `{obstacle}`: needs at least {needed} affinely independent points, got {got}"
    )]
    Degenerate {
        /// Obstacle name.
        obstacle: String,
        /// Points needed (`n + 1`).
        needed: usize,
        /// Points given (after removing duplicates).
        got: usize,
    },
}
