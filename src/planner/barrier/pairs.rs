//! The segment barrier with two midpoint samples at a time, one in each lane of [`f64x2`].
//!
//! [`super::segment_cost`] and [`super::segment_hessian`] evaluate `Φ` at the `n_s` samples
//! `y_s = x_a + τ_s (x_b − x_a)` of a segment. Sample by sample, the per-ellipse and per-axis
//! work around the axis sums (the line coordinates, the exponential term's `P d`, the
//! rotation of the gradient and Hessian back to the world frame) is scalar, and the axis sums
//! of one sample fill the two lanes with even and odd points. Here the two lanes hold two
//! samples instead: that work runs on both at once, and each sample keeps its even and odd
//! points in two separate sums, added in the same order as [`super::lane_sums`]. Every lane
//! performs the IEEE operations of the one-sample code in the same order, so the values are
//! the same to the last bit (`tests::the_sample_pairs_give_the_one_sample_values_to_the_bit`),
//! and the shipped scenarios' runs do not change.
//!
//! Only the paper's unbounded reach takes this path: the windowed terms of a finite reach
//! skip most points with a branch per point and lane, which two lanes of different samples
//! cannot share.

use super::{AxisLine, BarrierEllipse, BarrierSettings, SegmentDerivatives, EXP_ZERO};
use nalgebra::{Matrix2, Vector2};
use wide::f64x2;

/// The sums of one axis line's points for both samples, even points and odd points apart
/// (point `k` to `even` when `k` is even; an odd count's last point to `even` as well), then
/// `even + odd`: per lane, the order of [`super::lane_sums`].
#[inline(always)]
fn point_sums<const M: usize>(offsets: &[f64], term: impl Fn(f64x2) -> [f64x2; M]) -> [f64x2; M] {
    let mut even = [f64x2::splat(0.0); M];
    let mut odd = [f64x2::splat(0.0); M];
    let chunks = offsets.chunks_exact(2);
    let rest = chunks.remainder();
    for c in chunks {
        for (a, v) in even.iter_mut().zip(term(f64x2::splat(c[0]))) {
            *a += v;
        }
        for (a, v) in odd.iter_mut().zip(term(f64x2::splat(c[1]))) {
            *a += v;
        }
    }
    for c in rest {
        for (a, v) in even.iter_mut().zip(term(f64x2::splat(*c))) {
            *a += v;
        }
    }
    let mut out = even;
    for (o, v) in out.iter_mut().zip(odd) {
        *o += v;
    }
    out
}

/// Both samples in a line's frame: `(t, d)` as [`AxisLine::coords`].
#[inline(always)]
fn coords(line: &AxisLine, px: f64x2, py: f64x2) -> (f64x2, f64x2) {
    let vx = px - f64x2::splat(line.origin[0]);
    let vy = py - f64x2::splat(line.origin[1]);
    let (ex, ey) = (f64x2::splat(line.dir[0]), f64x2::splat(line.dir[1]));
    (vx * ex + vy * ey, vy * ex - vx * ey)
}

/// [`AxisLine::grad_to_world`] for both samples.
#[inline(always)]
fn grad_to_world(line: &AxisLine, gt: f64x2, gd: f64x2) -> [f64x2; 2] {
    let (ex, ey) = (f64x2::splat(line.dir[0]), f64x2::splat(line.dir[1]));
    [gt * ex - gd * ey, gt * ey + gd * ex]
}

/// [`AxisLine::hessian_to_world`] for both samples: `[h_xx, h_yy, h_xy]`.
#[inline(always)]
fn hessian_to_world(line: &AxisLine, htt: f64x2, hdd: f64x2, htd: f64x2) -> [f64x2; 3] {
    let (ex, ey) = (line.dir[0], line.dir[1]);
    let (exx, eyy, exy) = (ex * ex, ey * ey, ex * ey);
    let (exx, eyy, exy, emd) = (
        f64x2::splat(exx),
        f64x2::splat(eyy),
        f64x2::splat(exy),
        f64x2::splat(exx - eyy),
    );
    let two = f64x2::splat(2.0);
    [
        htt * exx + hdd * eyy - two * htd * exy,
        htt * eyy + hdd * exx + two * htd * exy,
        (htt - hdd) * exy + htd * emd,
    ]
}

/// Per lane, the exponential term's factors at one ellipse: whether the term counts
/// (`r^q` below [`EXP_ZERO`]), `e = exp(−r^q)`, and `r`, `r^q`.
#[inline(always)]
fn exp_terms(r: [f64; 2], q: f64) -> [(bool, f64, f64, f64); 2] {
    r.map(|r| {
        let r = r.max(0.0);
        let rq = if q == 2.0 { r * r } else { r.powf(q) };
        if rq < EXP_ZERO {
            (true, (-rq).exp(), r, rq)
        } else {
            (false, 0.0, r, rq)
        }
    })
}

/// `d = y − c` and `P d` for both samples, and `dᵀ P d` (before the clamp at 0).
#[inline(always)]
fn offset(be: &BarrierEllipse, px: f64x2, py: f64x2) -> (f64x2, f64x2, f64x2, f64x2, [f64; 2]) {
    let p = &be.ellipse.p;
    let dx = px - f64x2::splat(be.ellipse.center[0]);
    let dy = py - f64x2::splat(be.ellipse.center[1]);
    let pdx = f64x2::splat(p[(0, 0)]) * dx + f64x2::splat(p[(0, 1)]) * dy;
    let pdy = f64x2::splat(p[(1, 0)]) * dx + f64x2::splat(p[(1, 1)]) * dy;
    let dot = dx * pdx + dy * pdy;
    (dx, dy, pdx, pdy, dot.to_array())
}

/// `Φ` and, with `want_grad`, `∇Φ` at both samples: [`super::phi`] lane by lane
/// (`[value, g_x, g_y]`, each times `M`).
#[inline(always)]
fn phi_pair<'e>(
    px: f64x2,
    py: f64x2,
    ellipses: impl IntoIterator<Item = &'e BarrierEllipse>,
    s: &BarrierSettings,
    want_grad: bool,
) -> [f64x2; 3] {
    let zero = f64x2::splat(0.0);
    let (one, w) = (f64x2::splat(1.0), s.axis_weight);
    let (mut val, mut gx, mut gy) = (zero, zero, zero);
    for be in ellipses {
        let (_, _, pdx, pdy, dot) = offset(be, px, py);
        let ex = exp_terms(dot, s.q);
        val += f64x2::new(ex.map(|(on, e, ..)| if on { e } else { 0.0 }));
        if want_grad {
            // d/dy exp(−r^q) = −exp(−r^q)·q·r^{q−1}·2Pd, as `phi` forms it.
            let k = f64x2::new(ex.map(|(on, e, r, rq)| {
                if on && r > 0.0 {
                    2.0 * e * s.q * rq / r
                } else {
                    0.0
                }
            }));
            gx -= pdx * k;
            gy -= pdy * k;
        }
        // The lines' sums first, then into the ellipse's total, as `axis_terms` forms them.
        let mut axis = [zero; 3];
        for line in &be.lines {
            let (t, d) = coords(line, px, py);
            let d2 = d * d;
            if want_grad {
                let [s0, s1, s2] = point_sums(&line.offsets, |c| {
                    let u = t - c;
                    let inv = one / (u * u + d2);
                    let i2 = inv * inv;
                    [inv, u * i2, i2]
                });
                let m2w = f64x2::splat(-2.0 * w);
                let [lx, ly] = grad_to_world(line, m2w * s1, m2w * d * s2);
                axis[0] += f64x2::splat(w) * s0;
                axis[1] += lx;
                axis[2] += ly;
            } else {
                let [s0] = point_sums(&line.offsets, |c| {
                    let u = t - c;
                    [one / (u * u + d2)]
                });
                axis[0] += f64x2::splat(w) * s0;
            }
        }
        val += axis[0];
        if want_grad {
            gx += axis[1];
            gy += axis[2];
        }
    }
    let m = f64x2::splat(s.weight);
    [val * m, gx * m, gy * m]
}

/// `Φ`, `∇Φ` and `∇²Φ` at both samples: [`super::phi_hessian`] lane by lane,
/// `[value, g_x, g_y, H_xx, H_xy, H_yx, H_yy]`, each times `M`.
#[inline(always)]
fn phi_hessian_pair<'e>(
    px: f64x2,
    py: f64x2,
    ellipses: impl IntoIterator<Item = &'e BarrierEllipse>,
    s: &BarrierSettings,
) -> [f64x2; 7] {
    let zero = f64x2::splat(0.0);
    let (one, w) = (f64x2::splat(1.0), s.axis_weight);
    let (w2, w6, w8) = (
        f64x2::splat(2.0 * w),
        f64x2::splat(6.0 * w),
        f64x2::splat(8.0 * w),
    );
    let mw2 = f64x2::splat(-(2.0 * w));
    let mut acc = [zero; 7];
    let (qq, qq1) = (s.q * s.q, s.q * (s.q - 1.0));
    for be in ellipses {
        let (_, _, pdx, pdy, dot) = offset(be, px, py);
        let ex = exp_terms(dot, s.q);
        if ex.iter().any(|e| e.0) {
            acc[0] += f64x2::new(ex.map(|(on, e, ..)| if on { e } else { 0.0 }));
            // 2φ' and 4φ'' (0 where the term does not count, or φ'' is not formed at r = 0).
            let k1 = f64x2::new(ex.map(|(on, e, r, rq)| {
                let phi1 = if r > 0.0 {
                    -s.q * rq / r * e
                } else if s.q == 1.0 {
                    -e
                } else {
                    0.0
                };
                if on {
                    2.0 * phi1
                } else {
                    0.0
                }
            }));
            let k2 = f64x2::new(ex.map(|(on, e, r, rq)| {
                if on && r > 0.0 {
                    4.0 * (e * (qq * rq * rq - qq1 * rq) / (r * r))
                } else {
                    0.0
                }
            }));
            let p = &be.ellipse.p;
            acc[1] += pdx * k1;
            acc[2] += pdy * k1;
            // hl += 2φ'·P, then hl += 4φ''·(Pd)(Pd)ᵀ: two additions per entry, as in
            // `phi_hessian`.
            acc[3] += f64x2::splat(p[(0, 0)]) * k1;
            acc[4] += f64x2::splat(p[(0, 1)]) * k1;
            acc[5] += f64x2::splat(p[(1, 0)]) * k1;
            acc[6] += f64x2::splat(p[(1, 1)]) * k1;
            acc[3] += pdx * pdx * k2;
            acc[4] += pdx * pdy * k2;
            acc[5] += pdy * pdx * k2;
            acc[6] += pdy * pdy * k2;
        }
        let mut axis = [zero; 6];
        for line in &be.lines {
            let (t, d) = coords(line, px, py);
            let d2 = d * d;
            let [s0, s2, s3, s1, s4] = point_sums(&line.offsets, |c| {
                let u = t - c;
                let i = one / (u * u + d2);
                let i2 = i * i;
                let i3 = i2 * i;
                [i, i2, i3, u * i2, u * i3]
            });
            let [lx, ly] = grad_to_world(line, mw2 * s1, mw2 * d * s2);
            let w8d2s3 = w8 * d2 * s3;
            let [hxx, hyy, hxy] =
                hessian_to_world(line, w6 * s2 - w8d2s3, w8d2s3 - w2 * s2, w8 * d * s4);
            for (o, v) in axis
                .iter_mut()
                .zip([f64x2::splat(w) * s0, lx, ly, hxx, hyy, hxy])
            {
                *o += v;
            }
        }
        if !be.lines.is_empty() {
            let [v, lx, ly, hxx, hyy, hxy] = axis;
            acc[0] += v;
            acc[1] += lx;
            acc[2] += ly;
            acc[3] += hxx;
            acc[6] += hyy;
            acc[4] += hxy;
            acc[5] += hxy;
        }
    }
    let m = f64x2::splat(s.weight);
    acc.map(|a| a * m)
}

/// The `n_s` midpoint samples `y_s = x_a + τ_s δ`, `τ_s = (s + ½)/n_s`, two by two: lane 1
/// of an odd count's last pair repeats lane 0 (`valid` is 1 then).
#[inline(always)]
fn sample_pairs(
    xa: Vector2<f64>,
    delta: Vector2<f64>,
    ns: usize,
) -> impl Iterator<Item = ([f64; 2], f64x2, f64x2, usize)> {
    let nsf = ns as f64;
    (0..ns).step_by(2).map(move |k| {
        let tau = |k: usize| (k as f64 + 0.5) / nsf;
        let t0 = tau(k);
        let (t1, valid) = if k + 1 < ns { (tau(k + 1), 2) } else { (t0, 1) };
        let at = |t: f64| xa + delta * t;
        let (y0, y1) = (at(t0), at(t1));
        (
            [t0, t1],
            f64x2::new([y0[0], y1[0]]),
            f64x2::new([y0[1], y1[1]]),
            valid,
        )
    })
}

/// [`super::segment_cost`] with the samples in pairs; the same value and gradients to the
/// last bit.
pub(super) fn segment_cost<'e, I>(
    xa: &Vector2<f64>,
    xb: &Vector2<f64>,
    ellipses: I,
    s: &BarrierSettings,
    grads: Option<(&mut Vector2<f64>, &mut Vector2<f64>)>,
) -> f64
where
    I: IntoIterator<Item = &'e BarrierEllipse> + Clone,
{
    let delta = xb - xa;
    let ell = (delta.norm_squared() + s.eps * s.eps).sqrt();
    let ns = s.line_samples.max(1);
    let w = ell / ns as f64;
    let want_grad = grads.is_some();
    let mut sum_phi = 0.0;
    let (mut sa, mut sb) = (Vector2::zeros(), Vector2::zeros());
    for (taus, px, py, valid) in sample_pairs(*xa, delta, ns) {
        let [v, gx, gy] = phi_pair(px, py, ellipses.clone(), s, want_grad);
        let (v, gx, gy) = (v.to_array(), gx.to_array(), gy.to_array());
        for j in 0..valid {
            sum_phi += v[j];
            if want_grad {
                // `phi` adds its gradient into a zero vector.
                let gp = Vector2::new(0.0 + gx[j], 0.0 + gy[j]);
                sa += gp * (1.0 - taus[j]);
                sb += gp * taus[j];
            }
        }
    }
    if let Some((ga, gb)) = grads {
        // ∂ℓ/∂x_b = Δ/ℓ = −∂ℓ/∂x_a
        let dl = delta / ell * (sum_phi / ns as f64);
        *ga += sa * w - dl;
        *gb += sb * w + dl;
    }
    w * sum_phi
}

/// [`super::segment_hessian`] with the samples in pairs; the same value and derivatives to
/// the last bit.
pub(super) fn segment_hessian<'e, I>(
    xa: &Vector2<f64>,
    xb: &Vector2<f64>,
    ellipses: I,
    s: &BarrierSettings,
) -> (f64, SegmentDerivatives)
where
    I: IntoIterator<Item = &'e BarrierEllipse> + Clone,
{
    let delta = xb - xa;
    let ell = (delta.norm_squared() + s.eps * s.eps).sqrt();
    let ns = s.line_samples.max(1);
    let nsf = ns as f64;
    let mut sum = 0.0;
    let (mut ga, mut gb) = (Vector2::zeros(), Vector2::zeros());
    let (mut haa, mut hab, mut hbb) = (Matrix2::zeros(), Matrix2::zeros(), Matrix2::zeros());
    for (taus, px, py, valid) in sample_pairs(*xa, delta, ns) {
        let lanes = phi_hessian_pair(px, py, ellipses.clone(), s).map(|a| a.to_array());
        for (j, &tau) in taus.iter().enumerate().take(valid) {
            let [v, gx, gy, hxx, hxy, hyx, hyy] = lanes.map(|a| a[j]);
            // `phi_hessian` adds its gradient and Hessian into zeros.
            let g = Vector2::new(0.0 + gx, 0.0 + gy);
            let h = Matrix2::new(0.0 + hxx, 0.0 + hxy, 0.0 + hyx, 0.0 + hyy);
            sum += v;
            ga += g * (1.0 - tau);
            gb += g * tau;
            haa += h * ((1.0 - tau) * (1.0 - tau));
            hab += h * (tau * (1.0 - tau));
            hbb += h * (tau * tau);
        }
    }
    let mut out = SegmentDerivatives::default();
    let dir = delta / ell;
    let m = (Matrix2::identity() - dir * dir.transpose()) / ell;
    let w = ell / nsf;
    let sn = sum / nsf;
    out.ga = ga * w - dir * sn;
    out.gb = gb * w + dir * sn;
    out.haa = (haa * ell - dir * ga.transpose() - ga * dir.transpose() + m * sum) / nsf;
    out.hab = (hab * ell - dir * gb.transpose() + ga * dir.transpose() - m * sum) / nsf;
    out.hbb = (hbb * ell + dir * gb.transpose() + gb * dir.transpose() + m * sum) / nsf;
    (w * sum, out)
}

#[cfg(test)]
mod tests {
    use super::super::{segment_cost_by_sample, segment_hessian_by_sample};
    use super::*;
    use crate::geometry::Ellipse;

    /// An ellipse with centre `c`, semi-axes `a`, `b` and the major axis at `angle`.
    fn ellipse(c: [f64; 2], a: f64, b: f64, angle: f64, m: usize) -> BarrierEllipse {
        let (sn, cs) = angle.sin_cos();
        let r = Matrix2::new(cs, -sn, sn, cs);
        let p = r * Matrix2::new(1.0 / (a * a), 0.0, 0.0, 1.0 / (b * b)) * r.transpose();
        BarrierEllipse::new(Ellipse::new(Vector2::new(c[0], c[1]), p), m)
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    fn flat(d: &SegmentDerivatives) -> Vec<f64> {
        let mut v = vec![d.ga[0], d.ga[1], d.gb[0], d.gb[1]];
        for m in [&d.haa, &d.hab, &d.hbb] {
            v.extend(m.iter());
        }
        v
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5a17),
            failure_persistence: None,
            cases: 400,
            ..proptest::test_runner::Config::default()
        })]
        /// Both lanes of every pair perform the one-sample code's operations in its order:
        /// value, gradients and Hessian blocks agree to the last bit, for odd and even sample
        /// and point counts, every exponent, segments through, beside and far from the
        /// ellipses, and samples at a centre (`r = 0`).
        #[test]
        fn the_sample_pairs_give_the_one_sample_values_to_the_bit(
            shapes in proptest::collection::vec(
                ((-3.0..3.0f64, -3.0..3.0f64), 0.05..2.0f64, 0.05..2.0f64, -3.2..3.2f64),
                1..5,
            ),
            m in 0usize..12,
            q in proptest::sample::select(vec![1.0, 1.5, 2.0, 3.0]),
            ns in 1usize..7,
            a in (-4.0..4.0f64, -4.0..4.0f64),
            b in (-4.0..4.0f64, -4.0..4.0f64),
            at_centre in proptest::bool::ANY,
        ) {
            let es: Vec<_> = shapes
                .iter()
                .map(|&((x, y), ra, rb, th)| ellipse([x, y], ra, rb, th, m))
                .collect();
            let s = BarrierSettings { q, line_samples: ns, weight: 3.0, axis_weight: 0.01, ..BarrierSettings::default() };
            let mut xa = Vector2::new(a.0, a.1);
            let mut xb = Vector2::new(b.0, b.1);
            if at_centre {
                // The only sample (n_s = 1) or the middle ones sit on the first centre.
                let c = es[0].ellipse.center;
                xa = c - (xb - xa) * 0.5;
                xb = xa + (c - xa) * 2.0;
            }
            proptest::prop_assume!(es.iter().all(|e| e.axis_points().iter().all(|p| (p - xa).norm() > 1e-3 && (p - xb).norm() > 1e-3)));
            let (v1, d1) = segment_hessian(&xa, &xb, &es, &s);
            let (v0, d0) = segment_hessian_by_sample(&xa, &xb, &es, &s);
            proptest::prop_assert_eq!(v1.to_bits(), v0.to_bits());
            proptest::prop_assert_eq!(bits(&flat(&d1)), bits(&flat(&d0)));
            let (mut ga1, mut gb1, mut ga0, mut gb0) = (Vector2::zeros(), Vector2::zeros(), Vector2::zeros(), Vector2::zeros());
            let c1 = segment_cost(&xa, &xb, &es, &s, Some((&mut ga1, &mut gb1)));
            let c0 = segment_cost_by_sample(&xa, &xb, &es, &s, Some((&mut ga0, &mut gb0)));
            proptest::prop_assert_eq!(c1.to_bits(), c0.to_bits());
            proptest::prop_assert_eq!(bits(&[ga1[0], ga1[1], gb1[0], gb1[1]]), bits(&[ga0[0], ga0[1], gb0[0], gb0[1]]));
            let (c1, c0) = (segment_cost(&xa, &xb, &es, &s, None), segment_cost_by_sample(&xa, &xb, &es, &s, None));
            proptest::prop_assert_eq!(c1.to_bits(), c0.to_bits());
            proptest::prop_assert_eq!(v1.to_bits(), c1.to_bits());
        }
    }
}
