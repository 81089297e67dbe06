//! Obstacle geometry (SPEC §4): polygons, inflation, convex hull, MVEE, ellipse axes and
//! segment tests.
//!
//! The pipeline for one obstacle is [`Polygon::new`] (validation) → [`inflate`] (each vertex
//! becomes a circumscribed regular `k`-gon of radius `ρ/cos(π/k)`) → [`mvee`] (Khachiyan's
//! algorithm with Kumar–Yıldırım initialisation and Todd–Yıldırım away steps on the convex
//! hull, then an exact-enclosure rescale); [`obstacle_ellipse`] runs all three. The maths and
//! references are in `docs/geometry.md`. Coordinates are metres throughout.

mod cover;
mod decompose;
mod ellipse;
mod grid;
mod hull;
mod inflate;
mod mvee;
mod polygon;

pub use cover::{
    cover, Cover, CoverQuality, CoverSettings, DEFAULT_COVER_EXCESS, DEFAULT_COVER_MAX_ELLIPSES,
    DEFAULT_COVER_RATIO,
};
pub use decompose::{convex_pieces, is_convex, ring_area};
pub use ellipse::{Axes, Ellipse};
pub use grid::{GridObstacles, OccupancyGrid};
pub use hull::convex_hull;
pub use inflate::{inflate, DEFAULT_INFLATE_K, MIN_INFLATE_K};
pub use mvee::{mvee, obstacle_ellipse, MveeResult, DEFAULT_MVEE_TOL, MVEE_MAX_ITERATIONS};
pub(crate) use polygon::nearest_on_segment;
pub use polygon::Polygon;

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
        /// Affinely independent points found (the convex hull's vertex count, capped at
        /// `needed − 1`: 0 for no points, 1 for coincident points, 2 for collinear ones).
        got: usize,
    },
    /// A polygon with fewer than 3 vertices.
    #[error("obstacle `{obstacle}`: a polygon needs at least 3 vertices, got {got}")]
    TooFewVertices {
        /// Obstacle name.
        obstacle: String,
        /// Vertices given.
        got: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("obstacle `{obstacle}`: point {index} has a non-finite coordinate")]
    NonFinite {
        /// Obstacle name.
        obstacle: String,
        /// Index of the offending point in the input.
        index: usize,
    },
    /// Two consecutive polygon vertices coincide (vertex `index` equals vertex `index + 1`,
    /// cyclically).
    #[error("obstacle `{obstacle}`: vertex {index} equals the next vertex")]
    DuplicateVertex {
        /// Obstacle name.
        obstacle: String,
        /// Index of the first of the two equal vertices.
        index: usize,
    },
    /// All polygon vertices are collinear (to a relative tolerance of `1e-12`).
    #[error("obstacle `{obstacle}`: the polygon has zero area (collinear vertices)")]
    ZeroArea {
        /// Obstacle name.
        obstacle: String,
    },
    /// Two edges of a polygon meet other than at a shared vertex. Edge `i` runs from vertex
    /// `i` to vertex `i + 1` (cyclically); adjacent edges that fold back onto each other are
    /// reported too.
    #[error("obstacle `{obstacle}`: edges {} and {} intersect", edges.0, edges.1)]
    SelfIntersecting {
        /// Obstacle name.
        obstacle: String,
        /// The two offending edges.
        edges: (usize, usize),
    },
    /// Khachiyan's iteration hit its cap before reaching the tolerance.
    #[error(
        "obstacle `{obstacle}`: MVEE did not converge in {iterations} iterations \
         (optimality gap {gap:e} > tolerance {tol:e})"
    )]
    MveeNotConverged {
        /// Obstacle name.
        obstacle: String,
        /// Iterations run.
        iterations: usize,
        /// Todd–Yıldırım optimality gap `max(ε₊, ε₋)` reached.
        gap: f64,
        /// Requested tolerance.
        tol: f64,
    },
    /// A triangulation did not tile the region: the triangles' total area differs from the
    /// region's (a ring that is not simple, a hole outside the outer ring, overlapping holes).
    #[error(
        "obstacle `{obstacle}`: the triangulation covers {got} m² of a region of {expected} m² \
         (a ring that is not simple, or holes outside the outer ring or overlapping)"
    )]
    Triangulation {
        /// Obstacle name.
        obstacle: String,
        /// Area of the region, outer ring minus holes (m²).
        expected: f64,
        /// Total area of the triangles (m²).
        got: f64,
    },
    /// A numeric parameter is out of range (tolerance, inflation radius, `k`, transform).
    #[error("obstacle `{obstacle}`: parameter `{parameter}` = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Obstacle name.
        obstacle: String,
        /// Parameter name (`"tol"`, `"inflate_radius"`, `"inflate_k"`, …).
        parameter: &'static str,
        /// The value given.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
}
