//! Time-series and Monte Carlo figures: the uncertainty of a run (position variance and
//! goal probability per step) and the outcome of a Monte Carlo (rates with their intervals,
//! the distribution of estimation errors). Read records only.

use super::plot::Drawable;
use crate::eval::{McSummary, RunLine};
use crate::sim::RunRecord;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

/// Two panels over time: the trace of the particle position covariance (log scale) and the
/// goal probability with its stopping threshold.
pub struct UncertaintyFigure {
    /// Title.
    pub title: String,
    /// `(t [s], tr Σ_pos [m²])` per step.
    pub variance: Vec<(f64, f64)>,
    /// `(t [s], P(b_t, r, x_g))` per step.
    pub goal_probability: Vec<(f64, f64)>,
    /// The goal-probability threshold that stops the run, if known.
    pub threshold: Option<f64>,
}

impl UncertaintyFigure {
    /// The figure of a run (`threshold`: the scenario's `goal.probability`, if at hand).
    pub fn of(run: &RunRecord, threshold: Option<f64>) -> Self {
        Self {
            title: format!("{} (seed {}): uncertainty", run.scenario, run.seed),
            variance: run
                .steps
                .iter()
                .map(|s| (s.time, s.position_variance))
                .collect(),
            goal_probability: run
                .steps
                .iter()
                .map(|s| (s.time, s.goal_probability))
                .collect(),
            threshold,
        }
    }
}

const BLUE_LINE: RGBColor = RGBColor(30, 100, 220);
const GREEN_LINE: RGBColor = RGBColor(20, 140, 60);

impl Drawable for UncertaintyFigure {
    fn size(&self) -> (u32, u32) {
        (800, 640)
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let root = root.titled(&self.title, ("sans-serif", 22))?;
        let panels = root.split_evenly((2, 1));
        let t1 = self
            .variance
            .iter()
            .chain(&self.goal_probability)
            .map(|p| p.0)
            .fold(0.0_f64, f64::max)
            .max(1e-3);
        // log10 of the variance on a linear axis spanning whole decades (labelled 1e-k).
        let logs: Vec<(f64, f64)> = self
            .variance
            .iter()
            .filter(|p| p.1.is_finite() && p.1 > 0.0)
            .map(|p| (p.0, p.1.log10()))
            .collect();
        let lo = logs.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let hi = logs.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if logs.is_empty() {
            (-6.0, 0.0)
        } else {
            (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
        };
        let decades = (hi - lo).round() as usize;
        let mut top = ChartBuilder::on(&panels[0])
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t1, lo..hi)?;
        top.configure_mesh()
            .x_desc("t [s]")
            .y_desc("tr Σ_pos [m²] (log scale)")
            .y_labels(decades + 1)
            .y_label_formatter(&|v| format!("{:.0e}", 10f64.powf(*v)))
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        top.draw_series(LineSeries::new(logs, BLUE_LINE.stroke_width(2)))?
            .label("position variance (trace)")
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 14, y)], BLUE_LINE.stroke_width(2))
            });
        top.configure_series_labels()
            .background_style(WHITE.mix(0.7))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        let mut bottom = ChartBuilder::on(&panels[1])
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t1, 0.0..1.05)?;
        bottom
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc("P(goal region)")
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        bottom
            .draw_series(LineSeries::new(
                self.goal_probability.iter().copied(),
                GREEN_LINE.stroke_width(2),
            ))?
            .label("goal probability")
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 14, y)], GREEN_LINE.stroke_width(2))
            });
        if let Some(th) = self.threshold {
            bottom
                .draw_series(DashedLineSeries::new(
                    vec![(0.0, th), (t1, th)],
                    6,
                    4,
                    BLACK.stroke_width(1),
                ))?
                .label(format!("threshold {th}"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], BLACK));
        }
        bottom
            .configure_series_labels()
            .background_style(WHITE.mix(0.7))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
        Ok(())
    }
}

/// A Monte Carlo at a glance: success and collision rates with their Wilson 95% intervals,
/// and a histogram of the final estimation errors.
pub struct McFigure {
    /// Title.
    pub title: String,
    /// `(label, rate, [lo, hi])` bars.
    pub rates: Vec<(String, f64, [f64; 2])>,
    /// Final errors (m), finite ones.
    pub estimation_errors: Vec<f64>,
    /// Mean estimation error and its 95% interval, if defined.
    pub mean_error: Option<(f64, Option<[f64; 2]>)>,
}

impl McFigure {
    /// The figure of a Monte Carlo summary and its runs.
    pub fn of(summary: &McSummary, lines: &[RunLine]) -> Self {
        let e = &summary.experiment;
        let rates = [
            ("success", &summary.success_rate),
            ("collision", &summary.collision_rate),
        ]
        .into_iter()
        .filter_map(|(name, p)| Some((format!("{name} {}/{}", p.count, p.n), p.rate?, p.wilson95?)))
        .collect();
        Self {
            title: format!(
                "{} ({}): {} runs, Monte Carlo",
                e.scenario, e.planner, summary.runs
            ),
            rates,
            estimation_errors: lines
                .iter()
                .filter_map(|l| l.summary.estimation_error.filter(|v| v.is_finite()))
                .collect(),
            mean_error: summary
                .estimation_error
                .mean
                .map(|m| (m, summary.estimation_error.ci95)),
        }
    }
}

impl Drawable for McFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 480)
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let root = root.titled(&self.title, ("sans-serif", 22))?;
        let (left, right) = root.split_horizontally(380);
        // Rates: bars at x = 0, 1, … with whiskers for the Wilson interval.
        let nbar = self.rates.len().max(1) as f64;
        let mut chart = ChartBuilder::on(&left)
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.5..nbar - 0.5, 0.0..1.12)?;
        let labels: Vec<String> = self.rates.iter().map(|r| r.0.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(WHITE.mix(0.0))
            .x_labels(self.rates.len().max(1))
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 {
                    labels.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc("rate (Wilson 95%)")
            .draw()?;
        let colors = [RGBColor(60, 160, 90), RGBColor(210, 70, 60)];
        for (i, (_, rate, [lo, hi])) in self.rates.iter().enumerate() {
            let x = i as f64;
            let c = colors[i % colors.len()];
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.3, 0.0), (x + 0.3, *rate)],
                c.mix(0.7).filled(),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, *lo), (x, *hi)],
                BLACK.stroke_width(2),
            )))?;
            for y in [*lo, *hi] {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x - 0.1, y), (x + 0.1, y)],
                    BLACK.stroke_width(2),
                )))?;
            }
            let label = TextStyle::from(("sans-serif", 14).into_font())
                .pos(Pos::new(HPos::Center, VPos::Bottom));
            chart.draw_series(std::iter::once(Text::new(
                format!("{rate:.2} [{lo:.2}, {hi:.2}]"),
                (x, hi + 0.015),
                label,
            )))?;
        }
        // Histogram of estimation errors.
        let max = self
            .estimation_errors
            .iter()
            .copied()
            .fold(0.0_f64, f64::max);
        let width = if max > 0.0 { max * 1.05 } else { 1e-3 };
        let bins = (self.estimation_errors.len() as f64)
            .sqrt()
            .ceil()
            .clamp(5.0, 30.0) as usize;
        let bw = width / bins as f64;
        let mut counts = vec![0usize; bins];
        for v in &self.estimation_errors {
            counts[((v / bw) as usize).min(bins - 1)] += 1;
        }
        let cmax = counts.iter().copied().max().unwrap_or(0).max(1) as f64;
        let mut hist = ChartBuilder::on(&right)
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..width, 0.0..cmax * 1.15)?;
        hist.configure_mesh()
            .x_desc("final estimation error [m]")
            .y_desc("runs")
            .y_labels((cmax as usize + 1).min(11))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        hist.draw_series(counts.iter().enumerate().map(|(k, &c)| {
            let x0 = k as f64 * bw;
            Rectangle::new(
                [(x0, 0.0), (x0 + bw, c as f64)],
                BLUE_LINE.mix(0.6).filled(),
            )
        }))?;
        hist.draw_series(
            counts
                .iter()
                .enumerate()
                .filter(|(_, &c)| c > 0)
                .map(|(k, &c)| {
                    let x0 = k as f64 * bw;
                    Rectangle::new([(x0, 0.0), (x0 + bw, c as f64)], WHITE.stroke_width(1))
                }),
        )?;
        if let Some((m, ci)) = self.mean_error {
            hist.draw_series(std::iter::once(PathElement::new(
                vec![(m, 0.0), (m, cmax * 1.1)],
                BLACK.stroke_width(2),
            )))?
            .label(match ci {
                Some([a, b]) => format!("mean {m:.4} m, 95% CI [{a:.4}, {b:.4}]"),
                None => format!("mean {m:.4} m"),
            })
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], BLACK.stroke_width(2)));
            if let Some([a, b]) = ci {
                hist.draw_series(std::iter::once(Rectangle::new(
                    [(a, 0.0), (b, cmax * 1.1)],
                    BLACK.mix(0.12).filled(),
                )))?;
            }
            hist.configure_series_labels()
                .background_style(WHITE.mix(0.7))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }
        Ok(())
    }
}
