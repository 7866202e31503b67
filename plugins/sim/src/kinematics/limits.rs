//! Joint position and speed limits and the Cartesian workspace box of the simulated arm.
//!
//! Values: the ROS universal_robot description (ROBOT_PROTOCOLS.md): positions +-360 deg,
//! elbow +-180 deg; speeds 120 deg/s for base and shoulder, 180 deg/s for the others.

use super::Joints;
use super::ik::wrap;
use nalgebra::Vector3;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct JointLimits {
    pub min: Joints,
    pub max: Joints,
    /// Maximum joint speed, rad/s.
    pub speed: Joints,
}

impl Default for JointLimits {
    fn default() -> Self {
        let full = 2.0 * PI;
        let slow = 120f64.to_radians();
        let fast = 180f64.to_radians();
        JointLimits {
            min: [-full, -full, -PI, -full, -full, -full],
            max: [full, full, PI, full, full, full],
            speed: [slow, slow, fast, fast, fast, fast],
        }
    }
}

impl JointLimits {
    /// The first joint outside its position range, as (index, value).
    pub fn violation(&self, q: &Joints) -> Option<(usize, f64)> {
        (0..6)
            .find(|&i| !(self.min[i]..=self.max[i]).contains(&q[i]))
            .map(|i| (i, q[i]))
    }

    /// The factor (<= 1) by which `qd` must be scaled to respect the speed limits.
    pub fn speed_scale(&self, qd: &Joints) -> f64 {
        (0..6)
            .map(|i| {
                if qd[i].abs() > self.speed[i] {
                    self.speed[i] / qd[i].abs()
                } else {
                    1.0
                }
            })
            .fold(1.0, f64::min)
    }

    /// Moves an IK solution (angles in (-pi, pi]) by multiples of 2 pi to lie nearest to
    /// `current`, within the limits; `None` if some joint cannot be placed within them.
    pub fn nearest_equivalent(&self, solution: &Joints, current: &Joints) -> Option<Joints> {
        let mut out = [0.0; 6];
        for i in 0..6 {
            let base = current[i] + wrap(solution[i] - current[i]);
            let candidates = [base, base - 2.0 * PI, base + 2.0 * PI];
            out[i] = candidates
                .into_iter()
                .filter(|c| (self.min[i]..=self.max[i]).contains(c))
                .min_by(|a, b| (a - current[i]).abs().total_cmp(&(b - current[i]).abs()))?;
        }
        Some(out)
    }

    /// Among IK solutions, the one nearest to `current` (weighted joint distance; the big
    /// joints count more as moving them sweeps the whole arm) that respects the limits.
    pub fn pick_nearest(&self, solutions: &[Joints], current: &Joints) -> Option<Joints> {
        const WEIGHTS: [f64; 6] = [3.0, 3.0, 2.0, 1.0, 1.0, 1.0];
        solutions
            .iter()
            .filter_map(|s| self.nearest_equivalent(s, current))
            .map(|s| {
                let cost: f64 = (0..6).map(|i| WEIGHTS[i] * (s[i] - current[i]).abs()).sum();
                (cost, s)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, s)| s)
    }
}

/// Axis-aligned box (base frame, metres) that the TCP must stay in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Workspace {
    pub min: Vector3<f64>,
    pub max: Vector3<f64>,
}

impl Default for Workspace {
    /// In front of and beside the base, above the table top (z = 0) by 2 cm so that the
    /// fingertips never enter the table.
    fn default() -> Self {
        Workspace {
            min: Vector3::new(-1.2, -1.2, 0.02),
            max: Vector3::new(1.2, 1.2, 1.2),
        }
    }
}

impl Workspace {
    pub fn from_list(v: &[f64]) -> Result<Self, String> {
        if v.len() != 6 {
            return Err(format!(
                "must be 6 numbers [xmin, xmax, ymin, ymax, zmin, zmax], got {}",
                v.len()
            ));
        }
        let ws = Workspace {
            min: Vector3::new(v[0], v[2], v[4]),
            max: Vector3::new(v[1], v[3], v[5]),
        };
        if (0..3).any(|i| ws.min[i] >= ws.max[i]) {
            return Err(format!("must have every min below its max, got {v:?}"));
        }
        Ok(ws)
    }

    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] - 1e-9 && p[i] <= self.max[i] + 1e-9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elbow_limit_is_half_a_turn() {
        let limits = JointLimits::default();
        assert_eq!(limits.violation(&[0.0, 0.0, 3.0, 0.0, 0.0, 0.0]), None);
        assert_eq!(
            limits.violation(&[0.0, 0.0, 3.2, 0.0, 0.0, 0.0]),
            Some((2, 3.2))
        );
        assert_eq!(
            limits.violation(&[6.4, 0.0, 0.0, 0.0, 0.0, 0.0]),
            Some((0, 6.4))
        );
    }

    #[test]
    fn speed_scale_respects_the_slowest_joint() {
        let limits = JointLimits::default();
        let qd = [4.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let s = limits.speed_scale(&qd);
        assert!((s - 120f64.to_radians() / 4.0).abs() < 1e-12);
    }

    #[test]
    fn nearest_equivalent_unwraps_to_the_current_turn() {
        let limits = JointLimits::default();
        let current = [6.0, 0.0, 0.0, 0.0, 0.0, -6.0];
        let s = limits
            .nearest_equivalent(&[-0.2, 0.1, 0.1, 0.1, 0.1, 0.2], &current)
            .expect("within limits");
        assert!((s[0] - (2.0 * PI - 0.2)).abs() < 1e-12);
        assert!((s[5] - (0.2 - 2.0 * PI)).abs() < 1e-12);
    }

    #[test]
    fn workspace_rejects_malformed_lists() {
        assert!(Workspace::from_list(&[0.0, 1.0]).is_err());
        assert!(Workspace::from_list(&[1.0, 0.0, 0.0, 1.0, 0.0, 1.0]).is_err());
        let ws = Workspace::from_list(&[0.0, 1.0, -1.0, 1.0, 0.0, 1.0]).expect("valid");
        assert!(ws.contains(&Vector3::new(0.5, 0.0, 0.5)));
        assert!(!ws.contains(&Vector3::new(0.5, 0.0, -0.1)));
    }
}
