//! The paper's results table (e.g. "Model-free experimental results of grasping
//! different-size objects"): one row per object kind, means of e_gp, e_gr, SS, D_P, D_R and
//! Q_G, and an Average/Overall row. Built from `grasp` records (as `sim.cell.metrics` emits
//! them and the run report lists them), so a report file or a live run can print it.

use serde_json::Value;
use std::collections::BTreeMap;

/// The name of an object kind: shape and size in cm; the paper's size study names its
/// hexahedra small, medium and large.
pub fn object_label(shape: &str, size_cm: &[f64]) -> String {
    let dims = size_cm
        .iter()
        .map(|v| format!("{v:.0}"))
        .collect::<Vec<_>>()
        .join("x");
    let name = match (shape, dims.as_str()) {
        ("box", "10x7x8") => "small box",
        ("box", "15x10x10") => "medium box",
        ("box", "15x10x12") => "large box",
        _ => shape,
    };
    if dims.is_empty() {
        name.to_owned()
    } else {
        format!("{name} {dims}")
    }
}

/// The label of a grasp record (its `shape` and `size_cm`).
pub fn record_label(g: &Value) -> String {
    let size: Vec<f64> = g["size_cm"]
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default();
    object_label(g["shape"].as_str().unwrap_or("object"), &size)
}

/// One row of the table: the means over a group of grasp attempts.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub name: String,
    pub grasps: usize,
    pub e_gp_cm: f64,
    pub e_gr_deg: f64,
    /// Success rate: successful attempts / attempts.
    pub ss: f64,
    pub d_p_cm: f64,
    pub d_r_deg: f64,
    pub q_g: f64,
}

impl Row {
    /// The means of a non-empty group.
    fn of(name: &str, group: &[&Value]) -> Row {
        let n = group.len() as f64;
        let mean = |key: &str| group.iter().filter_map(|g| g[key].as_f64()).sum::<f64>() / n;
        Row {
            name: name.to_owned(),
            grasps: group.len(),
            e_gp_cm: mean("e_gp_cm"),
            e_gr_deg: mean("e_gr_deg"),
            ss: group.iter().filter(|g| g["success"] == true).count() as f64 / n,
            d_p_cm: mean("d_p_cm"),
            d_r_deg: mean("d_r_deg"),
            q_g: mean("q_g"),
        }
    }

    pub fn to_json(&self) -> Value {
        serde_json::json!({
            "object": self.name,
            "grasps": self.grasps,
            "e_gp_cm": self.e_gp_cm,
            "e_gr_deg": self.e_gr_deg,
            "ss": self.ss,
            "d_p_cm": self.d_p_cm,
            "d_r_deg": self.d_r_deg,
            "q_g": self.q_g,
        })
    }
}

/// Rows per object kind (in name order, whatever the order of the grasps) and the overall
/// row (`None` without grasps), from records with `type: grasp` or no type (others skipped).
pub fn rows(records: &[Value]) -> (Vec<Row>, Option<Row>) {
    let grasps: Vec<&Value> = records
        .iter()
        .filter(|r| r["type"] == "grasp" || r.get("type").is_none())
        .collect();
    let mut groups: BTreeMap<String, Vec<&Value>> = BTreeMap::new();
    for g in &grasps {
        groups.entry(record_label(g)).or_default().push(g);
    }
    let rows = groups
        .iter()
        .map(|(name, group)| Row::of(name, group))
        .collect();
    let overall = (!grasps.is_empty()).then(|| Row::of("Average/Overall", &grasps));
    (rows, overall)
}

/// Formats grasp records as the paper's table.
pub fn paper_table(records: &[Value]) -> String {
    let (rows, overall) = rows(records);
    let mut out = format!(
        "{:<22} {:>9} {:>10} {:>6} {:>8} {:>9} {:>6} {:>4}\n",
        "object", "e_gp (cm)", "e_gr (deg)", "SS", "D_P (cm)", "D_R (deg)", "Q_G", "N"
    );
    for r in rows.iter().chain(&overall) {
        out.push_str(&format!(
            "{:<22} {:>9.3} {:>10.2} {:>6.3} {:>8.3} {:>9.2} {:>6.3} {:>4}\n",
            r.name, r.e_gp_cm, r.e_gr_deg, r.ss, r.d_p_cm, r.d_r_deg, r.q_g, r.grasps
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn g(shape: &str, e_gp: f64, success: bool, q_g: f64) -> Value {
        json!({"type": "grasp", "shape": shape, "size_cm": [15.0, 10.0, 12.0], "e_gp_cm": e_gp,
               "e_gr_deg": 2.0, "success": success, "d_p_cm": 1.0, "d_r_deg": 2.0, "q_g": q_g})
    }

    #[test]
    fn rows_per_object_kind_and_an_overall_row() {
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

    #[test]
    fn rows_as_numbers() {
        let (rows, overall) = rows(&[g("box", 1.0, true, 0.6), g("box", 2.0, false, 0.4)]);
        assert_eq!(rows.len(), 1);
        let r = &rows[0];
        assert_eq!(r.name, "large box 15x10x12");
        assert_eq!((r.grasps, r.e_gp_cm, r.ss, r.q_g), (2, 1.5, 0.5, 0.5));
        assert_eq!(
            overall.expect("overall").to_json()["object"],
            "Average/Overall"
        );
        assert_eq!(super::rows(&[]), (Vec::new(), None));
        assert_eq!(
            object_label("octahedron_6", &[15.0, 10.0, 10.0]),
            "octahedron_6 15x10x10"
        );
        assert_eq!(object_label("box", &[10.0, 7.0, 8.0]), "small box 10x7x8");
    }
}
