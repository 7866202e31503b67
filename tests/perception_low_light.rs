//! The model-free pipeline's noise filter and MEMS in low light (issue 6), judged from the
//! cell's ground truth: the sizes scene seen by the sloshing camera (the sequencer's circle,
//! 0.08 m/s, 0.3 s period) from the graph's start pose, in v2e's noisy preset (5 Hz shot
//! noise per pixel) and in normal light. dv-processing's filter (one supporter in 2 ms)
//! passes a thousand noise events per 30 ms window there; MEMS gives them to the nearest box
//! and the boxes' spans, from which the sequencer sizes its targets and track radii, grow
//! 1.5 to 3 times. Run with `cargo test --release --test perception_low_light`.

mod sim_truth;

use flowgrasp_operators::control::sequencer::extent;
use flowgrasp_operators::mems::{MemsConfig, segment};
use flowgrasp_operators::noise_background_activity::{
    BackgroundActivityFilter, BackgroundActivityOptions,
};
use sim_truth::{Observation, Run, observe_run, truth_labels, window_f1s};

const WINDOW_US: u64 = 30_000;
/// The adaptive filter's first estimate comes one dt and one 50 ms block after the start.
const SETTLED_US: u64 = 90_000;

fn sloshing_over_sizes(lighting: &str) -> Run<'_> {
    Run {
        scene: "sizes",
        lighting,
        trajectory: "circle",
        speed: 0.08,
        duration_us: 900_000,
    }
}

/// The graph's filter (graphs/model_free.yaml) and dv-processing's.
fn pipeline_filter(lighting: &str) -> Observation {
    observe_run(&sloshing_over_sizes(lighting), |r| {
        let options = BackgroundActivityOptions {
            max_noise_pass: 0.01,
            ..Default::default()
        };
        BackgroundActivityFilter::with_options(r, 20_000, options)
    })
}

fn dv_filter(lighting: &str) -> Observation {
    observe_run(&sloshing_over_sizes(lighting), |r| {
        BackgroundActivityFilter::new(r, 2000)
    })
}

/// What MEMS (the graph's parameters) made of the windows after `SETTLED_US`.
struct Figures {
    noise_per_window: f64,
    mean_f1: f64,
    /// 90th percentile over the clusters of >= 40 events (the sequencer's minimum) of the
    /// cluster's major span over that of its box's own events in the window.
    span_ratio_p90: f64,
    clusters: usize,
}

fn figures(obs: &Observation) -> Figures {
    let truth = truth_labels(obs);
    let config = MemsConfig {
        alpha: 0.35,
        beta: 4,
        ..MemsConfig::default()
    };
    let from = obs.events.partition_point(|e| e.t < SETTLED_US);
    let windows = (obs.duration_us - SETTLED_US) as f64 / WINDOW_US as f64;
    let noise = truth[from..].iter().filter(|&&l| l == 0).count();
    let settled = Observation {
        events: obs.events[from..].to_vec(),
        labels: obs.labels[from..].to_vec(),
        poses: obs.poses.clone(),
        objects: obs.objects.clone(),
        camera: obs.camera.clone(),
        duration_us: obs.duration_us,
        filter_trace: Vec::new(),
    };
    let f1s = window_f1s(&settled, &truth[from..], &config, 3);
    let mut ratios = Vec::new();
    let mut start = from;
    for end_us in (SETTLED_US + WINDOW_US..=obs.duration_us).step_by(WINDOW_US as usize) {
        let end = start + obs.events[start..].partition_point(|e| e.t < end_us);
        let (events, labels) = (&obs.events[start..end], &truth[start..end]);
        start = end;
        let seg = segment(events, &config);
        for (k, mode) in seg.modes.iter().enumerate() {
            if mode.events.len() < 40 {
                continue;
            }
            // The box most of the cluster's events belong to, and that box's own events.
            let mut counts = [0usize; 4];
            for (&l, &t) in seg.labels.iter().zip(labels) {
                if l as usize == k + 1 && (1..=3).contains(&t) {
                    counts[t as usize] += 1;
                }
            }
            let best = (1..=3)
                .max_by_key(|&b| (counts[b], std::cmp::Reverse(b)))
                .unwrap_or(1);
            let own: Vec<_> = events
                .iter()
                .zip(labels)
                .filter(|&(_, &t)| t as usize == best)
                .map(|(e, _)| *e)
                .collect();
            if let (Some(c), Some(b)) = (extent(&mode.events), extent(&own)) {
                ratios.push(c.major / b.major.max(1.0));
            }
        }
    }
    ratios.sort_by(f64::total_cmp);
    let p90 = ratios
        .get((ratios.len().saturating_sub(1) as f64 * 0.9) as usize)
        .copied()
        .unwrap_or(f64::INFINITY);
    Figures {
        noise_per_window: noise as f64 / windows,
        mean_f1: f1s.iter().sum::<f64>() / f1s.len().max(1) as f64,
        span_ratio_p90: p90,
        clusters: ratios.len(),
    }
}

fn report(name: &str, f: &Figures) {
    eprintln!(
        "{name}: {:.0} noise events per window, mean F1 {:.3}, {} clusters, span / true p90 {:.2}",
        f.noise_per_window, f.mean_f1, f.clusters, f.span_ratio_p90
    );
}

#[test]
fn low_light_noise_is_measured_and_the_boxes_keep_their_size() {
    let obs = pipeline_filter("low");
    // Estimates every 50 ms once settled; v2e's 5 Hz, a little under (some noise lands next
    // to edges, where it finds supporters).
    let settled: Vec<_> = obs
        .filter_trace
        .iter()
        .filter(|(t, _, _)| *t >= SETTLED_US)
        .collect();
    assert!(settled.len() >= 80, "{} slices", settled.len());
    for &&(t, rate, support) in &settled {
        let rate = rate.expect("an estimate once settled");
        assert!((4.0..=6.0).contains(&rate), "{rate} Hz at {t} us");
        assert_eq!(support, 4, "at {t} us, {rate} Hz");
    }
    let ours = figures(&obs);
    let dv = figures(&dv_filter("low"));
    report("low light, pipeline filter", &ours);
    report("low light, dv-processing filter", &dv);
    // dv-processing's rule: ~900 noise events a window, clusters twice their box's size.
    assert!(dv.noise_per_window > 600.0, "{}", dv.noise_per_window);
    assert!(dv.span_ratio_p90 > 2.0, "{}", dv.span_ratio_p90);
    // Ours: under 100 (measured 57), spans within 20% of the box's (measured 1.06).
    assert!(ours.noise_per_window < 100.0, "{}", ours.noise_per_window);
    assert!(ours.clusters >= 60, "{} clusters", ours.clusters);
    assert!(ours.span_ratio_p90 <= 1.2, "{}", ours.span_ratio_p90);
    assert!(
        ours.mean_f1 >= dv.mean_f1 + 0.05,
        "{} vs {}",
        ours.mean_f1,
        dv.mean_f1
    );
}

#[test]
fn normal_light_keeps_one_supporter_and_loses_nothing() {
    let obs = pipeline_filter("normal");
    let last = obs.filter_trace.last().expect("slices");
    assert_eq!(last.2, 1, "support at the end: {last:?}");
    assert!(last.1.is_some_and(|r| r < 0.1), "{last:?}");
    let ours = figures(&obs);
    let dv = figures(&dv_filter("normal"));
    report("normal light, pipeline filter", &ours);
    report("normal light, dv-processing filter", &dv);
    // The 20 ms support keeps the slow edges that 2 ms drops: more signal, F1 at least as
    // good; hardly any noise either way.
    assert!(ours.noise_per_window < 30.0, "{}", ours.noise_per_window);
    assert!(
        ours.mean_f1 >= dv.mean_f1 - 0.01,
        "{} vs {}",
        ours.mean_f1,
        dv.mean_f1
    );
    assert!(ours.span_ratio_p90 <= 1.2, "{}", ours.span_ratio_p90);
}
