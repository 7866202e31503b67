//! `cloud.cluster`: Euclidean cluster extraction (PCL's region growing with a distance
//! tolerance and size bounds), computed as the connected components of the radius graph
//! with differential dataflow, so the clusters follow a cloud that grows or changes at the
//! cost of the change. `union_find` is the plain baseline over a k-d tree radius graph.
//!
//! Each input cloud replaces the previous one (`accumulate: false`, the clouds of successive
//! reconstructions) or adds to it (`accumulate: true`, points arriving); payloads with the
//! same time form one cloud; a point is identified by its exact coordinates, so repeated
//! points count once. One point cloud is emitted per cluster, ordered by centroid (x, then
//! y, then z).

pub mod components;
pub mod union_find;

use components::IncrementalComponents;
use flowgrasp_engine::payload::PointCloud;
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{BuildContext, OpError, Operator, Output, Payload, PortKind};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap, HashSet};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClusterConfig {
    pub tolerance: f64,
    pub min_size: usize,
    pub max_size: usize,
    pub accumulate: bool,
}

type Key = [u64; 3];

fn key(p: &[f64; 3]) -> Key {
    p.map(|v| v.to_bits())
}

/// The incremental clusterer: present points, a hash grid of cell side `tolerance` for the
/// neighbour search, and the differential components.
pub struct IncrementalClusterer {
    config: ClusterConfig,
    components: IncrementalComponents,
    ids: HashMap<Key, u32>,
    points: HashMap<u32, [f64; 3]>,
    cells: HashMap<[i64; 3], Vec<u32>>,
    next_id: u32,
}

impl IncrementalClusterer {
    pub fn new(config: ClusterConfig) -> Self {
        IncrementalClusterer {
            config,
            components: IncrementalComponents::new(),
            ids: HashMap::new(),
            points: HashMap::new(),
            cells: HashMap::new(),
            next_id: 0,
        }
    }

    fn cell(&self, p: &[f64; 3]) -> [i64; 3] {
        let t = self.config.tolerance.max(1e-12);
        p.map(|v| (v / t).floor() as i64)
    }

    fn neighbours(&self, p: &[f64; 3]) -> Vec<u32> {
        let c = self.cell(p);
        let t2 = self.config.tolerance * self.config.tolerance;
        let mut found = Vec::new();
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(members) = self.cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        for &m in members {
                            let q = self.points[&m];
                            let d2 = (0..3).map(|k| (q[k] - p[k]).powi(2)).sum::<f64>();
                            if d2 <= t2 {
                                found.push(m);
                            }
                        }
                    }
                }
            }
        }
        found
    }

    fn add(&mut self, p: [f64; 3]) {
        if self.ids.contains_key(&key(&p)) {
            return;
        }
        let id = self.next_id;
        self.next_id += 1;
        self.components.insert_node(id);
        for n in self.neighbours(&p) {
            self.components.insert_edge(id, n);
        }
        self.ids.insert(key(&p), id);
        self.points.insert(id, p);
        let c = self.cell(&p);
        self.cells.entry(c).or_default().push(id);
    }

    fn remove(&mut self, k: &Key) {
        let Some(id) = self.ids.remove(k) else { return };
        let p = self.points[&id];
        let c = self.cell(&p);
        if let Some(members) = self.cells.get_mut(&c) {
            members.retain(|&m| m != id);
        }
        self.points.remove(&id);
        for n in self.neighbours(&p) {
            self.components.remove_edge(id, n);
        }
        self.components.remove_node(id);
    }

    /// Applies the next cloud and returns the clusters.
    pub fn update(&mut self, cloud: &[[f64; 3]]) -> Vec<Vec<[f64; 3]>> {
        let incoming: Vec<[f64; 3]> = cloud
            .iter()
            .filter(|p| p.iter().all(|v| v.is_finite()))
            .copied()
            .collect();
        if !self.config.accumulate {
            let keep: HashSet<Key> = incoming.iter().map(key).collect();
            let mut gone: Vec<Key> = self
                .ids
                .keys()
                .filter(|k| !keep.contains(*k))
                .copied()
                .collect();
            gone.sort_unstable();
            for k in gone {
                self.remove(&k);
            }
        }
        for p in incoming {
            self.add(p);
        }
        let labels = self.components.labels();
        let mut groups: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        for (node, label) in labels {
            if self.points.contains_key(&node) {
                groups.entry(label).or_default().push(node);
            }
        }
        let mut clusters: Vec<Vec<[f64; 3]>> = groups
            .into_values()
            .filter(|g| g.len() >= self.config.min_size && g.len() <= self.config.max_size)
            .map(|mut g| {
                g.sort_unstable();
                g.iter().map(|n| self.points[n]).collect()
            })
            .collect();
        sort_by_centroid(&mut clusters);
        clusters
    }
}

/// Orders clusters by centroid (x, then y, then z).
pub fn sort_by_centroid(clusters: &mut [Vec<[f64; 3]>]) {
    let centroid = |c: &Vec<[f64; 3]>| {
        let n = c.len().max(1) as f64;
        [0, 1, 2].map(|k| c.iter().map(|p| p[k]).sum::<f64>() / n)
    };
    clusters.sort_by(|a, b| {
        let (ca, cb) = (centroid(a), centroid(b));
        ca[0]
            .total_cmp(&cb[0])
            .then(ca[1].total_cmp(&cb[1]))
            .then(ca[2].total_cmp(&cb[2]))
    });
}

/// The same clusters from scratch with the union-find baseline.
pub fn clusters_from_scratch(cloud: &[[f64; 3]], config: &ClusterConfig) -> Vec<Vec<[f64; 3]>> {
    let mut seen = HashSet::new();
    let unique: Vec<[f64; 3]> = cloud
        .iter()
        .filter(|p| p.iter().all(|v| v.is_finite()) && seen.insert(key(p)))
        .copied()
        .collect();
    let mut clusters: Vec<Vec<[f64; 3]>> =
        union_find::euclidean_clusters(&unique, config.tolerance, config.min_size, config.max_size)
            .into_iter()
            .map(|c| c.iter().map(|&i| unique[i]).collect())
            .collect();
    sort_by_centroid(&mut clusters);
    clusters
}

#[derive(Deserialize)]
struct Params {
    tolerance: f64,
    min_size: usize,
    max_size: usize,
    accumulate: bool,
    method: String,
}

enum Engine {
    Dataflow(Box<IncrementalClusterer>),
    UnionFind { cloud: Vec<[f64; 3]> },
}

struct ClusterOperator {
    config: ClusterConfig,
    engine: Engine,
    pending: BTreeMap<u64, Vec<[f64; 3]>>,
}

impl Operator for ClusterOperator {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        _out: &mut Output,
    ) -> Result<(), OpError> {
        let Payload::PointCloud(cloud) = data else {
            return Err(OpError::unexpected_input(
                "cloud.cluster",
                input,
                data.kind(),
            ));
        };
        self.pending.entry(time).or_default().extend(cloud.points);
        Ok(())
    }

    fn on_frontier(&mut self, frontier: Option<u64>, out: &mut Output) -> Result<(), OpError> {
        let ready: Vec<u64> = self
            .pending
            .keys()
            .copied()
            .filter(|&t| frontier.is_none_or(|f| t < f))
            .collect();
        for time in ready {
            let cloud = self.pending.remove(&time).unwrap_or_default();
            let clusters = match &mut self.engine {
                Engine::Dataflow(c) => c.update(&cloud),
                Engine::UnionFind { cloud: current } => {
                    if !self.config.accumulate {
                        current.clear();
                    }
                    current.extend(cloud);
                    clusters_from_scratch(current, &self.config)
                }
            };
            for points in clusters {
                out.emit(0, time, Payload::PointCloud(PointCloud { points }));
            }
        }
        Ok(())
    }

    fn hold(&self) -> Option<u64> {
        self.pending.keys().next().copied()
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let p: Params = ctx.params()?;
    let config = ClusterConfig {
        tolerance: p.tolerance,
        min_size: p.min_size,
        max_size: p.max_size,
        accumulate: p.accumulate,
    };
    let engine = match p.method.as_str() {
        "union_find" => Engine::UnionFind { cloud: Vec::new() },
        _ => Engine::Dataflow(Box::new(IncrementalClusterer::new(config))),
    };
    Ok(Box::new(ClusterOperator {
        config,
        engine,
        pending: BTreeMap::new(),
    }))
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "cloud.cluster",
        "Euclidean cluster extraction: connected components of the radius graph, incremental with differential dataflow",
        build,
    )
    .input(PortSpec::new("cloud", PortKind::PointCloud, "point clouds (replacing or adding to the previous)"))
    .output(PortSpec::new("clusters", PortKind::PointCloud, "one cloud per cluster, ordered by centroid x"))
    .param(ParamSpec::float("tolerance", 0.02, "points closer than this join a cluster, metres").range(1e-9, 1e6))
    .param(ParamSpec::int("min_size", 3, "smallest cluster kept, points").range(1.0, 1e9))
    .param(ParamSpec::int("max_size", 100_000, "largest cluster kept, points").range(1.0, 1e12))
    .param(ParamSpec::bool("accumulate", false, "each cloud adds to the previous ones instead of replacing them"))
    .param(ParamSpec::choice("method", &["dataflow", "union_find"], "dataflow", "incremental differential dataflow, or union-find from scratch"))
    .exchange(Exchange::Single)
    .ordered()
}

#[cfg(test)]
mod tests;
