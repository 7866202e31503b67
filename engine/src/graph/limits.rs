//! Limits on the YAML flowgrasp reads (graph files, scene files, experiment sets, `--set`
//! values), so that a hostile or broken file is refused at once instead of exhausting memory
//! or time. docs/graph-files.md states them.

/// Largest YAML file or text, in bytes (1 MiB: the shipped graphs are under 4 KiB).
pub const MAX_YAML_BYTES: u64 = 1 << 20;

/// Most nodes in one graph file.
pub const MAX_GRAPH_NODES: usize = 10_000;

/// Most alias uses (`*name`) in one YAML text.
pub const MAX_ALIASES: usize = 1_000;

/// Most YAML nodes (scalars, lists, mappings) that the aliases of one text may add when they
/// are expanded; the text itself adds at most about `MAX_YAML_BYTES / 2`.
pub const MAX_ALIAS_NODES: usize = 100_000;

/// Most bytes of scalar text that the aliases of one text may add when they are expanded.
pub const MAX_ALIAS_BYTES: usize = 1 << 20;

/// Deepest nesting of lists and mappings (the shipped graphs nest 4 deep).
pub const MAX_YAML_DEPTH: usize = 64;
