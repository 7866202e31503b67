//! Voting plane by plane against the plain order: event by event, each event into every
//! plane of a whole DSI, as EMVS states it.

use super::*;
use crate::emvs::plane::Kernels;
use crate::emvs::poses::Trajectory;
use crate::synthetic::{box_edges, scan_events};

/// The maxima of voting `dsi`'s rays event by event into a whole DSI (pixel-major).
fn event_by_event(dsi: &Dsi) -> (Vec<f32>, Vec<u16>) {
    let (w, h, n) = (dsi.width, dsi.height, dsi.count);
    let mut votes = vec![0f32; w * h * n];
    let mut start = 0;
    for (packet, &end) in dsi.packet_ends.iter().enumerate() {
        for e in start..end {
            for k in 0..n {
                let Affine { a, bx, by } = dsi.coefficients[packet * n + k];
                let (xi, yi) = (dsi.x0[e] * a + bx, dsi.y0[e] * a + by);
                if !(xi >= 0.0 && yi >= 0.0 && xi < (w - 1) as f32 && yi < (h - 1) as f32) {
                    continue;
                }
                let (xf, yf) = (xi.floor(), yi.floor());
                let (dx, dy) = (xi - xf, yi - yf);
                let voxel = |x: usize, y: usize| (y * w + x) * n + k;
                let (x, y) = (xf as usize, yf as usize);
                votes[voxel(x, y)] += (1.0 - dx) * (1.0 - dy);
                votes[voxel(x + 1, y)] += dx * (1.0 - dy);
                votes[voxel(x, y + 1)] += (1.0 - dx) * dy;
                votes[voxel(x + 1, y + 1)] += dx * dy;
            }
        }
        start = end;
    }
    let mut best = vec![0f32; w * h];
    let mut index = vec![0u16; w * h];
    for (i, planes) in votes.chunks_exact(n).enumerate() {
        for (k, &v) in planes.iter().enumerate() {
            if v > best[i] {
                best[i] = v;
                index[i] = (dsi.first + k) as u16;
            }
        }
    }
    (best, index)
}

#[test]
fn plane_by_plane_votes_equal_event_by_event_votes() {
    let camera = CameraGeometry::davis346_ideal();
    let (events, poses) = scan_events(&camera, &box_edges());
    let events: Vec<_> = events.into_iter().step_by(3).collect();
    let mut trajectory = Trajectory::default();
    trajectory.extend(&poses);
    let bearings = bearing_table(&camera);
    let reference = trajectory.at(500_000, 100_000).unwrap();
    let w = camera.resolution.width as usize;
    for (first, count) in [(0, 40), (13, 17)] {
        let mut dsi = Dsi::new(&camera, &reference, 40, first, count, 0.4, 1.5);
        for packet in events.chunks(700) {
            let pose = trajectory.at(packet[packet.len() / 2].t, 100_000).unwrap();
            let rays = packet
                .iter()
                .map(|e| bearings[e.y as usize * w + e.x as usize]);
            dsi.add_packet(&pose, rays);
        }
        assert!(dsi.x0.len() > 10_000, "{} rays", dsi.x0.len());
        let (want_best, want_index) = event_by_event(&dsi);
        assert!(want_best.iter().filter(|v| **v > 0.0).count() > 5_000);
        for kernels in Kernels::available() {
            let (best, index) = dsi.maxima_with(kernels);
            assert!(
                best.iter()
                    .zip(&want_best)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "votes differ for planes {first}+{count} with {kernels:?}"
            );
            assert_eq!(index, want_index, "planes {first}+{count} with {kernels:?}");
        }
    }
}
