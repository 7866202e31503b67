//! The camera trajectory: stamped poses in time order, interpolated on SE(3), with a bound
//! on the gap between the two poses that bracket a time.

use flowgrasp_engine::payload::{Pose, StampedPose};

#[derive(Default)]
pub struct Trajectory {
    poses: Vec<StampedPose>,
}

/// Why there is no pose at a time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseGap {
    /// Before the first or after the last pose (or no poses).
    Outside {
        t: u64,
        first: Option<u64>,
        last: Option<u64>,
    },
    /// The bracketing poses are further apart than allowed.
    Gap { t: u64, from: u64, to: u64 },
}

impl std::fmt::Display for PoseGap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PoseGap::Outside {
                t,
                first: Some(a),
                last: Some(b),
            } => write!(f, "no camera pose at t = {t} µs: poses cover {a}..{b} µs"),
            PoseGap::Outside { t, .. } => {
                write!(f, "no camera pose at t = {t} µs: no poses received")
            }
            PoseGap::Gap { t, from, to } => write!(
                f,
                "no camera pose at t = {t} µs: the poses jump from {from} to {to} µs"
            ),
        }
    }
}

impl Trajectory {
    /// Adds poses (any order; kept sorted, a repeated stamp replaces the older pose).
    pub fn extend(&mut self, poses: &[StampedPose]) {
        for p in poses {
            match self.poses.binary_search_by_key(&p.t, |q| q.t) {
                Ok(i) => self.poses[i] = *p,
                Err(i) => self.poses.insert(i, *p),
            }
        }
    }

    pub fn last_time(&self) -> Option<u64> {
        self.poses.last().map(|p| p.t)
    }

    /// The pose at `t`, interpolated between the bracketing poses if they are at most
    /// `max_gap_us` apart.
    pub fn at(&self, t: u64, max_gap_us: u64) -> Result<Pose, PoseGap> {
        let outside = PoseGap::Outside {
            t,
            first: self.poses.first().map(|p| p.t),
            last: self.last_time(),
        };
        let i = self.poses.partition_point(|p| p.t <= t);
        if i == 0 {
            return Err(outside);
        }
        let a = &self.poses[i - 1];
        if a.t == t {
            return Ok(a.pose);
        }
        let Some(b) = self.poses.get(i) else {
            return Err(outside);
        };
        if b.t - a.t > max_gap_us {
            return Err(PoseGap::Gap {
                t,
                from: a.t,
                to: b.t,
            });
        }
        Ok(StampedPose::interpolate(a, b, t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn at(t: u64, x: f64) -> StampedPose {
        StampedPose {
            t,
            pose: Pose::from_parts(Translation3::new(x, 0.0, 0.0), UnitQuaternion::identity()),
        }
    }

    #[test]
    fn interpolates_and_names_gaps() {
        let mut tr = Trajectory::default();
        assert!(matches!(
            tr.at(5, 10),
            Err(PoseGap::Outside { first: None, .. })
        ));
        tr.extend(&[at(100, 1.0), at(0, 0.0), at(1000, 2.0)]);
        assert!((tr.at(50, 200).unwrap().translation.x - 0.5).abs() < 1e-12);
        assert_eq!(tr.at(100, 0).unwrap().translation.x, 1.0);
        let gap = tr.at(500, 200).unwrap_err();
        assert_eq!(
            gap,
            PoseGap::Gap {
                t: 500,
                from: 100,
                to: 1000
            }
        );
        assert!(gap.to_string().contains("jump from 100 to 1000"));
        assert!(tr.at(2000, 10_000).is_err());
    }
}
