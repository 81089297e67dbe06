//! Arc-length resampling of homotopy paths.

use slap::planner::homotopy::resample;

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

#[test]
fn straight_polyline_with_uneven_vertices_is_equally_spaced() {
    let line = [[0.0, 0.0], [0.1, 0.2], [0.7, 1.4], [0.75, 1.5], [2.0, 4.0]];
    for steps in [1, 2, 7, 60] {
        let r = resample(&line, steps);
        assert_eq!(r.len(), steps + 1);
        assert_eq!(r[0], line[0]);
        assert_eq!(r[steps], line[4]);
        let h = dist(line[0], line[4]) / steps as f64;
        for w in r.windows(2) {
            assert!(
                (dist(w[0], w[1]) - h).abs() < 1e-9,
                "spacing {} vs {h}",
                dist(w[0], w[1])
            );
        }
    }
}

#[test]
fn bent_polyline_is_equally_spaced_in_arc_length() {
    // Length 4 + 3 = 7; with 14 steps the corner (arc length 4) is sample 8, so chords equal
    // arc lengths.
    let l = [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]];
    let r = resample(&l, 14);
    assert_eq!(r.len(), 15);
    assert_eq!(r[0], l[0]);
    assert_eq!(r[14], l[2]);
    for w in r.windows(2) {
        assert!((dist(w[0], w[1]) - 0.5).abs() < 1e-9);
    }
    assert!(dist(r[8], l[1]) < 1e-9);
    // Arc length of each sample along the polyline is i·7/steps for any number of steps.
    let steps = 9;
    let r = resample(&l, steps);
    for (i, p) in r.iter().enumerate() {
        let s = if p[1].abs() < 1e-12 { p[0] } else { 4.0 + p[1] };
        assert!(
            (s - 7.0 * i as f64 / steps as f64).abs() < 1e-9,
            "sample {i}: {p:?}"
        );
        assert!(
            p[1].abs() < 1e-12 || (p[0] - 4.0).abs() < 1e-12,
            "sample {i} off the polyline"
        );
    }
    assert_eq!(r[steps], l[2]);
}
