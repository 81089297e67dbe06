//! The segment barrier with several midpoint samples at a time, one in each SIMD lane.
//!
//! [`super::segment_cost`] and [`super::segment_hessian`] evaluate `Φ` at the `n_s` samples
//! `y_s = x_a + τ_s (x_b − x_a)` of a segment. Sample by sample, the per-ellipse and per-axis
//! work around the axis sums (the line coordinates, the exponential term's `P d`, the
//! rotation of the gradient and Hessian back to the world frame) is scalar, and the axis sums
//! of one sample fill two lanes with even and odd points. Here the lanes hold samples
//! instead: two ([`f64x2`], SSE2 or NEON), or four ([`Y4`], one AVX register, where
//! [`super::with_widest_lanes`] finds AVX2). All that work runs on every sample of the group
//! at once, and each sample keeps its even and odd points in two separate sums, added in the
//! same order as [`super::lane_sums`]. Every lane performs the IEEE operations of the
//! one-sample code in the same order, so the values are the same to the last bit on every
//! CPU (`tests::the_sample_groups_give_the_one_sample_values_to_the_bit`), and the shipped
//! scenarios' runs do not change.
//!
//! Only the paper's unbounded reach takes this path: the windowed terms of a finite reach
//! skip most points with a branch per point and lane, which lanes of different samples
//! cannot share.

use super::{
    AxisLine, BarrierEllipse, BarrierSettings, GradientSums, HessianSums, Segment,
    SegmentDerivatives, EXP_ZERO,
};
use nalgebra::{Matrix2, Vector2};
use std::ops::{Add, Div, Mul, Sub};
use wide::f64x2;

/// A group of samples, one per lane: [`f64x2`] (two, SSE2 or NEON), or [`Y4`] (four, one
/// AVX register, inside [`super::with_widest_lanes`]). Only IEEE lane-wise `+ − × ÷`, so
/// every lane computes what the one-sample code does. Constants are made from a value of the
/// group (`x.splat(v)`): a [`Y4`] carries the token that proves the CPU has AVX2.
pub(crate) trait Group:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// Lanes.
    const N: usize;
    /// `v` in every lane.
    fn splat(self, v: f64) -> Self;
    /// Lane `i` from `f(i)`.
    fn lanes_of(self, f: impl FnMut(usize) -> f64) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> f64;
}

impl Group for f64x2 {
    const N: usize = 2;
    #[inline(always)]
    fn splat(self, v: f64) -> Self {
        f64x2::splat(v)
    }
    #[inline(always)]
    fn lanes_of(self, mut f: impl FnMut(usize) -> f64) -> Self {
        f64x2::new([f(0), f(1)])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.to_array()[i]
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx::Y4;

#[cfg(target_arch = "x86_64")]
mod avx {
    use super::Group;
    use pulp::f64x4;
    use pulp::x86::V3;
    use std::ops::{Add, Div, Mul, Sub};

    /// Four lanes in one AVX register, with the token of a CPU that has AVX2 (`pulp`'s `V3`,
    /// obtained by run-time detection, so no `unsafe` here).
    #[derive(Debug, Clone, Copy)]
    pub(crate) struct Y4 {
        s: V3,
        v: f64x4,
    }

    impl Y4 {
        /// Zeros, for the CPU that `s` proves has AVX2.
        #[inline(always)]
        pub(crate) fn zeros(s: V3) -> Self {
            Self {
                s,
                v: s.splat_f64x4(0.0),
            }
        }
    }

    macro_rules! lanewise {
        ($tr:ident, $f:ident, $op:ident) => {
            impl $tr for Y4 {
                type Output = Y4;
                #[inline(always)]
                fn $f(self, o: Y4) -> Y4 {
                    Y4 {
                        s: self.s,
                        v: self.s.$op(self.v, o.v),
                    }
                }
            }
        };
    }
    lanewise!(Add, add, add_f64x4);
    lanewise!(Sub, sub, sub_f64x4);
    lanewise!(Mul, mul, mul_f64x4);
    lanewise!(Div, div, div_f64x4);

    impl Group for Y4 {
        const N: usize = 4;
        #[inline(always)]
        fn splat(self, v: f64) -> Self {
            Y4 {
                s: self.s,
                v: self.s.splat_f64x4(v),
            }
        }
        #[inline(always)]
        fn lanes_of(self, mut f: impl FnMut(usize) -> f64) -> Self {
            Y4 {
                s: self.s,
                v: f64x4(f(0), f(1), f(2), f(3)),
            }
        }
        #[inline(always)]
        fn lane(self, i: usize) -> f64 {
            let f64x4(a, b, c, d) = self.v;
            [a, b, c, d][i]
        }
    }
}

/// The sums of one axis line's points for every sample of the group, even points and odd
/// points apart (point `k` to `even` when `k` is even; an odd count's last point to `even`
/// as well), then `even + odd`: per lane, the order of [`super::lane_sums`].
#[inline(always)]
fn point_sums<L: Group, const M: usize>(
    z: L,
    offsets: &[f64],
    term: impl Fn(L) -> [L; M],
) -> [L; M] {
    let mut even = [z.splat(0.0); M];
    let mut odd = [z.splat(0.0); M];
    let chunks = offsets.chunks_exact(2);
    let rest = chunks.remainder();
    for c in chunks {
        for (a, v) in even.iter_mut().zip(term(z.splat(c[0]))) {
            *a = *a + v;
        }
        for (a, v) in odd.iter_mut().zip(term(z.splat(c[1]))) {
            *a = *a + v;
        }
    }
    for c in rest {
        for (a, v) in even.iter_mut().zip(term(z.splat(*c))) {
            *a = *a + v;
        }
    }
    let mut out = even;
    for (o, v) in out.iter_mut().zip(odd) {
        *o = *o + v;
    }
    out
}

/// The samples in a line's frame: `(t, d)` as [`AxisLine::coords`].
#[inline(always)]
fn coords<L: Group>(line: &AxisLine, px: L, py: L) -> (L, L) {
    let z = px;
    let vx = px - z.splat(line.origin[0]);
    let vy = py - z.splat(line.origin[1]);
    let (ex, ey) = (z.splat(line.dir[0]), z.splat(line.dir[1]));
    (vx * ex + vy * ey, vy * ex - vx * ey)
}

/// [`AxisLine::grad_to_world`] for every sample.
#[inline(always)]
fn grad_to_world<L: Group>(line: &AxisLine, gt: L, gd: L) -> [L; 2] {
    let z = gt;
    let (ex, ey) = (z.splat(line.dir[0]), z.splat(line.dir[1]));
    [gt * ex - gd * ey, gt * ey + gd * ex]
}

/// [`AxisLine::hessian_to_world`] for every sample: `[h_xx, h_yy, h_xy]`.
#[inline(always)]
fn hessian_to_world<L: Group>(line: &AxisLine, htt: L, hdd: L, htd: L) -> [L; 3] {
    let z = htt;
    let (ex, ey) = (line.dir[0], line.dir[1]);
    let (exx, eyy, exy) = (ex * ex, ey * ey, ex * ey);
    let emd = z.splat(exx - eyy);
    let (exx, eyy, exy) = (z.splat(exx), z.splat(eyy), z.splat(exy));
    let two = z.splat(2.0);
    [
        htt * exx + hdd * eyy - two * htd * exy,
        htt * eyy + hdd * exx + two * htd * exy,
        (htt - hdd) * exy + htd * emd,
    ]
}

/// Per lane, the exponential term's factors at one ellipse from `dᵀPd`: `r` (clamped at 0),
/// `r^q`, and `e = exp(−r^q)` where the term counts (`r^q` below [`EXP_ZERO`]), else 0.
#[inline(always)]
fn exp_terms<L: Group>(dot: L, q: f64) -> (L, L, L) {
    let z = dot;
    let r = z.lanes_of(|i| dot.lane(i).max(0.0));
    let rq = z.lanes_of(|i| {
        let r = r.lane(i);
        if q == 2.0 {
            r * r
        } else {
            r.powf(q)
        }
    });
    let e = z.lanes_of(|i| {
        let rq = rq.lane(i);
        if rq < EXP_ZERO {
            (-rq).exp()
        } else {
            0.0
        }
    });
    (r, rq, e)
}

/// `P d` (`d = y − c`) for every sample, and `dᵀ P d` (before the clamp at 0).
#[inline(always)]
fn offset<L: Group>(be: &BarrierEllipse, px: L, py: L) -> (L, L, L) {
    let z = px;
    let p = &be.ellipse.p;
    let dx = px - z.splat(be.ellipse.center[0]);
    let dy = py - z.splat(be.ellipse.center[1]);
    let pdx = z.splat(p[(0, 0)]) * dx + z.splat(p[(0, 1)]) * dy;
    let pdy = z.splat(p[(1, 0)]) * dx + z.splat(p[(1, 1)]) * dy;
    (pdx, pdy, dx * pdx + dy * pdy)
}

/// `Φ` and, with `want_grad`, `∇Φ` at every sample: [`super::phi`] lane by lane
/// (`[value, g_x, g_y]`, each times `M`).
#[inline(always)]
fn phi_group<'e, L: Group>(
    px: L,
    py: L,
    ellipses: impl IntoIterator<Item = &'e BarrierEllipse>,
    s: &BarrierSettings,
    want_grad: bool,
) -> [L; 3] {
    let z = px;
    let zero = z.splat(0.0);
    let (one, w) = (z.splat(1.0), s.axis_weight);
    let (mut val, mut gx, mut gy) = (zero, zero, zero);
    for be in ellipses {
        let (pdx, pdy, dot) = offset(be, px, py);
        let (r, rq, e) = exp_terms(dot, s.q);
        val = val + e;
        if want_grad {
            // d/dy exp(−r^q) = −exp(−r^q)·q·r^{q−1}·2Pd, as `phi` forms it (0 where the
            // term does not count: `e = 0` there).
            let k = z.lanes_of(|i| {
                let (r, rq) = (r.lane(i), rq.lane(i));
                if rq < EXP_ZERO && r > 0.0 {
                    2.0 * e.lane(i) * s.q * rq / r
                } else {
                    0.0
                }
            });
            gx = gx - pdx * k;
            gy = gy - pdy * k;
        }
        // The lines' sums first, then into the ellipse's total, as `axis_terms` forms them.
        let mut axis = [zero; 3];
        for line in &be.lines {
            let (t, d) = coords(line, px, py);
            let d2 = d * d;
            if want_grad {
                let [s0, s1, s2] = point_sums(z, &line.offsets, |c| {
                    let u = t - c;
                    let inv = one / (u * u + d2);
                    let i2 = inv * inv;
                    [inv, u * i2, i2]
                });
                let m2w = z.splat(-2.0 * w);
                let [lx, ly] = grad_to_world(line, m2w * s1, m2w * d * s2);
                axis[0] = axis[0] + z.splat(w) * s0;
                axis[1] = axis[1] + lx;
                axis[2] = axis[2] + ly;
            } else {
                let [s0] = point_sums(z, &line.offsets, |c| {
                    let u = t - c;
                    [one / (u * u + d2)]
                });
                axis[0] = axis[0] + z.splat(w) * s0;
            }
        }
        val = val + axis[0];
        if want_grad {
            gx = gx + axis[1];
            gy = gy + axis[2];
        }
    }
    let m = z.splat(s.weight);
    [val * m, gx * m, gy * m]
}

/// `Φ`, `∇Φ` and `∇²Φ` at every sample: [`super::phi_hessian`] lane by lane,
/// `[value, g_x, g_y, H_xx, H_xy, H_yx, H_yy]`, each times `M`.
#[inline(always)]
fn phi_hessian_group<'e, L: Group>(
    px: L,
    py: L,
    ellipses: impl IntoIterator<Item = &'e BarrierEllipse>,
    s: &BarrierSettings,
) -> [L; 7] {
    let z = px;
    let zero = z.splat(0.0);
    let (one, w) = (z.splat(1.0), s.axis_weight);
    let (w2, w6, w8) = (z.splat(2.0 * w), z.splat(6.0 * w), z.splat(8.0 * w));
    let mw2 = z.splat(-(2.0 * w));
    let mut acc = [zero; 7];
    let (qq, qq1) = (s.q * s.q, s.q * (s.q - 1.0));
    for be in ellipses {
        let (pdx, pdy, dot) = offset(be, px, py);
        let (r, rq, e) = exp_terms(dot, s.q);
        if (0..L::N).any(|i| rq.lane(i) < EXP_ZERO) {
            acc[0] = acc[0] + e;
            // 2φ' and 4φ'' (0 where the term does not count, `e = 0`, or φ'' is not formed
            // at r = 0).
            let k1 = z.lanes_of(|i| {
                let (r, rq, e) = (r.lane(i), rq.lane(i), e.lane(i));
                let phi1 = if r > 0.0 {
                    -s.q * rq / r * e
                } else if s.q == 1.0 {
                    -e
                } else {
                    0.0
                };
                if rq < EXP_ZERO {
                    2.0 * phi1
                } else {
                    0.0
                }
            });
            let k2 = z.lanes_of(|i| {
                let (r, rq, e) = (r.lane(i), rq.lane(i), e.lane(i));
                if rq < EXP_ZERO && r > 0.0 {
                    4.0 * (e * (qq * rq * rq - qq1 * rq) / (r * r))
                } else {
                    0.0
                }
            });
            let p = &be.ellipse.p;
            acc[1] = acc[1] + pdx * k1;
            acc[2] = acc[2] + pdy * k1;
            // hl += 2φ'·P, then hl += 4φ''·(Pd)(Pd)ᵀ: two additions per entry, as in
            // `phi_hessian`.
            acc[3] = acc[3] + z.splat(p[(0, 0)]) * k1;
            acc[4] = acc[4] + z.splat(p[(0, 1)]) * k1;
            acc[5] = acc[5] + z.splat(p[(1, 0)]) * k1;
            acc[6] = acc[6] + z.splat(p[(1, 1)]) * k1;
            acc[3] = acc[3] + pdx * pdx * k2;
            acc[4] = acc[4] + pdx * pdy * k2;
            acc[5] = acc[5] + pdy * pdx * k2;
            acc[6] = acc[6] + pdy * pdy * k2;
        }
        let mut axis = [zero; 6];
        for line in &be.lines {
            let (t, d) = coords(line, px, py);
            let d2 = d * d;
            let [s0, s2, s3, s1, s4] = point_sums(z, &line.offsets, |c| {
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
                .zip([z.splat(w) * s0, lx, ly, hxx, hyy, hxy])
            {
                *o = *o + v;
            }
        }
        if !be.lines.is_empty() {
            let [v, lx, ly, hxx, hyy, hxy] = axis;
            acc[0] = acc[0] + v;
            acc[1] = acc[1] + lx;
            acc[2] = acc[2] + ly;
            acc[3] = acc[3] + hxx;
            acc[6] = acc[6] + hyy;
            acc[4] = acc[4] + hxy;
            acc[5] = acc[5] + hxy;
        }
    }
    let m = z.splat(s.weight);
    acc.map(|a| a * m)
}

/// The `n_s` midpoint samples `y_s = x_a + τ_s δ`, `τ_s = (s + ½)/n_s`, in groups of
/// `L::N`: `(τ of each lane, x, y, valid lanes)`; the lanes of a last, short group past
/// `valid` repeat its last sample.
#[inline(always)]
fn sample_groups<L: Group>(
    z: L,
    seg: Segment,
    xa: Vector2<f64>,
) -> impl Iterator<Item = ([f64; 4], L, L, usize)> {
    let ns = seg.ns;
    (0..ns).step_by(L::N).map(move |k| {
        let valid = L::N.min(ns - k);
        let mut taus = [0.0; 4];
        for (j, tau) in taus.iter_mut().enumerate().take(L::N) {
            *tau = seg.tau(k + j.min(valid - 1));
        }
        let at = |j: usize| xa + seg.delta * taus[j];
        (
            taus,
            z.lanes_of(|j| at(j)[0]),
            z.lanes_of(|j| at(j)[1]),
            valid,
        )
    })
}

/// [`super::segment_cost`] with the samples in groups of `L::N`; the same value and
/// gradients to the last bit.
#[inline(always)]
pub(super) fn segment_cost<'e, L: Group, I>(
    z: L,
    xa: &Vector2<f64>,
    xb: &Vector2<f64>,
    ellipses: I,
    s: &BarrierSettings,
    grads: Option<(&mut Vector2<f64>, &mut Vector2<f64>)>,
) -> f64
where
    I: IntoIterator<Item = &'e BarrierEllipse> + Clone,
{
    let seg = Segment::new(xa, xb, s);
    let want_grad = grads.is_some();
    let mut sums = GradientSums::default();
    for (taus, px, py, valid) in sample_groups(z, seg, *xa) {
        let [v, gx, gy] = phi_group(px, py, ellipses.clone(), s, want_grad);
        for (j, &tau) in taus.iter().enumerate().take(valid) {
            if want_grad {
                // `phi` adds its gradient into a zero vector.
                sums.add(
                    tau,
                    v.lane(j),
                    Vector2::new(0.0 + gx.lane(j), 0.0 + gy.lane(j)),
                );
            } else {
                sums.add_value(v.lane(j));
            }
        }
    }
    sums.finish(&seg, grads)
}

/// [`super::segment_hessian`] with the samples in groups of `L::N`; the same value and
/// derivatives to the last bit.
#[inline(always)]
pub(super) fn segment_hessian<'e, L: Group, I>(
    z: L,
    xa: &Vector2<f64>,
    xb: &Vector2<f64>,
    ellipses: I,
    s: &BarrierSettings,
) -> (f64, SegmentDerivatives)
where
    I: IntoIterator<Item = &'e BarrierEllipse> + Clone,
{
    let seg = Segment::new(xa, xb, s);
    let mut sums = HessianSums::default();
    for (taus, px, py, valid) in sample_groups(z, seg, *xa) {
        let lanes = phi_hessian_group(px, py, ellipses.clone(), s);
        for (j, &tau) in taus.iter().enumerate().take(valid) {
            let [v, gx, gy, hxx, hxy, hyx, hyy] = lanes.map(|a| a.lane(j));
            // `phi_hessian` adds its gradient and Hessian into zeros.
            let g = Vector2::new(0.0 + gx, 0.0 + gy);
            let h = Matrix2::new(0.0 + hxx, 0.0 + hxy, 0.0 + hyx, 0.0 + hyy);
            sums.add(tau, v, g, h);
        }
    }
    sums.finish(&seg)
}

#[cfg(test)]
mod tests {
    use super::super::{segment_cost_by_sample, segment_hessian_by_sample};
    use super::*;
    use crate::geometry::Ellipse;

    /// An ellipse with centre `c`, semi-axes `a`, `b` and the major axis at `angle`;
    /// `m + 1` points per axis, or none (`bare`, as moving obstacles may be).
    fn ellipse(c: [f64; 2], a: f64, b: f64, angle: f64, m: Option<usize>) -> BarrierEllipse {
        let (sn, cs) = angle.sin_cos();
        let r = Matrix2::new(cs, -sn, sn, cs);
        let p = r * Matrix2::new(1.0 / (a * a), 0.0, 0.0, 1.0 / (b * b)) * r.transpose();
        let e = Ellipse::new(Vector2::new(c[0], c[1]), p);
        m.map_or_else(|| BarrierEllipse::bare(e), |m| BarrierEllipse::new(e, m))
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

    /// One segment by the groups of `L`: the Hessian form's value and derivatives, the
    /// gradient form's value and gradients, and the value alone.
    fn lanes<L: Group>(
        z: L,
        xa: &Vector2<f64>,
        xb: &Vector2<f64>,
        es: &[BarrierEllipse],
        s: &BarrierSettings,
    ) -> (f64, SegmentDerivatives, f64, [f64; 4], f64) {
        let (v, d) = segment_hessian(z, xa, xb, es, s);
        let (mut ga, mut gb) = (Vector2::zeros(), Vector2::zeros());
        let c = segment_cost(z, xa, xb, es, s, Some((&mut ga, &mut gb)));
        let vc = segment_cost(z, xa, xb, es, s, None);
        (v, d, c, [ga[0], ga[1], gb[0], gb[1]], vc)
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
        fn the_sample_groups_give_the_one_sample_values_to_the_bit(
            shapes in proptest::collection::vec(
                ((-3.0..3.0f64, -3.0..3.0f64), 0.05..2.0f64, 0.05..2.0f64, -3.2..3.2f64, 0..8u8),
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
                .map(|&((x, y), ra, rb, th, kind)| ellipse([x, y], ra, rb, th, (kind > 0).then_some(m)))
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
            let (v0, d0) = segment_hessian_by_sample(&xa, &xb, &es, &s);
            let (mut ga0, mut gb0) = (Vector2::zeros(), Vector2::zeros());
            let c0 = segment_cost_by_sample(&xa, &xb, &es, &s, Some((&mut ga0, &mut gb0)));
            let v0c = segment_cost_by_sample(&xa, &xb, &es, &s, None);
            let mut runs = vec![lanes(f64x2::ZERO, &xa, &xb, &es, &s)];
            #[cfg(target_arch = "x86_64")]
            if let Some(v3) = pulp::x86::V3::try_new() {
                runs.push(lanes(Y4::zeros(v3), &xa, &xb, &es, &s));
                // And compiled for AVX2, as the planner runs it.
                runs.push(v3.vectorize(|| lanes(Y4::zeros(v3), &xa, &xb, &es, &s)));
            }
            for (v1, d1, c1, g1, v1c) in runs {
                proptest::prop_assert_eq!(v1.to_bits(), v0.to_bits());
                proptest::prop_assert_eq!(bits(&flat(&d1)), bits(&flat(&d0)));
                proptest::prop_assert_eq!(c1.to_bits(), c0.to_bits());
                proptest::prop_assert_eq!(bits(&g1), bits(&[ga0[0], ga0[1], gb0[0], gb0[1]]));
                proptest::prop_assert_eq!(v1c.to_bits(), v0c.to_bits());
                proptest::prop_assert_eq!(v1.to_bits(), v1c.to_bits());
            }
        }
    }
}
