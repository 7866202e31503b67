//! Hand-eye calibration from sightings of a fixture at a known place: the camera's mounting
//! as the software believes it (`believed`, camera in the TCP frame) differs from the true
//! one by E = believed * true^-1, a small rigid motion in the TCP frame. A point P that the
//! true camera sees is placed by the software at P' = T E T^-1 P (T: the TCP pose), so to
//! first order P' - P = R (w x R^T (P - o)) + R t, with (w, t) the rotation vector and
//! translation of E, R and o the TCP's rotation and position. Each sighting (a scan from one
//! TCP pose, the fixture's estimated centre and yaw) gives two equations in x, y and one in
//! yaw (the world z component of R w); sightings from several heights separate tilt from
//! offset. The offset along the tool axis only changes depth and cannot be seen in x, y:
//! the minimum-norm solution leaves it at zero.

use flowgrasp_engine::payload::Pose;
use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3,
};

use super::geometry::wrap_half_pi;

/// One scan of the fixture: the TCP pose it was seen from (the mean over the scan) and the
/// fixture's estimated centre (world) and yaw (radians).
#[derive(Clone, Copy, Debug)]
pub struct Sighting {
    pub tcp: Pose,
    pub centre: Point3<f64>,
    pub yaw: f64,
}

/// The fixture's true centre (world) and yaw.
#[derive(Clone, Copy, Debug)]
pub struct Fixture {
    pub centre: Point3<f64>,
    pub yaw: f64,
}

/// Result of a calibration.
#[derive(Clone, Debug)]
pub struct HandEyeFit {
    /// The calibrated camera pose in the TCP frame.
    pub hand_eye: Pose,
    /// Root-mean-square horizontal error of the sightings before and after the fit, metres
    /// (after: as the linear model predicts it).
    pub rms_before_m: f64,
    pub rms_after_m: f64,
    /// Sightings left out as outliers (indices), see `calibrate`.
    pub rejected: Vec<usize>,
}

/// Weight of a yaw equation against a position one: 1 rad of yaw counts as this many metres
/// (the fixture's half size, so that a yaw error moves its corners about as much).
const YAW_SCALE_M: f64 = 0.1;

/// A sighting whose residual exceeds this many times the median residual (and 1 mm) is an
/// outlier (a registration gone wrong) and left out, one at a time, while 3 remain.
const OUTLIER_FACTOR: f64 = 3.0;

/// Fits the calibration, leaving out outliers, or says why it cannot (too few sightings,
/// all from one height).
pub fn calibrate(
    believed: &Pose,
    fixture: &Fixture,
    sightings: &[Sighting],
) -> Result<HandEyeFit, String> {
    let mut kept: Vec<usize> = (0..sightings.len()).collect();
    loop {
        let used: Vec<Sighting> = kept.iter().map(|&i| sightings[i]).collect();
        let (mut fit, residuals) = fit(believed, fixture, &used)?;
        let mut sorted = residuals.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let worst = residuals
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, r)| (i, *r));
        match worst {
            Some((i, largest))
                if kept.len() > 3 && largest > (OUTLIER_FACTOR * median).max(1e-3) =>
            {
                kept.remove(i);
            }
            _ => {
                fit.rejected = (0..sightings.len()).filter(|i| !kept.contains(i)).collect();
                return Ok(fit);
            }
        }
    }
}

/// The least-squares fit over all `sightings`, with each sighting's residual (metres).
fn fit(
    believed: &Pose,
    fixture: &Fixture,
    sightings: &[Sighting],
) -> Result<(HandEyeFit, Vec<f64>), String> {
    if sightings.len() < 2 {
        return Err(format!(
            "hand-eye calibration needs sightings from at least 2 heights, got {}",
            sightings.len()
        ));
    }
    let heights: Vec<f64> = sightings.iter().map(|s| s.tcp.translation.z).collect();
    let spread = heights.iter().cloned().fold(f64::MIN, f64::max)
        - heights.iter().cloned().fold(f64::MAX, f64::min);
    if spread < 0.05 {
        return Err(format!(
            "hand-eye calibration needs sightings from heights at least 5 cm apart (tilt and offset look alike from one height), got a spread of {:.1} cm",
            spread * 100.0
        ));
    }
    let rows = 3 * sightings.len();
    let mut a = DMatrix::<f64>::zeros(rows, 6);
    let mut b = DVector::<f64>::zeros(rows);
    for (i, s) in sightings.iter().enumerate() {
        let r = s.tcp.rotation.to_rotation_matrix().into_inner();
        let d = r.transpose() * (fixture.centre - Point3::from(s.tcp.translation.vector));
        // P' - P = -R [d]x w + R t.
        let rot_part = -r * skew(&d);
        let error = s.centre - fixture.centre;
        for k in 0..2 {
            for j in 0..3 {
                a[(3 * i + k, j)] = rot_part[(k, j)];
                a[(3 * i + k, 3 + j)] = r[(k, j)];
            }
            b[3 * i + k] = error[k];
        }
        // Yaw: the cloud turns about world z by (R w)_z.
        for j in 0..3 {
            a[(3 * i + 2, j)] = YAW_SCALE_M * r[(2, j)];
        }
        b[3 * i + 2] = YAW_SCALE_M * wrap_half_pi(s.yaw - fixture.yaw);
    }
    let svd = a.clone().svd(true, true);
    let largest = svd.singular_values.max();
    let x = svd
        .solve(&b, largest * 1e-6)
        .map_err(|e| format!("hand-eye calibration: {e}"))?;
    let w = Vector3::new(x[0], x[1], x[2]);
    let t = Vector3::new(x[3], x[4], x[5]);
    let e = Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_scaled_axis(w));
    let horizontal_rms = |v: &DVector<f64>| {
        let sum: f64 = (0..sightings.len())
            .map(|i| v[3 * i].powi(2) + v[3 * i + 1].powi(2))
            .sum();
        (sum / sightings.len() as f64).sqrt()
    };
    let residual = &b - &a * &x;
    let per_sighting: Vec<f64> = (0..sightings.len())
        .map(|i| residual.rows(3 * i, 3).norm())
        .collect();
    Ok((
        HandEyeFit {
            hand_eye: e.inverse() * believed,
            rms_before_m: horizontal_rms(&b),
            rms_after_m: horizontal_rms(&residual),
            rejected: Vec::new(),
        },
        per_sighting,
    ))
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::super::geometry::tcp_down;
    use super::*;

    /// Where the software sees the fixture from `tcp` with the true and believed mountings.
    fn sighting(tcp: Pose, believed: &Pose, truth: &Pose, fixture: &Fixture) -> Sighting {
        // P' = T believed truth^-1 T^-1 P, exactly (not linearised).
        let map = tcp * believed * truth.inverse() * tcp.inverse();
        let centre = map * fixture.centre;
        let axis = map.rotation * Vector3::new(fixture.yaw.cos(), fixture.yaw.sin(), 0.0);
        Sighting {
            tcp,
            centre,
            yaw: axis.y.atan2(axis.x),
        }
    }

    #[test]
    fn recovers_a_tilted_and_offset_mounting_from_three_heights() {
        let believed = Isometry3::translation(0.0, 0.08, -0.15);
        let tilt =
            UnitQuaternion::from_euler_angles(0.4f64.to_radians(), -0.3f64.to_radians(), 0.0);
        let truth = Translation3::new(0.002, -0.0015, 0.0) * believed * tilt;
        let fixture = Fixture {
            centre: Point3::new(0.70, 0.0, 0.05),
            yaw: 0.1,
        };
        let sightings: Vec<Sighting> = [(0.70, 0.10, 0.45), (0.66, 0.06, 0.60), (0.72, 0.12, 0.75)]
            .iter()
            .map(|&(x, y, z)| sighting(tcp_down(x, y, z, 0.0), &believed, &truth, &fixture))
            .collect();
        let fit = calibrate(&believed, &fixture, &sightings).expect("fits");
        assert!(fit.rms_before_m > 0.004, "{fit:?}");
        assert!(fit.rms_after_m < 1e-4, "{fit:?}");
        let tilt_left = fit.hand_eye.rotation.angle_to(&truth.rotation).to_degrees();
        assert!(tilt_left < 0.01, "{tilt_left} deg");
        let offset_left = fit.hand_eye.translation.vector - truth.translation.vector;
        // x, y of the camera in the TCP frame within 0.1 mm; z (along the tool axis) stays.
        assert!(
            offset_left.x.abs() < 1e-4 && offset_left.y.abs() < 1e-4,
            "{offset_left:?}"
        );
    }

    #[test]
    fn a_wrong_registration_is_left_out() {
        let believed = Isometry3::translation(0.0, 0.08, -0.15);
        let tilt =
            UnitQuaternion::from_euler_angles(0.4f64.to_radians(), -0.3f64.to_radians(), 0.0);
        let truth = believed * tilt;
        let fixture = Fixture {
            centre: Point3::new(0.70, 0.0, 0.05),
            yaw: 0.1,
        };
        let mut sightings: Vec<Sighting> = [0.45, 0.55, 0.65, 0.75, 0.85]
            .iter()
            .map(|&z| sighting(tcp_down(0.7, 0.1, z, 0.0), &believed, &truth, &fixture))
            .collect();
        // The fourth scan's registration turned the box by 18 degrees.
        sightings[3].yaw += 18f64.to_radians();
        let fit = calibrate(&believed, &fixture, &sightings).expect("fits");
        assert_eq!(fit.rejected, vec![3]);
        assert!(fit.hand_eye.rotation.angle_to(&truth.rotation).to_degrees() < 0.01);
    }

    #[test]
    fn one_height_is_refused_with_the_reason() {
        let believed = Isometry3::translation(0.0, 0.08, -0.15);
        let fixture = Fixture {
            centre: Point3::new(0.70, 0.0, 0.05),
            yaw: 0.0,
        };
        let s = sighting(tcp_down(0.7, 0.1, 0.6, 0.0), &believed, &believed, &fixture);
        let err = calibrate(&believed, &fixture, &[s, s]).unwrap_err();
        assert!(err.contains("heights at least 5 cm apart"), "{err}");
        let err = calibrate(&believed, &fixture, &[s]).unwrap_err();
        assert!(err.contains("at least 2 heights, got 1"), "{err}");
    }
}
