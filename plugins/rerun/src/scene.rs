//! What perception sees: clusters (one colour per stable id), the servo's target and its
//! track, the principal axis it aligned on, EMVS's depth and cloud, objects and grasps.

use crate::entities as e;
use crate::log::{boxes, pinhole, transform};
use crate::stream::Recorder;
use flowgrasp_engine::OpError;
use flowgrasp_engine::camera::CameraGeometry;
use flowgrasp_engine::payload::{Cluster, DepthMap, GraspPlan, ObjectEstimate, PointCloud, Record};
use re_sdk_types::archetypes::{
    Boxes2D, Boxes3D, Clear, DepthImage, LineStrips2D, LineStrips3D, Points2D, Points3D, Scalars,
    TextLog, TransformAxes3D,
};
use re_sdk_types::components::Color;
use re_sdk_types::datatypes::ChannelDatatype;
use serde_json::Value;

fn target_colour() -> Color {
    Color::from_rgb(255, 0, 255)
}
/// A cluster nearer than this to the servo's target pixel is the target.
const TARGET_RADIUS_PX: f64 = 40.0;
/// Half length of a principal axis drawn in the image (px) and on the table (m).
const AXIS_HALF_PX: f64 = 30.0;
const AXIS_HALF_M: f64 = 0.08;

/// The target the sequencer is on, from its progress records.
#[derive(Debug, Default)]
pub struct SceneState {
    target: Option<u64>,
    target_pixel: Option<[f64; 2]>,
    track: Vec<[f32; 2]>,
    truth: Option<Vec<ObjectEstimate>>,
}

fn pixel_of(v: &Value) -> Option<[f64; 2]> {
    Some([v.get(0)?.as_f64()?, v.get(1)?.as_f64()?])
}

impl SceneState {
    /// Cluster centres and the boxes of their events, class id = cluster id; the one nearest
    /// the target pixel is drawn again as the target.
    pub fn clusters(&self, out: &Recorder, t: u64, clusters: &[Cluster]) -> Result<(), OpError> {
        out.at(t);
        let ids: Vec<u16> = clusters.iter().map(|c| c.id as u16).collect();
        let centres: Vec<[f32; 2]> = clusters
            .iter()
            .map(|c| [c.centroid[0] as f32, c.centroid[1] as f32])
            .collect();
        let labels = clusters.iter().map(|c| format!("{} ({} ev)", c.id, c.size));
        out.log(
            e::CLUSTERS,
            &Points2D::new(centres.iter().copied())
                .with_class_ids(ids.iter().copied())
                .with_labels(labels)
                .with_radii([3.0]),
        )?;
        let extents: Vec<(u16, [f32; 2], [f32; 2])> = clusters
            .iter()
            .filter_map(|c| {
                let xs = c.events.iter().map(|ev| ev.x as f32);
                let ys = c.events.iter().map(|ev| ev.y as f32);
                let (x0, x1) = (xs.clone().reduce(f32::min)?, xs.reduce(f32::max)?);
                let (y0, y1) = (ys.clone().reduce(f32::min)?, ys.reduce(f32::max)?);
                Some((c.id as u16, [x0, y0], [x1 - x0 + 1.0, y1 - y0 + 1.0]))
            })
            .collect();
        out.log(
            e::CLUSTER_BOXES,
            &Boxes2D::from_mins_and_sizes(extents.iter().map(|x| x.1), extents.iter().map(|x| x.2))
                .with_class_ids(extents.iter().map(|x| x.0)),
        )?;
        let axes: Vec<(u16, [[f32; 2]; 2])> = clusters
            .iter()
            .filter_map(|c| {
                let a = c.orientation_deg?.to_radians();
                let (dx, dy) = (a.cos() * AXIS_HALF_PX, a.sin() * AXIS_HALF_PX);
                let [x, y] = c.centroid;
                let ends = [[x - dx, y - dy], [x + dx, y + dy]].map(|p| p.map(|v| v as f32));
                Some((c.id as u16, ends))
            })
            .collect();
        if !axes.is_empty() {
            out.log(
                e::CLUSTER_AXES,
                &LineStrips2D::new(axes.iter().map(|a| a.1))
                    .with_class_ids(axes.iter().map(|a| a.0)),
            )?;
        }
        let Some([tx, ty]) = self.target_pixel else {
            return Ok(());
        };
        let nearest = clusters
            .iter()
            .map(|c| (c, (c.centroid[0] - tx).hypot(c.centroid[1] - ty)))
            .filter(|(_, d)| *d < TARGET_RADIUS_PX)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match nearest {
            Some((c, _)) => {
                let label = match self.target {
                    Some(n) => format!("target: object {n}, cluster {}", c.id),
                    None => format!("target: cluster {}", c.id),
                };
                out.log(
                    e::TARGET,
                    &Points2D::new([[c.centroid[0] as f32, c.centroid[1] as f32]])
                        .with_colors([target_colour()])
                        .with_radii([8.0])
                        .with_labels([label]),
                )
            }
            None => out.log(e::TARGET, &Clear::flat()),
        }
    }

    /// Text per record (servo records, 4 per second, feed the track instead); the target
    /// pixel and track from `target` and `servo` records; the aligned axis in the world.
    pub fn progress(
        &mut self,
        out: &Recorder,
        time: u64,
        records: &[Record],
        camera: Option<&CameraGeometry>,
    ) -> Result<(), OpError> {
        for record in records {
            let r = &record.0;
            out.at(r["t"].as_u64().unwrap_or(time));
            let kind = r["type"].as_str().unwrap_or("record");
            match kind {
                "servo" => {
                    if let (Some(k), Some(err)) = (camera, pixel_of(&r["error_px"])) {
                        let k = &k.intrinsics;
                        self.follow(out, [k.cx + err[0], k.cy + err[1]])?;
                    }
                    continue;
                }
                "target" => {
                    self.target = r["object"].as_u64();
                    self.track.clear();
                    if let Some(pixel) = pixel_of(&r["pixel"]) {
                        self.follow(out, pixel)?;
                    }
                }
                "aligned" => aligned(out, r)?,
                "attempt" | "skip" | "lost" | "sequence_done" => {
                    self.target = None;
                    self.target_pixel = None;
                    self.track.clear();
                    out.log(e::TARGET, &Clear::flat())?;
                    out.log(e::TRACK, &Clear::flat())?;
                }
                _ => {}
            }
            let level = match kind {
                "skip" | "lost" | "timeout" | "carry_failed" | "rejected_registrations" => "WARN",
                _ => "INFO",
            };
            let line = flowgrasp_operators::sink_log::line(time, r);
            out.log(e::PROGRESS_LOG, &TextLog::new(line).with_level(level))?;
        }
        Ok(())
    }

    fn follow(&mut self, out: &Recorder, pixel: [f64; 2]) -> Result<(), OpError> {
        self.target_pixel = Some(pixel);
        self.track.push([pixel[0] as f32, pixel[1] as f32]);
        out.log(
            e::TRACK,
            &LineStrips2D::new([self.track.iter().copied()]).with_colors([target_colour()]),
        )
    }

    /// True object poses, logged when they change (they move only in the hand).
    pub fn truth(
        &mut self,
        out: &Recorder,
        t: u64,
        objects: Vec<ObjectEstimate>,
    ) -> Result<(), OpError> {
        if self.truth.as_ref() == Some(&objects) {
            return Ok(());
        }
        out.at(t);
        out.log(
            e::TRUTH,
            &boxes(&objects).with_colors([Color::from_rgb(0, 170, 0)]),
        )?;
        self.truth = Some(objects);
        Ok(())
    }
}

/// The heat-map centre of the target's corners (SAVE).
pub fn corner_centre(out: &Recorder, t: u64, centres: &[Cluster]) -> Result<(), OpError> {
    out.at(t);
    let positions = centres
        .iter()
        .map(|c| [c.centroid[0] as f32, c.centroid[1] as f32]);
    out.log(
        e::CORNER_CENTRE,
        &Points2D::new(positions)
            .with_colors([Color::from_rgb(255, 170, 0)])
            .with_radii([5.0]),
    )
}

/// The target's centre on the table and the principal axis the hand closes across.
fn aligned(out: &Recorder, r: &Value) -> Result<(), OpError> {
    let (Some([x, y]), Some(top), Some(axis)) = (
        pixel_of(&r["xy"]),
        r["top"].as_f64(),
        r["axis_deg"].as_f64(),
    ) else {
        return Ok(());
    };
    let a = axis.to_radians();
    let (dx, dy) = (a.cos() * AXIS_HALF_M, a.sin() * AXIS_HALF_M);
    let ends = [[x - dx, y - dy, top], [x + dx, y + dy, top]].map(|p| p.map(|v| v as f32));
    out.log(
        e::TARGET_CENTRE,
        &Points3D::new([[x as f32, y as f32, top as f32]])
            .with_colors([target_colour()])
            .with_radii([0.006]),
    )?;
    out.log(
        e::TARGET_AXIS,
        &LineStrips3D::new([ends]).with_colors([target_colour()]),
    )
}

/// The depth map on its reference view (pose and pinhole, scaled to the map's size).
pub fn depth_map(
    out: &Recorder,
    t: u64,
    map: &DepthMap,
    camera: Option<&CameraGeometry>,
) -> Result<(), OpError> {
    out.at(t);
    out.log(e::DEPTH_VIEW, &transform(&map.reference))?;
    if let Some(camera) = camera {
        let mut scaled = camera.clone();
        let sx = map.width as f64 / camera.resolution.width.max(1) as f64;
        let sy = map.height as f64 / camera.resolution.height.max(1) as f64;
        let k = &mut scaled.intrinsics;
        (k.fx, k.cx, k.fy, k.cy) = (k.fx * sx, k.cx * sx, k.fy * sy, k.cy * sy);
        scaled.resolution.width = map.width;
        scaled.resolution.height = map.height;
        out.log(e::DEPTH_VIEW, &pinhole(&scaled))?;
    }
    let bytes: Vec<u8> = map.depth.iter().flat_map(|d| d.to_le_bytes()).collect();
    let image = DepthImage::from_data_type_and_bytes(
        bytes,
        [map.width as u32, map.height as u32],
        ChannelDatatype::F32,
    )
    .with_meter(1.0);
    out.log(e::DEPTH, &image)
}

pub fn cloud(out: &Recorder, t: u64, cloud: &PointCloud) -> Result<(), OpError> {
    out.at(t);
    let points = cloud.points.iter().map(|p| p.map(|v| v as f32));
    out.log(
        e::CLOUD,
        &Points3D::new(points)
            .with_colors([Color::from_rgb(60, 120, 220)])
            .with_radii([0.002]),
    )
}

/// The latest plan: the TCP pose to close at, and the fingers' opening across its x axis
/// (the hand closes along the tool's x: operators/src/control/barrett.rs).
pub fn grasps(out: &Recorder, t: u64, plans: &[GraspPlan]) -> Result<(), OpError> {
    out.at(t);
    for plan in plans {
        out.log(e::GRASP, &transform(&plan.pose))?;
        out.log(e::GRASP, &TransformAxes3D::new(0.08))?;
        out.log(
            e::GRASP_OPENING,
            &Boxes3D::from_half_sizes([[(plan.aperture / 2.0) as f32, 0.004, 0.02]])
                .with_colors([Color::from_rgb(255, 140, 0)])
                .with_labels([format!("grasp object {}", plan.object)]),
        )?;
        out.log(e::APERTURE, &Scalars::single(plan.aperture))?;
        out.log(e::SPREAD, &Scalars::single(plan.spread))?;
    }
    Ok(())
}
