use super::metrics::accuracy;
use super::*;
use crate::synthetic::{SceneConfig, render, three_objects};
use crate::test_support::context_with_defaults;

pub(crate) fn scene(seed: u64) -> Vec<LabeledEvent> {
    let config = SceneConfig::davis346(120_000, seed);
    render(&three_objects(), &config)
}

fn window(labeled: &[LabeledEvent], from: u64, to: u64) -> Vec<LabeledEvent> {
    labeled
        .iter()
        .filter(|e| e.event.t >= from && e.event.t < to)
        .copied()
        .collect()
}

#[test]
fn three_objects_are_segmented_with_high_f1() {
    let all = scene(1);
    let win = window(&all, 30_000, 60_000);
    let events: Vec<Event> = win.iter().map(|l| l.event).collect();
    let truth: Vec<u32> = win.iter().map(|l| l.label).collect();
    let seg = segment(&events, &MemsConfig::default());
    let acc = accuracy(&truth, &seg.labels);
    eprintln!(
        "MEMS: {} events, {} modes, {} seeds, {} iterations, precision {:.3} recall {:.3} F1 {:.3}",
        events.len(),
        seg.modes.len(),
        seg.seeds,
        seg.iterations,
        acc.precision,
        acc.recall,
        acc.f1
    );
    assert_eq!(seg.modes.len(), 3);
    assert!(acc.f1 >= 0.95, "F1 {}", acc.f1);
}

#[test]
fn plain_mean_shift_and_no_downsampling_also_segment() {
    let all = scene(2);
    let win = window(&all, 60_000, 90_000);
    let events: Vec<Event> = win.iter().map(|l| l.event).collect();
    let truth: Vec<u32> = win.iter().map(|l| l.label).collect();
    for (alpha, beta) in [(0.0, 1), (0.35, 1), (0.0, 4), (0.35, 8)] {
        let config = MemsConfig {
            alpha,
            beta,
            ..MemsConfig::default()
        };
        let seg = segment(&events, &config);
        let acc = accuracy(&truth, &seg.labels);
        eprintln!(
            "alpha {alpha} beta {beta}: F1 {:.3}, {} iterations",
            acc.f1, seg.iterations
        );
        assert!(acc.f1 >= 0.95, "alpha {alpha} beta {beta}: F1 {}", acc.f1);
    }
}

#[test]
fn ids_are_stable_across_windows() {
    let all = scene(3);
    let mut segmenter = Segmenter::new(MemsConfig::default(), 40.0, 10, true);
    let mut history: Vec<Vec<(u32, u32)>> = Vec::new(); // per window: (id, majority truth label)
    for k in 0..4u64 {
        let win = window(&all, k * 30_000, (k + 1) * 30_000);
        let events: Vec<Event> = win.iter().map(|l| l.event).collect();
        let (clusters, labels) = segmenter.window(&events);
        let mut pairs = Vec::new();
        for c in &clusters {
            let mut votes = std::collections::BTreeMap::new();
            for (l, w) in labels.iter().zip(&win) {
                if l.label == c.id {
                    *votes.entry(w.label).or_insert(0) += 1;
                }
            }
            let truth = votes
                .into_iter()
                .max_by_key(|&(_, n)| n)
                .map(|(t, _)| t)
                .unwrap_or(0);
            pairs.push((c.id, truth));
        }
        pairs.sort();
        history.push(pairs);
    }
    eprintln!("ids per window (id, truth): {history:?}");
    for w in &history {
        assert_eq!(w, &history[0]);
    }
    assert_eq!(history[0].len(), 3);
}

#[test]
fn degenerate_windows_have_defined_results() {
    let config = MemsConfig::default();
    let empty = segment(&[], &config);
    assert!(empty.modes.is_empty() && empty.labels.is_empty());
    let one = segment(&[Event::new(5, 10, 10, true)], &config);
    assert_eq!(one.labels, vec![0]);
    let pile: Vec<Event> = (0..500).map(|i| Event::new(i, 7, 9, i % 2 == 0)).collect();
    let seg = segment(&pile, &config);
    assert_eq!(seg.modes.len(), 1);
    assert!(seg.modes[0].centroid.iter().all(|v| v.is_finite()));
    assert_eq!(seg.modes[0].centroid, [7.0, 9.0]);
    // Near-divergent alpha still terminates with finite modes.
    let wild = MemsConfig {
        alpha: 1.0,
        ..config
    };
    let seg = segment(&pile, &wild);
    assert!(
        seg.modes
            .iter()
            .all(|m| m.position.iter().all(|v| v.is_finite()))
    );
}

#[test]
fn operator_emits_each_window_at_its_end() {
    let all = scene(4);
    let events: Vec<Event> = all.iter().map(|l| l.event).collect();
    let mut op = build(&mut context_with_defaults(&spec(), serde_json::json!({}))).unwrap();
    let mut out = Output::default();
    for chunk in events.chunks(2000) {
        let time = chunk[0].t;
        op.on_data(0, time, Payload::Events(chunk.to_vec()), &mut out)
            .unwrap();
        op.on_frontier(Some(time), &mut out).unwrap();
    }
    op.on_frontier(None, &mut out).unwrap();
    let records = out.take();
    let times: Vec<u64> = records.iter().filter(|r| r.0 == 0).map(|r| r.1).collect();
    assert_eq!(times, vec![30_000, 60_000, 90_000, 120_000]);
    // The windows segmented on the offload thread give what the segmenter gives inline,
    // ids carried over included.
    let mut inline = Segmenter::new(MemsConfig::default(), 40.0, 10, true);
    let mut expected = Vec::new();
    for k in 0..4u64 {
        let win: Vec<Event> = window(&all, k * 30_000, (k + 1) * 30_000)
            .iter()
            .map(|l| l.event)
            .collect();
        expected.push(inline.window(&win).0);
    }
    let clusters: Vec<&Vec<Cluster>> = records
        .iter()
        .filter_map(|(_, _, payload)| match payload {
            Payload::Clusters(c) => Some(c),
            _ => None,
        })
        .collect();
    assert_eq!(clusters, expected.iter().collect::<Vec<_>>());
    assert!(clusters.iter().all(|c| c.len() == 3));
    assert!(op.hold().is_none());
}

#[test]
fn the_window_in_flight_holds_its_end_until_the_next_frontier() {
    let events: Vec<Event> = scene(4).iter().map(|l| l.event).collect();
    let mut op = build(&mut context_with_defaults(&spec(), serde_json::json!({}))).unwrap();
    let mut out = Output::default();
    let first: Vec<Event> = events.iter().filter(|e| e.t < 30_000).copied().collect();
    op.on_data(0, 0, Payload::Events(first), &mut out).unwrap();
    assert_eq!(op.hold(), Some(30_000));
    // The frontier passes the window's end: it is segmented off the caller's thread.
    op.on_frontier(Some(30_000), &mut out).unwrap();
    assert!(out.is_empty());
    assert_eq!(op.hold(), Some(30_000), "the window in flight");
    // At the next frontier its clusters come out, stamped with its end.
    op.on_frontier(Some(40_000), &mut out).unwrap();
    let records = out.take();
    assert_eq!(
        records.iter().map(|r| (r.0, r.1)).collect::<Vec<_>>(),
        vec![(0, 30_000), (1, 30_000)]
    );
    assert_eq!(op.hold(), None);
}
