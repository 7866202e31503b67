//! Cluster ids stable across windows: each window's modes are matched to the previous
//! clusters by centroid distance (closest pairs first, within `match_radius` pixels);
//! unmatched modes get new ids, numbered left to right; a cluster unseen for more than
//! `max_missed` windows is forgotten.

#[derive(Clone, Debug)]
struct Track {
    id: u32,
    centroid: [f64; 2],
    missed: u32,
}

pub struct IdTracker {
    match_radius: f64,
    max_missed: u32,
    next_id: u32,
    tracks: Vec<Track>,
}

impl IdTracker {
    pub fn new(match_radius: f64, max_missed: u32) -> Self {
        IdTracker {
            match_radius,
            max_missed,
            next_id: 1,
            tracks: Vec::new(),
        }
    }

    /// The id of each centroid, in the order given.
    pub fn assign(&mut self, centroids: &[[f64; 2]]) -> Vec<u32> {
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (n, c) in centroids.iter().enumerate() {
            for (o, t) in self.tracks.iter().enumerate() {
                let d = ((c[0] - t.centroid[0]).powi(2) + (c[1] - t.centroid[1]).powi(2)).sqrt();
                if d <= self.match_radius {
                    pairs.push((d, n, o));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut ids = vec![0u32; centroids.len()];
        let mut track_used = vec![false; self.tracks.len()];
        for (_, n, o) in pairs {
            if ids[n] == 0 && !track_used[o] {
                ids[n] = self.tracks[o].id;
                track_used[o] = true;
            }
        }
        for (o, used) in track_used.iter().enumerate() {
            if *used {
                self.tracks[o].missed = 0;
            } else {
                self.tracks[o].missed += 1;
            }
        }
        for (n, &id) in ids.iter().enumerate() {
            if id != 0 {
                if let Some(t) = self.tracks.iter_mut().find(|t| t.id == id) {
                    t.centroid = centroids[n];
                }
            }
        }
        // New clusters, left to right (then top to bottom).
        let mut fresh: Vec<usize> = (0..centroids.len()).filter(|&n| ids[n] == 0).collect();
        fresh.sort_by(|&a, &b| {
            centroids[a][0]
                .total_cmp(&centroids[b][0])
                .then(centroids[a][1].total_cmp(&centroids[b][1]))
        });
        for n in fresh {
            ids[n] = self.next_id;
            self.tracks.push(Track {
                id: self.next_id,
                centroid: centroids[n],
                missed: 0,
            });
            self.next_id += 1;
        }
        let max_missed = self.max_missed;
        self.tracks.retain(|t| t.missed <= max_missed);
        ids
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_follow_moving_clusters_and_new_ones_get_fresh_ids() {
        let mut tr = IdTracker::new(30.0, 2);
        assert_eq!(tr.assign(&[[100.0, 50.0], [20.0, 50.0]]), vec![2, 1]);
        assert_eq!(
            tr.assign(&[[25.0, 52.0], [105.0, 49.0], [200.0, 10.0]]),
            vec![1, 2, 3]
        );
        // Cluster 2 hidden for two windows, then back.
        tr.assign(&[[30.0, 52.0]]);
        tr.assign(&[[35.0, 52.0]]);
        assert_eq!(tr.assign(&[[40.0, 52.0], [110.0, 49.0]]), vec![1, 2]);
        assert!(tr.assign(&[]).is_empty());
    }
}
