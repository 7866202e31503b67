//! One grasp attempt seen from above: the object's true footprint (its bounding box in the
//! work plane) where it lay before the grasp, the sequencer's estimate of it (centre, sides,
//! long axis at right angles to the planned closing axis), the hand's closing axis at the
//! grasp and the TCP's path to it. World x, y in cm around the true centre.

use super::svg::{self, ESTIMATE, GRASP_AXIS, TCP_PATH, TRUE_POSE};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use serde_json::Value;

/// Half the side of the square shown, metres.
const HALF_VIEW_M: f64 = 0.12;

fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default()
}

/// The corners of a `long` x `short` rectangle at (x, y) with its first side at `yaw_deg`,
/// relative to `origin`, in cm.
fn rectangle(
    origin: (f64, f64),
    (x, y): (f64, f64),
    yaw_deg: f64,
    (long, short): (f64, f64),
) -> Vec<(f64, f64)> {
    let (s, c) = yaw_deg.to_radians().sin_cos();
    [
        (1.0, 1.0),
        (-1.0, 1.0),
        (-1.0, -1.0),
        (1.0, -1.0),
        (1.0, 1.0),
    ]
    .iter()
    .map(|(a, b)| {
        let (u, v) = (a * long / 2.0, b * short / 2.0);
        (
            (x + c * u - s * v - origin.0) * 100.0,
            (y + s * u + c * v - origin.1) * 100.0,
        )
    })
    .collect()
}

/// The picture of `grasp` (a record of the report's `grasps`), with the sequencer's
/// `attempt` record for it (its estimate) and the TCP path (world x, y in metres).
pub fn figure(grasp: &Value, attempt: Option<&Value>, path: &[(f64, f64)]) -> String {
    let object = nums(&grasp["object_pose"]);
    let tcp = nums(&grasp["tcp_pose"]);
    let size = nums(&grasp["size_cm"]);
    if object.len() < 4 || tcp.len() < 4 || size.len() < 2 {
        return "<p class=\"error\">no poses in this grasp record</p>".into();
    }
    let origin = (object[0], object[1]);
    let half = HALF_VIEW_M * 100.0;
    let inside = |p: &(f64, f64)| p.0.abs() <= half && p.1.abs() <= half;
    svg::figure(250, 250, |root| {
        let mut chart = ChartBuilder::on(root)
            .margin(6)
            .x_label_area_size(22)
            .y_label_area_size(30)
            .build_cartesian_2d(-half..half, -half..half)?;
        chart
            .configure_mesh()
            .x_labels(5)
            .y_labels(5)
            .light_line_style(WHITE)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(("sans-serif", 11))
            .draw()?;
        let truth = rectangle(
            origin,
            origin,
            object[3],
            (size[0] / 100.0, size[1] / 100.0),
        );
        chart.draw_series(std::iter::once(Polygon::new(
            truth.clone(),
            TRUE_POSE.mix(0.25).filled(),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            truth,
            TRUE_POSE.stroke_width(2),
        )))?;
        chart.draw_series(std::iter::once(Cross::new(
            (0.0, 0.0),
            4,
            TRUE_POSE.stroke_width(2),
        )))?;
        // The TCP path: the segments whose both ends are in view.
        let local: Vec<(f64, f64)> = path
            .iter()
            .map(|(x, y)| ((x - origin.0) * 100.0, (y - origin.1) * 100.0))
            .collect();
        chart.draw_series(
            local
                .windows(2)
                .filter(|w| inside(&w[0]) && inside(&w[1]))
                .map(|w| PathElement::new(vec![w[0], w[1]], TCP_PATH.stroke_width(1))),
        )?;
        if let Some(estimate) = attempt {
            let xy = nums(&estimate["xy"]);
            let sides = nums(&estimate["size_cm"]);
            if let (true, Some(axis)) = (
                xy.len() == 2 && sides.len() == 2,
                estimate["axis_deg"].as_f64(),
            ) {
                let corners = rectangle(
                    origin,
                    (xy[0], xy[1]),
                    axis + 90.0,
                    (sides[0] / 100.0, sides[1] / 100.0),
                );
                chart.draw_series(std::iter::once(DashedPathElement::new(
                    corners,
                    5,
                    3,
                    ESTIMATE.stroke_width(2),
                )))?;
                let centre = ((xy[0] - origin.0) * 100.0, (xy[1] - origin.1) * 100.0);
                chart.draw_series(std::iter::once(Circle::new(centre, 3, ESTIMATE.filled())))?;
            }
        }
        // The closing axis through the TCP, a little longer than the object's short side.
        let (s, c) = tcp[3].to_radians().sin_cos();
        let reach = size[1] / 2.0 + 2.0;
        let at = ((tcp[0] - origin.0) * 100.0, (tcp[1] - origin.1) * 100.0);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![
                (at.0 - c * reach, at.1 - s * reach),
                (at.0 + c * reach, at.1 + s * reach),
            ],
            GRASP_AXIS.stroke_width(2),
        )))?;
        chart.draw_series(std::iter::once(Circle::new(at, 3, GRASP_AXIS.filled())))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rectangle_turned_a_quarter_swaps_its_sides() {
        let r = rectangle((0.7, 0.0), (0.7, 0.0), 90.0, (0.15, 0.10));
        // First corner: +long along y, +short along -x.
        assert!(
            (r[0].0 + 5.0).abs() < 1e-9 && (r[0].1 - 7.5).abs() < 1e-9,
            "{r:?}"
        );
        assert_eq!(r.first(), r.last());
    }
}
