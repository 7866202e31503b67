//! Drawing a figure with plotters into an inline SVG string, and the colours the figures
//! share.

use plotters::prelude::*;
use plotters::style::RGBColor;

pub type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;
pub type Drawn = Result<(), DrawingAreaErrorKind<std::io::Error>>;

/// The SVG of a `width` x `height` figure drawn by `draw`, or a line saying why it failed
/// (a figure that cannot be drawn does not cost the page).
pub fn figure(width: u32, height: u32, draw: impl FnOnce(&Area) -> Drawn) -> String {
    let mut svg = String::new();
    let result = {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE)
            .and_then(|_| draw(&root))
            .and_then(|_| root.present())
    };
    match result {
        Ok(()) => svg,
        Err(e) => format!(
            "<p class=\"error\">figure not drawn: {}</p>",
            super::page::escape(&e.to_string())
        ),
    }
}

/// A range that plotters can draw: widened when empty or not finite.
pub fn span(lo: f64, hi: f64) -> std::ops::Range<f64> {
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) if hi > lo => lo..hi,
        (true, true) => lo - 0.5..lo + 0.5,
        _ => 0.0..1.0,
    }
}

/// A horizontal bar chart on a segmented y axis lists its items from the top (as the
/// tables beside it): the segment of item `k` of `n`.
pub fn row_of(n: usize, k: usize) -> usize {
    n - 1 - k
}

/// The y label of such a chart at `v`: the name of the item drawn there.
pub fn row_label(names: &[String], v: &SegmentValue<usize>) -> String {
    match v {
        SegmentValue::CenterOf(i) => names
            .len()
            .checked_sub(1 + *i)
            .and_then(|k| names.get(k))
            .cloned()
            .unwrap_or_default(),
        _ => String::new(),
    }
}

pub const NORMAL_LIGHT: RGBColor = RGBColor(230, 140, 40);
pub const LOW_LIGHT: RGBColor = RGBColor(40, 60, 150);
pub const TRUE_POSE: RGBColor = RGBColor(90, 90, 90);
pub const ESTIMATE: RGBColor = RGBColor(30, 110, 220);
pub const GRASP_AXIS: RGBColor = RGBColor(220, 40, 40);
pub const TCP_PATH: RGBColor = RGBColor(40, 160, 70);

/// The colour of a lighting condition (`normal`, `low`).
pub fn lighting_colour(lighting: &str) -> RGBColor {
    if lighting == "low" {
        LOW_LIGHT
    } else {
        NORMAL_LIGHT
    }
}

/// The CSS colour of a plotters colour (for the HTML legends beside the figures).
pub fn css(c: RGBColor) -> String {
    format!("rgb({},{},{})", c.0, c.1, c.2)
}
