//! A stable hash of a graph (after overrides), stored in recordings to tell which graph
//! produced them. FNV-1a over a canonical text, so it is the same on every machine.

use super::model::GraphFile;

pub(crate) fn graph_hash(file: &GraphFile) -> u64 {
    let mut text = format!("{}\n", file.name);
    for node in &file.nodes {
        text.push_str(&format!("{} {}\n", node.id, node.op));
        let mut params: Vec<_> = node
            .params
            .iter()
            .map(|p| (p.key.as_str(), p.value.to_string()))
            .collect();
        params.sort();
        for (k, v) in params {
            text.push_str(&format!(" {k}={v}\n"));
        }
        let mut inputs: Vec<_> = node
            .inputs
            .iter()
            .map(|i| (i.port.as_str(), i.source.as_str(), i.feedback))
            .collect();
        inputs.sort();
        for (port, source, feedback) in inputs {
            // A plain edge hashes as before feedback edges existed.
            let delay = feedback
                .map(|d| format!(" feedback {d}"))
                .unwrap_or_default();
            text.push_str(&format!(" <{port}={source}{delay}\n"));
        }
    }
    fnv1a(text.as_bytes())
}

pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}
