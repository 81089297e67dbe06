//! The homotopy invariant: the per-obstacle vector of winding angles.
//!
//! For a polyline `p_0 … p_n` and an obstacle with centre `c`, the winding angle is
//!
//! ```text
//! w(c) = Σ_{k=1}^{n} Δarg_k,   Δarg_k = atan2((p_{k−1} − c) × (p_k − c), (p_{k−1} − c)·(p_k − c)) ∈ (−π, π]
//! ```
//!
//! the signed angle swept by the path as seen from `c`. A straight segment that does not pass
//! through `c` sweeps less than π, so the sum is the exact winding of the continuous polyline,
//! not an approximation. For two paths with the same endpoints the difference of their
//! winding angles about `c` is `2π` times the winding number of the closed loop formed by one
//! path and the other reversed: equal for paths in the same class, a non-zero multiple of `2π`
//! for paths on different sides of the obstacle. This is the per-obstacle form of the
//! H-signature of Bhattacharya, Kumar and Likhachev (2010, 2012); see `docs/homotopy.md`.

use std::f64::consts::PI;

/// Default tolerance (rad) of [`same_class`]: far below the `2π` gap between classes and far
/// above floating-point noise.
pub const DEFAULT_SIGNATURE_TOLERANCE: f64 = 1.0;

/// Winding angle (rad) of the polyline `points` about each ellipse centre in `centres`.
///
/// Returns one angle per centre, `0` for every centre when the polyline has fewer than two
/// points. A segment that passes exactly through a centre contributes `π` (the wrap of
/// `atan2(0, negative)`); collision-free paths never do, since a centre lies inside its
/// ellipse.
pub fn winding_angles(points: &[[f64; 2]], centres: &[[f64; 2]]) -> Vec<f64> {
    centres
        .iter()
        .map(|c| {
            points
                .windows(2)
                .map(|w| {
                    let (ax, ay) = (w[0][0] - c[0], w[0][1] - c[1]);
                    let (bx, by) = (w[1][0] - c[0], w[1][1] - c[1]);
                    let angle = (ax * by - ay * bx).atan2(ax * bx + ay * by);
                    // atan2 returns [−π, π]; map −π to π so Δarg ∈ (−π, π].
                    if angle <= -PI {
                        PI
                    } else {
                        angle
                    }
                })
                .sum()
        })
        .collect()
}

/// Are two winding-angle vectors the same class? True when they have the same length and
/// every component differs by less than `tolerance` (rad).
///
/// Paths in one class have equal winding angles (up to rounding); paths in different classes
/// differ by a non-zero multiple of `2π` in at least one component, so any `tolerance` in
/// `(0, π)` separates them; [`DEFAULT_SIGNATURE_TOLERANCE`] is 1 rad.
pub fn same_class(a: &[f64], b: &[f64], tolerance: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < tolerance)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_and_half_turns() {
        let c = [[0.0, 0.0]];
        let quarter = winding_angles(&[[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], &c);
        assert!((quarter[0] - PI / 2.0).abs() < 1e-12);
        let over = winding_angles(&[[-1.0, 0.0], [-1.0, 1.0], [1.0, 1.0], [1.0, 0.0]], &c);
        let under = winding_angles(&[[-1.0, 0.0], [-1.0, -1.0], [1.0, -1.0], [1.0, 0.0]], &c);
        assert!((over[0] + PI).abs() < 1e-12 && (under[0] - PI).abs() < 1e-12);
        assert!(!same_class(&over, &under, DEFAULT_SIGNATURE_TOLERANCE));
        assert!(same_class(&over, &over, DEFAULT_SIGNATURE_TOLERANCE));
        assert!(!same_class(&over, &[], DEFAULT_SIGNATURE_TOLERANCE));
    }

    #[test]
    fn full_loop_sweeps_two_pi() {
        let square = [
            [1.0, -1.0],
            [1.0, 1.0],
            [-1.0, 1.0],
            [-1.0, -1.0],
            [1.0, -1.0],
        ];
        let w = winding_angles(&square, &[[0.0, 0.0], [5.0, 0.0]]);
        assert!((w[0] - 2.0 * PI).abs() < 1e-12);
        assert!(w[1].abs() < 1e-12);
    }
}
