//! The figure of `slap compare`: success rate per planner with its Wilson 95% interval, and
//! the distribution of final estimation errors per planner (box of the quartiles, whiskers
//! to the extremes, every run as a dot, the mean as a triangle; log scale). Reads the
//! comparison and the Monte Carlo records only.

use super::plot::Drawable;
use crate::eval::{Comparison, McResult};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

/// One planner in the figure.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerColumn {
    /// Planner name.
    pub name: String,
    /// `(successes, runs, rate, [lo, hi])`, if there were runs.
    pub success: Option<(usize, usize, f64, [f64; 2])>,
    /// Finite estimation errors (m), in run-index order.
    pub estimation_errors: Vec<f64>,
}

/// `compare.svg` / `compare.png`.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareFigure {
    /// Title.
    pub title: String,
    /// Planners, in the comparison's order.
    pub columns: Vec<PlannerColumn>,
}

impl CompareFigure {
    /// The figure of a comparison and its Monte Carlos (in the same order).
    pub fn of(cmp: &Comparison, results: &[McResult]) -> Self {
        Self {
            title: format!(
                "{}: {} runs per planner, same seeds",
                cmp.scenario, cmp.runs_per_planner
            ),
            columns: results
                .iter()
                .map(|r| {
                    let p = &r.summary.success_rate;
                    PlannerColumn {
                        name: r.summary.experiment.planner.name().to_string(),
                        success: p
                            .rate
                            .zip(p.wilson95)
                            .map(|(rate, ci)| (p.count, p.n, rate, ci)),
                        estimation_errors: r
                            .lines
                            .iter()
                            .filter_map(|l| l.summary.estimation_error.filter(|v| v.is_finite()))
                            .collect(),
                    }
                })
                .collect(),
        }
    }
}

const PALETTE: [RGBColor; 4] = [
    RGBColor(30, 100, 220),
    RGBColor(220, 120, 0),
    RGBColor(20, 140, 60),
    RGBColor(150, 60, 200),
];

/// Quartiles by linear interpolation between order statistics (`sorted` ascending, non-empty).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

impl Drawable for CompareFigure {
    fn size(&self) -> (u32, u32) {
        (1100, 520)
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let root = root.titled(&self.title, ("sans-serif", 22))?;
        let (left, right) = root.split_horizontally(480);
        let n = self.columns.len().max(1) as f64;
        let names: Vec<String> = self.columns.iter().map(|c| c.name.clone()).collect();
        let label = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                names.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        // Success rates with Wilson whiskers.
        let mut chart = ChartBuilder::on(&left)
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.5..n - 0.5, 0.0..1.12)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(WHITE.mix(0.0))
            .x_labels(self.columns.len().max(1))
            .x_label_formatter(&label)
            .y_desc("success rate (Wilson 95%)")
            .draw()?;
        for (i, c) in self.columns.iter().enumerate() {
            let Some((k, runs, rate, [lo, hi])) = c.success else {
                continue;
            };
            let x = i as f64;
            let color = PALETTE[i % PALETTE.len()];
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.3, 0.0), (x + 0.3, rate)],
                color.mix(0.7).filled(),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, lo), (x, hi)],
                BLACK.stroke_width(2),
            )))?;
            for y in [lo, hi] {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x - 0.1, y), (x + 0.1, y)],
                    BLACK.stroke_width(2),
                )))?;
            }
            let style = TextStyle::from(("sans-serif", 13).into_font())
                .pos(Pos::new(HPos::Center, VPos::Bottom));
            chart.draw_series(std::iter::once(Text::new(
                format!("{k}/{runs} [{lo:.2}, {hi:.2}]"),
                (x, hi + 0.015),
                style,
            )))?;
        }
        // Final errors, log10 on a linear axis spanning whole decades (labelled 1e-k).
        let all: Vec<f64> = self
            .columns
            .iter()
            .flat_map(|c| c.estimation_errors.iter().copied())
            .filter(|v| *v > 0.0)
            .map(f64::log10)
            .collect();
        let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if all.is_empty() {
            (-3.0, 0.0)
        } else {
            (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
        };
        let decades = (hi - lo).round() as usize;
        let mut errs = ChartBuilder::on(&right)
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..n - 0.5, lo..hi)?;
        errs.configure_mesh()
            .disable_x_mesh()
            .light_line_style(WHITE.mix(0.0))
            .x_labels(self.columns.len().max(1))
            .x_label_formatter(&label)
            .y_labels(decades + 1)
            .y_label_formatter(&|v| format!("{:.0e}", 10f64.powf(*v)))
            .y_desc("final estimation error [m] (log scale)")
            .draw()?;
        for (i, c) in self.columns.iter().enumerate() {
            let mut v: Vec<f64> = c
                .estimation_errors
                .iter()
                .copied()
                .filter(|e| *e > 0.0)
                .collect();
            if v.is_empty() {
                continue;
            }
            let x = i as f64;
            let color = PALETTE[i % PALETTE.len()];
            // Every run as a dot, spread deterministically across the column (golden ratio).
            errs.draw_series(v.iter().enumerate().map(|(k, e)| {
                let jitter = ((k as f64 * 0.618_034) % 1.0 - 0.5) * 0.5;
                Circle::new((x + jitter, e.log10()), 2, color.mix(0.45).filled())
            }))?;
            v.sort_by(f64::total_cmp);
            let q = |p: f64| quantile(&v, p).log10();
            let (q1, q2, q3) = (q(0.25), q(0.5), q(0.75));
            errs.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.18, q1), (x + 0.18, q3)],
                BLACK.stroke_width(2),
            )))?;
            errs.draw_series(std::iter::once(PathElement::new(
                vec![(x - 0.18, q2), (x + 0.18, q2)],
                color.stroke_width(3),
            )))?;
            let (min, max) = (v[0].log10(), v[v.len() - 1].log10());
            for (a, b) in [(min, q1), (q3, max)] {
                errs.draw_series(std::iter::once(PathElement::new(
                    vec![(x, a), (x, b)],
                    BLACK.stroke_width(1),
                )))?;
            }
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            errs.draw_series(std::iter::once(TriangleMarker::new(
                (x + 0.25, mean.log10()),
                6,
                BLACK.filled(),
            )))?;
        }
        let note =
            TextStyle::from(("sans-serif", 13).into_font()).pos(Pos::new(HPos::Left, VPos::Top));
        errs.draw_series(std::iter::once(Text::new(
            "box: quartiles, bar: median, whiskers: min–max, ▲: mean".to_string(),
            (-0.45, hi),
            note,
        )))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartiles_interpolate() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert_eq!(quantile(&v, 0.25), 2.0);
        assert_eq!(quantile(&[1.0, 2.0], 0.5), 1.5);
        assert_eq!(quantile(&[7.0], 0.75), 7.0);
    }
}
