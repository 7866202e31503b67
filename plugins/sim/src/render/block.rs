//! One block of image rows in one pass: each row is traced at its pixel centres, and the row
//! above it is resolved as soon as its lower neighbour is known: a pixel whose neighbour
//! (left, right, up or down) shows another surface gets four rotated-grid sub-samples, then
//! the row's logarithms are taken. A block traces one row beyond each of its ends (surface
//! keys only) so that it needs nothing from the others: the frame is the same whatever the
//! blocks.

use super::log::ln_row;
use super::trace::{Hit, Row, TraceEnv};
use flowgrasp_engine::Intrinsics;
use nalgebra::{Rotation3, Vector3};
use std::ops::Range;

/// Rotated-grid super-sampling pattern (4 samples) of edge pixels.
const OFFSETS: [(f64, f64); 4] = [
    (-0.125, -0.375),
    (0.375, -0.125),
    (0.125, 0.375),
    (-0.375, 0.125),
];

/// The camera's pixel grid: bearing x of each column, y of each row (depth 1).
pub(super) struct Grid<'a> {
    pub intrinsics: &'a Intrinsics,
    pub columns: &'a [f64],
    pub rows: &'a [f64],
}

/// The block's outputs, rows `rows` of the frame (row-major, the block's rows only).
pub(super) struct BlockOut<'a> {
    pub intensity: &'a mut [f32],
    pub log: &'a mut [f32],
    pub object: &'a mut [u16],
}

/// A traced row: its rays and spans, and the surface key of every pixel centre.
#[derive(Default)]
struct Traced {
    /// The image row held (usize::MAX: none yet).
    v: usize,
    row: Row,
    keys: Vec<u16>,
}

/// Renders `rows` into `out`; returns the smallest depth of a world-fixed surface there.
pub(super) fn render_block(
    env: &TraceEnv,
    rotation: &Rotation3<f64>,
    grid: &Grid,
    log_eps: f32,
    rows: Range<usize>,
    out: BlockOut,
) -> f64 {
    let (w, h) = (grid.columns.len(), grid.rows.len());
    let m = rotation.matrix();
    // The ray through (x, y, 1) is x * column 0 + (y * column 1 + column 2): along a row
    // only x changes.
    let along: Vector3<f64> = m.column(0).into();
    // Rows v - 1, v and v + 1 by v % 3; `v` marks which row a slot holds.
    let mut ring: [Traced; 3] = std::array::from_fn(|_| Traced {
        v: usize::MAX,
        ..Traced::default()
    });
    let mut min_depth = f64::INFINITY;
    let first = rows.start.saturating_sub(1);
    let last = (rows.end + 1).min(h);
    for v in first..last {
        let traced = &mut ring[v % 3];
        traced.v = v;
        let start: Vector3<f64> = m.column(1) * grid.rows[v] + m.column(2);
        env.row(v as i32, start, along, &mut traced.row);
        traced.keys.resize(w, 0);
        let local = rows.contains(&v).then(|| (v - rows.start) * w);
        for (u, &x) in grid.columns.iter().enumerate() {
            let hit: Hit = env.trace_in_row(&traced.row, u as i32, x);
            traced.keys[u] = hit.key;
            if let Some(offset) = local {
                out.intensity[offset + u] = hit.radiance as f32;
                out.object[offset + u] = hit.object;
                if !hit.held {
                    min_depth = min_depth.min(hit.depth);
                }
            }
        }
        // Row v - 1 has both neighbours now; the last image row has no lower one.
        let mut resolve = |r: usize| {
            let offset = (r - rows.start) * w;
            let line = offset..offset + w;
            // Beyond the image's top and bottom a pixel is compared with itself.
            let [up, mid, down] = [r.wrapping_sub(1), r, r + 1].map(|k| {
                let slot = &ring[k % 3];
                if slot.v == k { slot } else { &ring[r % 3] }
            });
            supersample_edges(
                env,
                rotation,
                grid,
                r,
                [up, mid, down],
                &mut out.intensity[line.clone()],
            );
            ln_row(&out.intensity[line.clone()], log_eps, &mut out.log[line]);
        };
        if v >= 1 && rows.contains(&(v - 1)) {
            resolve(v - 1);
        }
        if v + 1 == h && rows.contains(&v) {
            resolve(v);
        }
    }
    min_depth
}

/// Replaces the centre radiance of the edge pixels of row `v` by the mean of four sub-samples.
fn supersample_edges(
    env: &TraceEnv,
    rotation: &Rotation3<f64>,
    grid: &Grid,
    v: usize,
    [up, mid, down]: [&Traced; 3],
    intensity: &mut [f32],
) {
    let keys = &mid.keys;
    let w = keys.len();
    for u in 0..w {
        let key = keys[u];
        let edge = (u + 1 < w && keys[u + 1] != key)
            || (u > 0 && keys[u - 1] != key)
            || up.keys[u] != key
            || down.keys[u] != key;
        if !edge {
            continue;
        }
        let mut sum = 0.0;
        for (du, dv) in OFFSETS {
            let b = grid.intrinsics.back_project(u as f64 + du, v as f64 + dv);
            sum += env.trace(&mid.row, u as i32, &(rotation * b)).radiance;
        }
        intensity[u] = (sum / 4.0) as f32;
    }
}
