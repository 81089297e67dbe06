//! Which landmarks a sensor sees: a range limit and, for a robot with a heading, a field of
//! view centred on the heading.

/// Visibility of a landmark at distance `d` and bearing `β` (relative to the heading, wrapped
/// into (−π, π]): `d ≤ max_range` and `|β| ≤ field_of_view / 2`.
///
/// Like `max_range`, the field of view acts on the simulated sensor and on the filter, not on
/// the planner's information cost (it would make the cost discontinuous; docs/deviations.md).
///
/// ```
/// use slap::model::Visibility;
/// let v = Visibility { max_range: Some(2.0), field_of_view: Some(std::f64::consts::FRAC_PI_2) };
/// assert!(v.sees(1.0, 0.7));   // within 45° of the heading
/// assert!(!v.sees(1.0, 0.9));  // outside the 90° cone
/// assert!(!v.sees(2.5, 0.0));  // too far
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Visibility {
    /// Landmarks farther than this give nothing (m); `None` is unlimited.
    pub max_range: Option<f64>,
    /// Full opening angle of the field of view (rad, in (0, 2π]), centred on the heading;
    /// `None` sees all round. Needs a model with a heading (validated).
    pub field_of_view: Option<f64>,
}

impl Visibility {
    /// Whether a landmark at distance `d` (m) and relative bearing `bearing` (rad, wrapped)
    /// is seen.
    pub fn sees(&self, d: f64, bearing: f64) -> bool {
        self.max_range.is_none_or(|r| d <= r)
            && self.field_of_view.is_none_or(|f| bearing.abs() <= 0.5 * f)
    }

    /// Width of the bearings that can be seen (rad): the field of view, or `2π`.
    pub fn bearing_width(&self) -> f64 {
        self.field_of_view
            .unwrap_or(std::f64::consts::TAU)
            .min(std::f64::consts::TAU)
    }
}
