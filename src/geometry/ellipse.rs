//! Ellipse `{x : (x − c)ᵀ P (x − c) ≤ 1}` with its axis endpoints.

use nalgebra::{Matrix2, Vector2};

/// A filled ellipse `{x : (x − c)ᵀ P (x − c) ≤ 1}`, `P ≻ 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    /// Centre `c` (m).
    pub center: Vector2<f64>,
    /// Shape matrix `P` (1/m²), symmetric positive definite.
    pub p: Matrix2<f64>,
}

/// The endpoints of an ellipse's axes: major `ζ¹, ζ²` and minor `ξ¹, ξ²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axes {
    /// Major axis endpoints.
    pub zeta: [Vector2<f64>; 2],
    /// Minor axis endpoints.
    pub xi: [Vector2<f64>; 2],
    /// Semi-major length (m).
    pub semi_major: f64,
    /// Semi-minor length (m).
    pub semi_minor: f64,
}

impl Ellipse {
    /// Builds an ellipse; `p` is symmetrised.
    pub fn new(center: Vector2<f64>, p: Matrix2<f64>) -> Self {
        Self {
            center,
            p: (p + p.transpose()) * 0.5,
        }
    }

    /// `r(x) = (x − c)ᵀ P (x − c)`: below 1 inside, 1 on the boundary.
    pub fn value(&self, x: &Vector2<f64>) -> f64 {
        let d = x - self.center;
        d.dot(&(self.p * d))
    }

    /// Axis endpoints from the eigen-decomposition of `P` (semi-axes `1/√λ`).
    pub fn axes(&self) -> Axes {
        let eig = self.p.symmetric_eigen();
        // Smaller eigenvalue ↔ longer semi-axis.
        let (imaj, imin) = if eig.eigenvalues[0] <= eig.eigenvalues[1] {
            (0, 1)
        } else {
            (1, 0)
        };
        let a = 1.0 / eig.eigenvalues[imaj].sqrt();
        let b = 1.0 / eig.eigenvalues[imin].sqrt();
        let vmaj: Vector2<f64> = eig.eigenvectors.column(imaj).into();
        let vmin: Vector2<f64> = eig.eigenvectors.column(imin).into();
        Axes {
            zeta: [self.center + vmaj * a, self.center - vmaj * a],
            xi: [self.center + vmin * b, self.center - vmin * b],
            semi_major: a,
            semi_minor: b,
        }
    }

    /// The same ellipse scaled about its centre by `s` (semi-axes × `s`).
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            center: self.center,
            p: self.p / (s * s),
        }
    }

    /// Boundary point at parameter angle `phi` of the ellipse scaled by `s`.
    pub fn boundary_point(&self, phi: f64, s: f64) -> Vector2<f64> {
        let ax = self.axes();
        let u = (ax.zeta[0] - self.center) * s;
        let v = (ax.xi[0] - self.center) * s;
        self.center + u * phi.cos() + v * phi.sin()
    }

    /// The ellipse rotated by `alpha` about its centre and moved to `center`:
    /// `P' = Rot(α) P Rot(α)ᵀ` (SPEC §3, dynamic obstacles).
    pub fn moved(&self, center: Vector2<f64>, alpha: f64) -> Self {
        let (s, c) = alpha.sin_cos();
        let r = Matrix2::new(c, -s, s, c);
        Self::new(center, r * self.p * r.transpose())
    }

    /// Exact test: does the closed segment `a→b` meet the (closed) ellipse?
    ///
    /// `r(a + s(b − a))` is a quadratic in `s`; its minimum over `[0, 1]` is compared with 1.
    pub fn segment_intersects(&self, a: &Vector2<f64>, b: &Vector2<f64>) -> bool {
        self.segment_min_value(a, b) <= 1.0
    }

    /// Minimum of `r(x)` over the closed segment `a→b`.
    pub fn segment_min_value(&self, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
        let d = b - a;
        let e = a - self.center;
        let qa = d.dot(&(self.p * d));
        let qb = 2.0 * e.dot(&(self.p * d));
        let qc = e.dot(&(self.p * e));
        let s = if qa > 0.0 {
            (-qb / (2.0 * qa)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (qa * s * s + qb * s + qc).min(qc).min(qa + qb + qc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_of_axis_aligned_ellipse() {
        let e = Ellipse::new(
            Vector2::new(1.0, 2.0),
            Matrix2::new(1.0 / 4.0, 0.0, 0.0, 1.0),
        );
        let ax = e.axes();
        assert!((ax.semi_major - 2.0).abs() < 1e-12 && (ax.semi_minor - 1.0).abs() < 1e-12);
        for p in ax.zeta.iter().chain(ax.xi.iter()) {
            assert!((e.value(p) - 1.0).abs() < 1e-12);
        }
        assert!((ax.zeta[0] - ax.zeta[1]).norm() - 4.0 < 1e-12);
    }

    #[test]
    fn segment_test() {
        let e = Ellipse::new(Vector2::new(0.0, 0.0), Matrix2::identity());
        assert!(e.segment_intersects(&Vector2::new(-2.0, 0.5), &Vector2::new(2.0, 0.5)));
        assert!(!e.segment_intersects(&Vector2::new(-2.0, 1.5), &Vector2::new(2.0, 1.5)));
        assert!(!e.segment_intersects(&Vector2::new(2.0, 0.0), &Vector2::new(3.0, 0.0)));
        assert!(e.segment_intersects(&Vector2::new(0.2, 0.0), &Vector2::new(0.3, 0.0)));
    }

    #[test]
    fn rotation_conjugates() {
        let e = Ellipse::new(Vector2::new(0.0, 0.0), Matrix2::new(0.25, 0.0, 0.0, 1.0));
        let r = e.moved(Vector2::new(1.0, 1.0), std::f64::consts::FRAC_PI_2);
        // The major axis (along x) now points along y.
        assert!((r.value(&Vector2::new(1.0, 3.0)) - 1.0).abs() < 1e-12);
        assert!((r.value(&Vector2::new(2.0, 1.0)) - 1.0).abs() < 1e-12);
    }
}
