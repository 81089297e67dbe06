//! Arc-length resampling of a polyline, used to turn a homotopy path into an initial control
//! sequence of `K` steps.

/// Resamples the polyline `points` into `steps + 1` points equally spaced in arc length.
///
/// Point `i` lies at arc length `L·i/steps` from the start (`L` the polyline's length), so the
/// first point is `points[0]` and the last is `points[points.len() − 1]`, both exactly.
/// Repeated vertices (zero-length segments) are harmless; a polyline of zero length gives
/// `steps + 1` copies of its start, the last replaced by its end.
///
/// Edge cases: an empty polyline gives an empty vector; `steps = 0` gives the single point
/// `points[0]`.
///
/// ```
/// use slap::planner::homotopy::resample;
/// let r = resample(&[[0.0, 0.0], [3.0, 0.0], [3.0, 1.0]], 4);
/// assert_eq!(r, vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [3.0, 1.0]]);
/// ```
pub fn resample(points: &[[f64; 2]], steps: usize) -> Vec<[f64; 2]> {
    let (Some(&first), Some(&last)) = (points.first(), points.last()) else {
        return Vec::new();
    };
    if steps == 0 {
        return vec![first];
    }
    let lengths: Vec<f64> = points
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .collect();
    let total: f64 = lengths.iter().sum();
    let mut out = Vec::with_capacity(steps + 1);
    out.push(first);
    // Walk the segments once: `segment` is the current segment, `before` the arc length at
    // its start.
    let mut segment = 0;
    let mut before = 0.0;
    for i in 1..steps {
        let target = total * i as f64 / steps as f64;
        while segment + 1 < lengths.len() && before + lengths[segment] < target {
            before += lengths[segment];
            segment += 1;
        }
        let point = match lengths.get(segment) {
            Some(&len) if len > 0.0 => {
                let s = ((target - before) / len).clamp(0.0, 1.0);
                let (a, b) = (points[segment], points[segment + 1]);
                [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
            }
            _ => points[segment],
        };
        out.push(point);
    }
    out.push(last);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_inputs() {
        assert!(resample(&[], 5).is_empty());
        assert_eq!(resample(&[[1.0, 2.0], [3.0, 4.0]], 0), vec![[1.0, 2.0]]);
        assert_eq!(resample(&[[1.0, 2.0]], 3), vec![[1.0, 2.0]; 4]);
        let r = resample(&[[0.0, 0.0], [0.0, 0.0], [2.0, 0.0], [2.0, 0.0]], 2);
        assert_eq!(r, vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]);
    }
}
