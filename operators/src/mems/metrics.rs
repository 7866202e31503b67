//! Accuracy of a segmentation against per-event ground truth, and the paper's E-score.

/// Precision, recall and F1 over the ground-truth objects (labels > 0): each object is
/// matched to the predicted cluster holding most of its events; the figures are averaged
/// over objects. Noise events (truth 0) that a cluster took count against its precision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accuracy {
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
}

pub fn accuracy(truth: &[u32], predicted: &[u32]) -> Accuracy {
    use std::collections::BTreeMap;
    let mut joint: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    let mut truth_size: BTreeMap<u32, usize> = BTreeMap::new();
    let mut pred_size: BTreeMap<u32, usize> = BTreeMap::new();
    for (&t, &p) in truth.iter().zip(predicted) {
        *truth_size.entry(t).or_default() += 1;
        *pred_size.entry(p).or_default() += 1;
        *joint.entry((t, p)).or_default() += 1;
    }
    let objects: Vec<u32> = truth_size.keys().copied().filter(|&t| t > 0).collect();
    if objects.is_empty() {
        return Accuracy {
            precision: 0.0,
            recall: 0.0,
            f1: 0.0,
        };
    }
    let (mut precision, mut recall, mut f1) = (0.0, 0.0, 0.0);
    for &t in &objects {
        let best = joint
            .iter()
            .filter(|((tt, p), _)| *tt == t && *p > 0)
            .max_by_key(|(k, n)| (**n, std::cmp::Reverse(k.1)));
        let (pr, re) = match best {
            Some(((_, p), &n)) => (
                n as f64 / pred_size[p] as f64,
                n as f64 / truth_size[&t] as f64,
            ),
            None => (0.0, 0.0),
        };
        precision += pr;
        recall += re;
        f1 += if pr + re > 0.0 {
            2.0 * pr * re / (pr + re)
        } else {
            0.0
        };
    }
    let n = objects.len() as f64;
    Accuracy {
        precision: precision / n,
        recall: recall / n,
        f1: f1 / n,
    }
}

/// The paper's E-score: `lambda1 * Ere + lambda2 * Fre` with the relative changes (in %)
/// of time per event and F1 against the baseline (alpha = 0 or beta = 1). The paper prints
/// both relative errors with a minus sign; time falling is the gain, F1 falling the loss, so
/// Ere is taken as the time saved and Fre as the F1 change, as its plots read.
pub fn e_score(
    time_per_event: f64,
    f1: f64,
    base_time: f64,
    base_f1: f64,
    lambda1: f64,
    lambda2: f64,
) -> f64 {
    let ere = if base_time > 0.0 {
        -(time_per_event - base_time) / base_time * 100.0
    } else {
        0.0
    };
    let fre = if base_f1 > 0.0 {
        (f1 - base_f1) / base_f1 * 100.0
    } else {
        0.0
    };
    lambda1 * ere + lambda2 * fre
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perfect_and_swapped_labels_score_one() {
        let truth = [1, 1, 2, 2, 0];
        assert_eq!(accuracy(&truth, &[2, 2, 1, 1, 0]).f1, 1.0);
        let a = accuracy(&truth, &[1, 1, 1, 1, 0]);
        assert!(a.f1 < 1.0 && a.f1 > 0.0);
        assert_eq!(accuracy(&[0, 0], &[1, 1]).f1, 0.0);
    }

    #[test]
    fn e_score_rewards_speed() {
        assert_eq!(e_score(1.0, 0.9, 1.0, 0.9, 0.6, 0.4), 0.0);
        assert!((e_score(0.5, 0.9, 1.0, 0.9, 0.6, 0.4) - 30.0).abs() < 1e-9);
    }
}
