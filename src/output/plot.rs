//! Scenario plots: landmarks, goal region, particles at a few times, the true and estimated
//! paths, planned trajectories. Reads records only. Every figure renders to SVG and to PNG
//! with the same look (the PNG's text in the shipped DejaVu Sans, so no system fonts).

use crate::model::Footprint;
use crate::sim::RunRecord;
use crate::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// A planar path to draw.
pub struct PathLayer<'a> {
    /// Points (m).
    pub points: Vec<[f64; 2]>,
    /// Colour.
    pub color: RGBColor,
    /// Dashed (drawn as dots) or solid.
    pub dashed: bool,
    /// Legend label.
    pub label: &'a str,
}

/// Everything a scenario figure shows.
pub struct Figure<'a> {
    /// Title.
    pub title: String,
    /// Landmarks.
    pub landmarks: Vec<[f64; 2]>,
    /// Goal centre and radius.
    pub goal: ([f64; 2], f64),
    /// Particle snapshots `(label, points)`.
    pub particles: Vec<(String, Vec<[f64; 2]>)>,
    /// Paths.
    pub paths: Vec<PathLayer<'a>>,
    /// Obstacle polygons.
    pub polygons: Vec<Vec<[f64; 2]>>,
    /// Moving obstacles: true polygons at a few times, each with its opacity in `(0, 1]`
    /// (later snapshots more opaque).
    pub obstacle_snapshots: Vec<(f64, Vec<[f64; 2]>)>,
    /// Ellipse outlines (sampled).
    pub ellipses: Vec<Vec<[f64; 2]>>,
    /// Robot bodies to draw (outline polygons, e.g. youBot rectangles with a heading line).
    pub bodies: Vec<Vec<[f64; 2]>>,
}

const SNAPSHOT_COLORS: [RGBColor; 4] = [
    RGBColor(120, 120, 200),
    RGBColor(90, 170, 90),
    RGBColor(230, 150, 40),
    RGBColor(200, 60, 160),
];

/// DejaVu Sans, shipped in the repository (`assets/fonts`, permissive licence), so text
/// renders without system fonts.
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the shipped font as `sans-serif` (idempotent).
pub(crate) fn ensure_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font (checked by the plot tests).
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

pub(crate) fn plot_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    }
}

fn bounds(fig: &Figure) -> (f64, f64, f64, f64) {
    let mut pts: Vec<[f64; 2]> = fig.landmarks.clone();
    pts.push([fig.goal.0[0] - fig.goal.1, fig.goal.0[1] - fig.goal.1]);
    pts.push([fig.goal.0[0] + fig.goal.1, fig.goal.0[1] + fig.goal.1]);
    for (_, p) in &fig.particles {
        pts.extend(p);
    }
    for p in &fig.paths {
        pts.extend(&p.points);
    }
    for p in fig.polygons.iter().chain(&fig.ellipses).chain(&fig.bodies) {
        pts.extend(p);
    }
    for (_, p) in &fig.obstacle_snapshots {
        pts.extend(p);
    }
    let pts: Vec<[f64; 2]> = pts
        .into_iter()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in &pts {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    if !x0.is_finite() {
        return (-1.0, 1.0, -1.0, 1.0);
    }
    // Equal aspect: square box around the data with a margin.
    let span = (x1 - x0).max(y1 - y0).max(1e-3) * 1.1;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (
        cx - span / 2.0,
        cx + span / 2.0,
        cy - span / 2.0,
        cy + span / 2.0,
    )
}

/// Draws `fig` into an SVG file at `path`.
///
/// # Errors
/// [`Error::Io`] if drawing or writing fails.
pub fn draw_svg(fig: &Figure, path: &Path) -> Result<()> {
    super::write_atomic(path, render_svg(fig, path)?.as_bytes())
}

/// A figure that can draw itself on any plotters backend (so SVG and PNG look the same).
pub trait Drawable {
    /// Size in pixels `(width, height)`.
    fn size(&self) -> (u32, u32);
    /// Draws the figure on `root`.
    ///
    /// # Errors
    /// The backend's drawing errors.
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), Box<dyn std::error::Error>>
    where
        DB::ErrorType: 'static;
}

impl Drawable for Figure<'_> {
    fn size(&self) -> (u32, u32) {
        (800, 800)
    }
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), Box<dyn std::error::Error>>
    where
        DB::ErrorType: 'static,
    {
        draw(self, root)
    }
}

/// Renders `fig` as SVG text.
///
/// # Errors
/// [`Error::Io`] naming `path` (used in messages only) if drawing fails.
pub fn render_svg(fig: &impl Drawable, path: &Path) -> Result<String> {
    ensure_font();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, fig.size()).into_drawing_area();
        fig.draw_on(&root).map_err(|e| plot_err(path, e))?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    Ok(svg)
}

/// Renders `fig` as PNG bytes (8-bit RGB, text in the shipped font).
///
/// # Errors
/// [`Error::Io`] naming `path` (used in messages only) if drawing or encoding fails.
pub fn render_png(fig: &impl Drawable, path: &Path) -> Result<Vec<u8>> {
    ensure_font();
    let (w, h) = fig.size();
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        fig.draw_on(&root).map_err(|e| plot_err(path, e))?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(|e| plot_err(path, e))?;
        writer
            .write_image_data(&rgb)
            .map_err(|e| plot_err(path, e))?;
    }
    Ok(out)
}

/// Writes `fig` to `DIR/STEM.svg` and `DIR/STEM.png` (`stem` is `DIR/STEM`), atomically.
///
/// # Errors
/// [`Error::Io`] if drawing or writing fails.
pub fn write_figure(fig: &impl Drawable, stem: &Path) -> Result<()> {
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    super::write_atomic(&svg, render_svg(fig, &svg)?.as_bytes())?;
    super::write_atomic(&png, &render_png(fig, &png)?)
}

fn draw<DB: DrawingBackend>(
    fig: &Figure,
    root: &DrawingArea<DB, plotters::coord::Shift>,
) -> std::result::Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (x0, x1, y0, y1) = bounds(fig);
    let mut chart = ChartBuilder::on(root)
        .caption(&fig.title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for poly in &fig.polygons {
        let pts: Vec<(f64, f64)> = poly.iter().map(|p| (p[0], p[1])).collect();
        chart.draw_series(std::iter::once(Polygon::new(
            pts.clone(),
            RGBColor(90, 90, 90).mix(0.6).filled(),
        )))?;
    }
    for (opacity, poly) in &fig.obstacle_snapshots {
        let pts: Vec<(f64, f64)> = poly.iter().map(|p| (p[0], p[1])).collect();
        chart.draw_series(std::iter::once(Polygon::new(
            pts,
            RGBColor(90, 90, 90).mix(opacity.clamp(0.05, 1.0)).filled(),
        )))?;
    }
    for e in &fig.ellipses {
        let mut pts: Vec<(f64, f64)> = e.iter().map(|p| (p[0], p[1])).collect();
        if let Some(first) = pts.first().copied() {
            pts.push(first);
        }
        chart.draw_series(std::iter::once(PathElement::new(
            pts,
            RGBColor(200, 40, 40).stroke_width(1),
        )))?;
    }
    // Goal region.
    let (g, r) = fig.goal;
    let circle: Vec<(f64, f64)> = (0..=64)
        .map(|k| {
            let a = k as f64 / 64.0 * std::f64::consts::TAU;
            (g[0] + r * a.cos(), g[1] + r * a.sin())
        })
        .collect();
    chart
        .draw_series(std::iter::once(Polygon::new(
            circle.clone(),
            GREEN.mix(0.25).filled(),
        )))?
        .label("goal region")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], GREEN.mix(0.4).filled()));
    chart.draw_series(std::iter::once(PathElement::new(
        circle,
        GREEN.stroke_width(2),
    )))?;
    for (i, (label, pts)) in fig.particles.iter().enumerate() {
        let c = SNAPSHOT_COLORS[i % SNAPSHOT_COLORS.len()];
        chart
            .draw_series(
                pts.iter()
                    .map(|p| Circle::new((p[0], p[1]), 2, c.mix(0.5).filled())),
            )?
            .label(label.as_str())
            .legend(move |(x, y)| Circle::new((x + 6, y), 4, c.filled()));
    }
    for layer in &fig.paths {
        let pts: Vec<(f64, f64)> = layer.points.iter().map(|p| (p[0], p[1])).collect();
        let c = layer.color;
        if layer.dashed {
            chart
                .draw_series(DashedLineSeries::new(pts, 6, 4, c.stroke_width(2)))?
                .label(layer.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 12, y)], c.stroke_width(2))
                });
        } else {
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))?
                .label(layer.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 12, y)], c.stroke_width(2))
                });
        }
    }
    for b in &fig.bodies {
        let pts: Vec<(f64, f64)> = b.iter().map(|p| (p[0], p[1])).collect();
        chart.draw_series(std::iter::once(PathElement::new(
            pts,
            BLACK.stroke_width(1),
        )))?;
    }
    chart
        .draw_series(
            fig.landmarks
                .iter()
                .map(|l| TriangleMarker::new((l[0], l[1]), 9, RGBColor(200, 0, 0).filled())),
        )?
        .label("landmarks")
        .legend(|(x, y)| TriangleMarker::new((x + 6, y), 6, RGBColor(200, 0, 0).filled()));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.6))
        .border_style(BLACK)
        .position(legend_corner(fig, (x0, x1, y0, y1)))
        .draw()?;
    Ok(())
}

/// The corner of the plot box where the legend hides the least: each corner's box (40 % of
/// the width, a height growing with the number of legend entries) is scored by the points
/// it would cover — a landmark or the goal counts as much as 50 path or particle points,
/// because hiding one hides a whole feature. Ties go to the upper left, then upper right,
/// lower left, lower right.
pub(crate) fn legend_corner(
    fig: &Figure,
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> SeriesLabelPosition {
    let entries = 2 + fig.particles.len() + fig.paths.len();
    let (w, h) = (
        0.4 * (x1 - x0),
        (0.05 + 0.045 * entries as f64).min(0.6) * (y1 - y0),
    );
    let corners = [
        (SeriesLabelPosition::UpperLeft, x0, y1 - h),
        (SeriesLabelPosition::UpperRight, x1 - w, y1 - h),
        (SeriesLabelPosition::LowerLeft, x0, y0),
        (SeriesLabelPosition::LowerRight, x1 - w, y0),
    ];
    let (g, r) = fig.goal;
    let mut best = (SeriesLabelPosition::UpperLeft, f64::INFINITY);
    for (position, left, bottom) in corners {
        let inside =
            |p: &[f64; 2]| p[0] >= left && p[0] <= left + w && p[1] >= bottom && p[1] <= bottom + h;
        let count = |pts: &[[f64; 2]]| pts.iter().filter(|p| inside(p)).count() as f64;
        let goal_hidden = [
            [g[0], g[1]],
            [g[0] - r, g[1]],
            [g[0] + r, g[1]],
            [g[0], g[1] - r],
            [g[0], g[1] + r],
        ];
        let mut score = 50.0 * (count(&fig.landmarks) + count(&goal_hidden));
        score += fig.particles.iter().map(|(_, p)| count(p)).sum::<f64>();
        score += fig.paths.iter().map(|p| count(&p.points)).sum::<f64>();
        score += fig
            .polygons
            .iter()
            .chain(&fig.bodies)
            .map(|p| count(p))
            .sum::<f64>();
        if score < best.1 {
            best = (position, score);
        }
    }
    best.0
}

/// Outline of the footprint at state `x` for drawing: a rectangle and a line from the centre
/// to the front (heading); a disc as a 24-gon; nothing for a point.
pub fn body_outline(footprint: &Footprint, x: &[f64]) -> Vec<[f64; 2]> {
    match *footprint {
        Footprint::Rectangle { length, width } => {
            let th = x.get(2).copied().unwrap_or(0.0);
            let (s, c) = th.sin_cos();
            let at = |a: f64, b: f64| [x[0] + c * a - s * b, x[1] + s * a + c * b];
            let (l, w) = (length / 2.0, width / 2.0);
            vec![
                at(l, w),
                at(-l, w),
                at(-l, -w),
                at(l, -w),
                at(l, w),
                at(l, 0.0),
                at(0.0, 0.0),
            ]
        }
        Footprint::Disc { radius } if radius > 0.0 => (0..=24)
            .map(|k| {
                let a = k as f64 / 24.0 * std::f64::consts::TAU;
                [x[0] + radius * a.cos(), x[1] + radius * a.sin()]
            })
            .collect(),
        Footprint::Disc { .. } => vec![],
    }
}

/// Every `stride`-th state of `traj` as body outlines.
pub fn bodies_along(footprint: &Footprint, traj: &[Vec<f64>], stride: usize) -> Vec<Vec<[f64; 2]>> {
    traj.iter()
        .step_by(stride.max(1))
        .map(|x| body_outline(footprint, x))
        .filter(|b| !b.is_empty())
        .collect()
}

/// The standard figure of a run: particles at the start, ⅓, ⅔ and the end, the true path,
/// the estimated path and the first plan; moving (or appearing) obstacles as their true
/// polygons at the same snapshot times, fading from early (faint) to late.
pub fn run_figure(run: &RunRecord) -> Figure<'static> {
    let n = run.steps.len();
    let picks: Vec<usize> = if n <= 1 {
        vec![0]
    } else {
        vec![0, n / 3, 2 * n / 3, n - 1]
    };
    let mut picks_dedup = picks.clone();
    picks_dedup.dedup();
    let particles = picks_dedup
        .iter()
        .map(|&i| {
            let s = &run.steps[i];
            (
                format!("particles t = {:.1} s", s.time),
                s.particles.iter().map(|p| [p[0], p[1]]).collect(),
            )
        })
        .collect();
    let xy = |v: &Vec<f64>| [v[0], v[1]];
    let mut paths = vec![];
    if let Some(p) = run.steps.first().and_then(|s| s.plan.as_ref()) {
        paths.push(PathLayer {
            points: p.trajectory.iter().map(xy).collect(),
            color: RGBColor(150, 150, 150),
            dashed: true,
            label: "first plan",
        });
    }
    paths.push(PathLayer {
        points: run.steps.iter().map(|s| xy(&s.estimate)).collect(),
        color: RGBColor(30, 100, 220),
        dashed: false,
        label: "estimate (MAP)",
    });
    paths.push(PathLayer {
        points: run.steps.iter().map(|s| xy(&s.true_state)).collect(),
        color: BLACK,
        dashed: false,
        label: "true path",
    });
    let snaps: Vec<&Vec<Vec<[f64; 2]>>> = picks_dedup
        .iter()
        .map(|&i| &run.steps[i].obstacles)
        .filter(|o| !o.is_empty())
        .collect();
    let obstacle_snapshots = snaps
        .iter()
        .enumerate()
        .flat_map(|(k, polys)| {
            let opacity = 0.15 + 0.55 * (k + 1) as f64 / snaps.len() as f64;
            polys
                .iter()
                .filter(|p| !p.is_empty())
                .map(move |p| (opacity, p.clone()))
        })
        .collect();
    let s = &run.summary;
    Figure {
        title: format!(
            "{} (seed {}): {} in {} steps, {:.2} m from the goal",
            run.scenario,
            run.seed,
            if s.success { "success" } else { "no success" },
            s.steps,
            s.distance_to_goal
        ),
        landmarks: run.world.landmarks.clone(),
        goal: (
            [run.world.goal[0], run.world.goal[1]],
            run.world.goal_radius,
        ),
        particles,
        paths,
        polygons: run
            .world
            .obstacles
            .iter()
            .filter(|o| o.motion.is_static() && o.appears_at <= 0.0)
            .map(|o| o.polygon.clone())
            .collect(),
        obstacle_snapshots,
        ellipses: run
            .world
            .barrier_ellipses
            .iter()
            .map(|e| e.outline(96))
            .collect(),
        bodies: match run.world.footprint {
            Footprint::Rectangle { .. } => {
                let traj: Vec<Vec<f64>> = run.steps.iter().map(|s| s.true_state.clone()).collect();
                bodies_along(&run.world.footprint, &traj, (traj.len() / 8).max(1))
            }
            Footprint::Disc { .. } => vec![],
        },
    }
}

#[cfg(test)]
mod legend_tests {
    use super::*;

    fn figure(landmarks: Vec<[f64; 2]>) -> Figure<'static> {
        Figure {
            title: "t".into(),
            landmarks,
            goal: ([9.0, 1.0], 0.5),
            particles: vec![],
            paths: vec![],
            polygons: vec![],
            obstacle_snapshots: vec![],
            ellipses: vec![],
            bodies: vec![],
        }
    }

    #[test]
    fn the_legend_avoids_a_landmark_and_the_goal() {
        let b = (0.0, 10.0, 0.0, 10.0);
        // Landmark in the upper left, goal in the lower right.
        let fig = figure(vec![[1.0, 9.5]]);
        assert!(matches!(
            legend_corner(&fig, b),
            SeriesLabelPosition::UpperRight
        ));
        // Landmarks in both upper corners: a lower corner, the one without the goal.
        let fig = figure(vec![[1.0, 9.5], [9.0, 9.5]]);
        assert!(matches!(
            legend_corner(&fig, b),
            SeriesLabelPosition::LowerLeft
        ));
        // Nothing anywhere near a corner: the upper left.
        let fig = figure(vec![[5.0, 5.0]]);
        assert!(matches!(
            legend_corner(&fig, b),
            SeriesLabelPosition::UpperLeft
        ));
    }
}
