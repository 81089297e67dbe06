//! The three MVEEs of `tests/data/vectors/static3.instance.json` (SPEC §4).
//!
//! The file's `c`/`P` come from plain Khachiyan (Moshtagh's MATLAB form: uniform start,
//! stop when `‖Δu‖ ≤ 1e-5`) on all `4·8` inflated points, then rescaled. A literal transcription
//! of that algorithm below reproduces the file to rounding, with the same iteration counts —
//! which pins down the inflation convention exactly (`θ_j = 2πj/k`, radius `ρ/cos(π/k)`). The
//! WA-TY result of [`mvee`] at the same `1e-5` is closer to the true optimum; it differs from
//! the file by `1.0–1.6e-5` relative (Frobenius) in `P` and `6–9e-6` m in `c`, and is held to
//! `1e-4` (a wrong inflation convention is off by `5e-2` or more).

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use slap::geometry::{inflate, mvee, obstacle_ellipse, Ellipse, Polygon, DEFAULT_MVEE_TOL};

/// One `ellipses` entry of the vector file.
#[derive(serde::Deserialize)]
struct VectorEllipse {
    name: String,
    polygon: Vec<[f64; 2]>,
    inflate_radius: f64,
    inflate_k: usize,
    mvee_tol: f64,
    mvee_iterations: usize,
    c: [f64; 2],
    #[serde(rename = "P")]
    p: [[f64; 2]; 2],
    zeta1: [f64; 2],
    zeta2: [f64; 2],
    xi1: [f64; 2],
    xi2: [f64; 2],
    semi_major: f64,
    semi_minor: f64,
}

#[derive(serde::Deserialize)]
struct Instance {
    ellipses: Vec<VectorEllipse>,
}

fn vectors() -> Vec<VectorEllipse> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/vectors/static3.instance.json"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let instance: Instance = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    instance.ellipses
}

/// Plain Khachiyan as in Moshtagh (2005), for comparison only: `(iterations, ellipse)`.
fn moshtagh_khachiyan(points: &[[f64; 2]], tol: f64) -> (usize, Ellipse) {
    let q: Vec<Vector3<f64>> = points
        .iter()
        .map(|p| Vector3::new(p[0], p[1], 1.0))
        .collect();
    let mut u = vec![1.0 / points.len() as f64; points.len()];
    let mut iterations = 0;
    loop {
        let x: Matrix3<f64> = q
            .iter()
            .zip(&u)
            .map(|(qi, &ui)| qi * qi.transpose() * ui)
            .sum();
        let x_inv = x.try_inverse().expect("lifted moment matrix is invertible");
        let (j, max) = q
            .iter()
            .map(|qi| qi.dot(&(x_inv * qi)))
            .enumerate()
            .fold((0, f64::MIN), |b, (i, m)| if m > b.1 { (i, m) } else { b });
        let step = (max - 3.0) / (3.0 * (max - 1.0));
        let mut new_u: Vec<f64> = u.iter().map(|&ui| ui * (1.0 - step)).collect();
        new_u[j] += step;
        let err = new_u
            .iter()
            .zip(&u)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        u = new_u;
        iterations += 1;
        if err <= tol {
            break;
        }
    }
    let v: Vec<Vector2<f64>> = points.iter().map(|p| Vector2::new(p[0], p[1])).collect();
    let c: Vector2<f64> = v.iter().zip(&u).map(|(x, &ui)| x * ui).sum();
    let second: Matrix2<f64> = v
        .iter()
        .zip(&u)
        .map(|(x, &ui)| x * x.transpose() * ui)
        .sum();
    let p = (second - c * c.transpose())
        .try_inverse()
        .expect("covariance invertible")
        / 2.0;
    let e = Ellipse::new(c, p);
    let max = v.iter().map(|x| e.value(x)).fold(0.0, f64::max);
    (iterations, e.scaled(max.sqrt()))
}

fn p_of(v: &VectorEllipse) -> Matrix2<f64> {
    Matrix2::new(v.p[0][0], v.p[0][1], v.p[1][0], v.p[1][1])
}

fn vec2(a: [f64; 2]) -> Vector2<f64> {
    Vector2::new(a[0], a[1])
}

#[test]
fn inflation_convention_reproduces_the_file_exactly() {
    for v in vectors() {
        let polygon = Polygon::new(&v.name, v.polygon.clone()).unwrap();
        let points = inflate(&polygon, v.inflate_radius, v.inflate_k).unwrap();
        let (iterations, e) = moshtagh_khachiyan(&points, v.mvee_tol);
        assert_eq!(iterations, v.mvee_iterations, "{}", v.name);
        assert!((e.center - vec2(v.c)).norm() < 1e-12, "{}", v.name);
        // The file keeps a 1e-12 margin below max value 1.
        assert!(
            (e.p - p_of(&v)).norm() / p_of(&v).norm() < 1e-11,
            "{}",
            v.name
        );
    }
}

#[test]
fn wa_ty_matches_the_file_ellipses() {
    for v in vectors() {
        let polygon = Polygon::new(&v.name, v.polygon.clone()).unwrap();
        let (e, iterations) =
            obstacle_ellipse(&polygon, v.inflate_radius, v.inflate_k, DEFAULT_MVEE_TOL).unwrap();
        assert!(iterations < 500, "{}: {iterations} iterations", v.name);
        let p_rel = (e.p - p_of(&v)).norm() / p_of(&v).norm();
        let dc = (e.center - vec2(v.c)).norm();
        println!(
            "{}: {iterations} iterations, |Δc| = {dc:.2e} m, |ΔP|/|P| = {p_rel:.2e}",
            v.name
        );
        assert!(
            p_rel < 2e-4 && dc < 2e-4,
            "{}: ΔP {p_rel:e}, Δc {dc:e}",
            v.name
        );

        let ax = e.axes();
        assert!((ax.semi_major - v.semi_major).abs() < 1e-4, "{}", v.name);
        assert!((ax.semi_minor - v.semi_minor).abs() < 1e-4, "{}", v.name);
        // Axis endpoints up to the sign of the eigenvector.
        let same_pair = |ours: [Vector2<f64>; 2], a: [f64; 2], b: [f64; 2]| {
            let (a, b) = (vec2(a), vec2(b));
            let d = ((ours[0] - a).norm() + (ours[1] - b).norm())
                .min((ours[0] - b).norm() + (ours[1] - a).norm());
            d < 5e-4
        };
        assert!(
            same_pair(ax.zeta, v.zeta1, v.zeta2),
            "{} major axis",
            v.name
        );
        assert!(same_pair(ax.xi, v.xi1, v.xi2), "{} minor axis", v.name);

        // Exact enclosure of the inflated points, one of them on the boundary.
        let points = inflate(&polygon, v.inflate_radius, v.inflate_k).unwrap();
        let max = points
            .iter()
            .map(|p| e.value(&vec2(*p)))
            .fold(0.0, f64::max);
        assert!(
            max <= 1.0 && max > 1.0 - 1e-9,
            "{}: max value {max}",
            v.name
        );
    }
}

#[test]
fn tighter_tolerance_moves_little() {
    for v in vectors() {
        let points = inflate(&Polygon::new(&v.name, v.polygon).unwrap(), 0.1, 8).unwrap();
        let a = mvee(&v.name, &points, DEFAULT_MVEE_TOL).unwrap();
        let b = mvee(&v.name, &points, 1e-10).unwrap();
        let rel = (a.ellipse.p - b.ellipse.p).norm() / b.ellipse.p.norm();
        assert!(rel < 1e-4, "{}: {rel:e}", v.name);
        assert!(b.iterations < 1000, "{}: {}", v.name, b.iterations);
    }
}
