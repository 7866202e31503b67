//! The paper's results table (e.g. "Model-free experimental results of grasping
//! different-size objects"): one row per object kind, means of e_gp, e_gr, SS, D_P, D_R and
//! Q_G, and an Average/Overall row. Built from the `grasp` records of `sim.cell.metrics`, so
//! a report file or a live run can print it.

use std::collections::BTreeMap;

/// Formats grasp records (JSON objects with `type: grasp`; others are skipped) as a table.
pub fn paper_table(records: &[serde_json::Value]) -> String {
    let grasps: Vec<&serde_json::Value> = records.iter().filter(|r| r["type"] == "grasp").collect();
    let label = |g: &serde_json::Value| {
        let shape = g["shape"].as_str().unwrap_or("object");
        let size: Vec<String> = g["size_cm"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|v| v.as_f64())
                    .map(|v| format!("{v:.0}"))
                    .collect()
            })
            .unwrap_or_default();
        let dims = size.join("x");
        // The paper's size study names its hexahedra small, medium and large.
        let name = match (shape, dims.as_str()) {
            ("box", "10x7x8") => "small box",
            ("box", "15x10x10") => "medium box",
            ("box", "15x10x12") => "large box",
            _ => shape,
        };
        if size.is_empty() {
            name.to_owned()
        } else {
            format!("{name} {dims}")
        }
    };
    // BTreeMap: rows in a fixed order whatever the order of the grasps.
    let mut rows: BTreeMap<String, Vec<&serde_json::Value>> = BTreeMap::new();
    for g in &grasps {
        rows.entry(label(g)).or_default().push(g);
    }
    let mut out = String::new();
    out.push_str(&format!(
        "{:<22} {:>9} {:>10} {:>6} {:>8} {:>9} {:>6} {:>4}\n",
        "object", "e_gp (cm)", "e_gr (deg)", "SS", "D_P (cm)", "D_R (deg)", "Q_G", "N"
    ));
    let mut line = |name: &str, group: &[&serde_json::Value]| {
        let n = group.len() as f64;
        let mean = |key: &str| group.iter().filter_map(|g| g[key].as_f64()).sum::<f64>() / n;
        let ss = group.iter().filter(|g| g["success"] == true).count() as f64 / n;
        out.push_str(&format!(
            "{:<22} {:>9.3} {:>10.2} {:>6.3} {:>8.3} {:>9.2} {:>6.3} {:>4}\n",
            name,
            mean("e_gp_cm"),
            mean("e_gr_deg"),
            ss,
            mean("d_p_cm"),
            mean("d_r_deg"),
            mean("q_g"),
            group.len()
        ));
    };
    for (name, group) in &rows {
        line(name, group);
    }
    if !grasps.is_empty() {
        line("Average/Overall", &grasps);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn rows_per_object_kind_and_an_overall_row() {
        let g = |shape: &str, e_gp: f64, success: bool, q_g: f64| {
            json!({"type": "grasp", "shape": shape, "size_cm": [15.0, 10.0, 12.0], "e_gp_cm": e_gp,
                   "e_gr_deg": 2.0, "success": success, "d_p_cm": 1.0, "d_r_deg": 2.0, "q_g": q_g})
        };
        let records = vec![
            g("box", 1.0, true, 0.6),
            json!({"type": "refused"}),
            g("box", 2.0, false, 0.4),
            g("heptahedron", 1.5, true, 0.7),
        ];
        let table = paper_table(&records);
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(lines.len(), 4, "{table}");
        assert!(
            lines[2].starts_with("large box 15x10x12")
                && lines[2].contains(" 1.500 ")
                && lines[2].contains(" 0.500 "),
            "{table}"
        );
        assert!(
            lines[1].starts_with("heptahedron 15x10x12") && lines[1].contains(" 1.000 "),
            "{table}"
        );
        // Overall: e_gp 1.5, SS 2/3, Q_G 0.567, N 3.
        assert!(
            lines[3].starts_with("Average/Overall")
                && lines[3].contains(" 0.667 ")
                && lines[3].ends_with(" 3"),
            "{table}"
        );
        assert_eq!(paper_table(&[]).lines().count(), 1);
    }
}
