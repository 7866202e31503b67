use super::*;
use crate::synthetic::Rng;
use crate::test_support::context_with_defaults;
use flowgrasp_engine::payload::PointCloud;

/// The corners of an upright box (size in metres, yaw about world z), with `visible` of
/// them (the 4 top corners first, then bottom ones) and Gaussian noise of `noise` metres.
fn box_corners(
    centre: Vector3<f64>,
    size: Vector3<f64>,
    yaw: f64,
    visible: usize,
    noise: f64,
    rng: &mut Rng,
) -> Vec<Vector3<f64>> {
    let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
    let mut corners: Vec<Vector3<f64>> = icp::unit_cube()
        .iter()
        .map(|m| rotation * m.component_mul(&size) + centre)
        .collect();
    // Top corners (z = +0.5) first.
    corners.sort_by(|a, b| b.z.total_cmp(&a.z));
    let mut bottom = corners.split_off(4);
    // A random subset of the bottom corners.
    for i in (1..bottom.len()).rev() {
        bottom.swap(i, rng.below(i as u64 + 1) as usize);
    }
    corners.extend(bottom);
    corners.truncate(visible);
    corners
        .iter()
        .map(|c| c + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * noise)
        .collect()
}

/// The yaw of a fitted rotation: of its object axis closest to horizontal, modulo `period`.
fn yaw_error(r: &Matrix3<f64>, yaw: f64, period: f64) -> f64 {
    let axis = (0..3)
        .min_by(|&a, &b| r.column(a).z.abs().total_cmp(&r.column(b).z.abs()))
        .unwrap();
    let est = r.column(axis).y.atan2(r.column(axis).x);
    let d = (est - yaw).rem_euclid(period);
    d.min(period - d)
}

#[test]
fn cubes_with_missing_corners_and_noise() {
    let mut rng = Rng::new(9);
    let (mut worst_centre, mut worst_yaw, mut sum_yaw, mut over) = (0.0f64, 0.0f64, 0.0, 0);
    let trials = 100;
    for trial in 0..trials {
        let edge = 0.08 + 0.07 * rng.uniform();
        let centre = Vector3::new(0.5 * rng.uniform(), 0.6 * rng.uniform() - 0.3, edge / 2.0);
        let yaw = std::f64::consts::PI * (rng.uniform() - 0.5);
        let visible = 4 + trial % 5;
        let points = box_corners(centre, Vector3::repeat(edge), yaw, visible, 0.001, &mut rng);
        let r = register(&points, &RegistrationConfig::default()).unwrap();
        let centre_error = (r.centre - centre).norm();
        let yaw_err = yaw_error(&r.rotation, yaw, std::f64::consts::FRAC_PI_2).to_degrees();
        worst_centre = worst_centre.max(centre_error);
        worst_yaw = worst_yaw.max(yaw_err);
        sum_yaw += yaw_err;
        over += (yaw_err > 1.0) as usize;
        assert!(
            centre_error <= 0.003,
            "trial {trial} ({visible} corners): centre error {centre_error}"
        );
        // Four corners with 1 mm noise give a yaw spread of about 0.5 degrees (one sigma):
        // single trials past 1 degree are the noise, not the fit.
        assert!(
            yaw_err <= 2.0,
            "trial {trial} ({visible} corners): yaw error {yaw_err} deg"
        );
        assert!(r.residual.is_finite() && r.residual < 0.005);
    }
    let mean_yaw = sum_yaw / trials as f64;
    eprintln!(
        "cubes, 4-8 corners, 1 mm noise: worst centre error {:.2} mm; yaw error mean {mean_yaw:.2} deg, worst {worst_yaw:.2} deg, {over}/{trials} over 1 deg",
        worst_centre * 1e3
    );
    assert!(mean_yaw <= 0.5 && over * 10 <= trials, "{mean_yaw} {over}");
}

#[test]
fn paper_boxes_seen_with_both_faces() {
    // The paper's objects: 15x10x12, 15x10x10 and 10x7x8 cm.
    let mut rng = Rng::new(10);
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for size in [
        Vector3::new(0.15, 0.10, 0.12),
        Vector3::new(0.15, 0.10, 0.10),
        Vector3::new(0.10, 0.07, 0.08),
    ] {
        for trial in 0..20 {
            let centre = Vector3::new(0.4 * rng.uniform(), 0.4 * rng.uniform(), size.z / 2.0);
            let yaw = std::f64::consts::PI * (rng.uniform() - 0.5);
            let visible = 6 + trial % 3;
            let points = box_corners(centre, size, yaw, visible, 0.001, &mut rng);
            let r = register(&points, &RegistrationConfig::default()).unwrap();
            let centre_error = (r.centre - centre).norm();
            let yaw_err = yaw_error(&r.rotation, yaw, std::f64::consts::FRAC_PI_2).to_degrees();
            let mut est = [r.size.x, r.size.y, r.size.z];
            est.sort_by(f64::total_cmp);
            let mut truth = [size.x, size.y, size.z];
            truth.sort_by(f64::total_cmp);
            let size_err = est
                .iter()
                .zip(&truth)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            worst = (
                worst.0.max(centre_error),
                worst.1.max(yaw_err),
                worst.2.max(size_err),
            );
        }
    }
    eprintln!(
        "paper boxes, 6-8 corners: worst centre error {:.2} mm, yaw error {:.2} deg, size error {:.2} mm",
        worst.0 * 1e3,
        worst.1,
        worst.2 * 1e3
    );
    assert!(
        worst.0 <= 0.003 && worst.1 <= 1.0 && worst.2 <= 0.004,
        "{worst:?}"
    );
}

#[test]
fn boxes_seen_from_the_top_only_report_the_unobservable_height() {
    // Only the 4 top corners: the height cannot be observed, so the centre is off by half
    // the difference between the true height and the cube's edge; the top centre is exact.
    let mut rng = Rng::new(11);
    let size = Vector3::new(0.15, 0.10, 0.12);
    let centre = Vector3::new(0.3, 0.1, 0.06);
    let points = box_corners(centre, size, 0.4, 4, 0.001, &mut rng);
    let r = register(&points, &RegistrationConfig::default()).unwrap();
    let top_est = r.centre + r.rotation * Vector3::new(0.0, 0.0, 0.0);
    let horizontal = ((top_est - centre).xy()).norm();
    eprintln!(
        "box from the top only: horizontal centre error {:.2} mm, centre z {:.3} (true 0.060)",
        horizontal * 1e3,
        r.centre.z
    );
    assert!(horizontal <= 0.003);
    assert!(r.centre.z < 0.12, "the box lies below its top face");
    assert!(yaw_error(&r.rotation, 0.4, std::f64::consts::PI / 2.0).to_degrees() <= 1.0);
}

#[test]
fn degenerate_clusters_are_errors() {
    let p = |x: f64, y: f64, z: f64| Vector3::new(x, y, z);
    let config = RegistrationConfig::default();
    assert_eq!(
        register(&[], &config),
        Err(RegistrationError::TooFewPoints(0))
    );
    assert_eq!(
        register(&[p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0)], &config),
        Err(RegistrationError::TooFewPoints(2))
    );
    let line = [
        p(0.0, 0.0, 0.0),
        p(0.1, 0.1, 0.0),
        p(0.2, 0.2, 0.0),
        p(0.3, 0.3, 0.0),
    ];
    assert_eq!(register(&line, &config), Err(RegistrationError::Collinear));
    assert_eq!(
        register(&[p(1.0, 1.0, 1.0); 5], &config),
        Err(RegistrationError::Collinear)
    );
    // Three points: a defined, finite fit.
    let r = register(
        &[p(0.0, 0.0, 0.0), p(0.1, 0.0, 0.0), p(0.0, 0.1, 0.0)],
        &config,
    )
    .unwrap();
    assert!(r.centre.iter().chain(r.size.iter()).all(|v| v.is_finite()) && r.residual.is_finite());
}

#[test]
fn operator_emits_one_object_per_cluster() {
    let mut op = build(&mut context_with_defaults(&spec(), serde_json::json!({}))).unwrap();
    let mut rng = Rng::new(12);
    let mut out = Output::default();
    for k in 0..2 {
        let pts = box_corners(
            Vector3::new(0.2 * k as f64, 0.0, 0.05),
            Vector3::repeat(0.1),
            0.2,
            8,
            0.0005,
            &mut rng,
        );
        let cloud = PointCloud {
            points: pts.iter().map(|p| [p.x, p.y, p.z]).collect(),
        };
        op.on_data(0, 100, Payload::PointCloud(cloud), &mut out)
            .unwrap();
    }
    op.on_data(
        0,
        100,
        Payload::PointCloud(PointCloud {
            points: vec![[0.0, 0.0, 0.0]],
        }),
        &mut out,
    )
    .unwrap();
    let records = out.take();
    assert_eq!(records.len(), 2);
    let Payload::Objects(objects) = &records[1].2 else {
        panic!()
    };
    assert_eq!(objects[0].id, 2);
    assert!((objects[0].pose.translation.vector - Vector3::new(0.2, 0.0, 0.05)).norm() < 0.003);
    assert!(
        build(&mut context_with_defaults(
            &spec(),
            serde_json::json!({"up": "w"})
        ))
        .is_err()
    );
}
