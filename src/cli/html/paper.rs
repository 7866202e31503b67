//! The paper's real-robot result tables (data/paper_results.json, transcribed from the
//! paper's section "Experiments"), and the one to show beside a run: same approach, study
//! (object sizes or shapes) and lighting.

use super::page::escape;
use serde_json::Value;

const PAPER: &str = include_str!("../../../data/paper_results.json");

/// The metric columns of the paper's tables: key, heading, decimals shown for our values.
pub const COLUMNS: [(&str, &str, usize); 6] = [
    (COLUMNS_KEYS[0], "e<sub>gp</sub> (cm)", 3),
    (COLUMNS_KEYS[1], "e<sub>gr</sub> (°)", 2),
    (COLUMNS_KEYS[2], "SS", 3),
    (COLUMNS_KEYS[3], "D<sub>P</sub> (cm)", 3),
    (COLUMNS_KEYS[4], "D<sub>R</sub> (°)", 2),
    (COLUMNS_KEYS[5], "Q<sub>G</sub>", 3),
];

/// The keys of `COLUMNS`.
pub const COLUMNS_KEYS: [&str; 6] = ["e_gp_cm", "e_gr_deg", "ss", "d_p_cm", "d_r_deg", "q_g"];

/// The approach of a graph by its name (`model_free...`, `model_based...`).
pub fn mode(graph_name: &str) -> Option<&'static str> {
    ["model_free", "model_based"]
        .into_iter()
        .find(|m| graph_name.starts_with(m))
}

/// The paper's table for an approach, a scene and a lighting (`None` when the paper has
/// none: model-based shapes, or a graph of neither approach).
pub fn table_for(mode: Option<&str>, scene: &str, lighting: &str) -> Option<Value> {
    let study = if scene == "shapes" { "shapes" } else { "sizes" };
    let paper: Value = serde_json::from_str(PAPER).ok()?;
    paper["tables"].as_array()?.iter().find_map(|t| {
        (Some(t["mode"].as_str()?) == mode && t["study"] == study && t["lighting"] == lighting)
            .then(|| t.clone())
    })
}

/// The header row of a table of the paper's metrics, after `first`.
pub fn header(first: &str) -> String {
    let cells: String = COLUMNS
        .iter()
        .map(|(_, heading, _)| format!("<th>{heading}</th>"))
        .collect();
    format!("<tr><th>{first}</th>{cells}</tr>\n")
}

fn row(id: &str, name: &str, key: &str, values: &Value, class: &str) -> String {
    let cells: String = COLUMNS
        .iter()
        .enumerate()
        .map(|(i, (column, _, _))| {
            let text = values[i].as_str().unwrap_or("");
            format!("<td class=\"n\" data-paper=\"{id}/{key}/{column}\">{text}</td>")
        })
        .collect();
    format!("<tr{class}><td>{}</td>{cells}</tr>\n", escape(name))
}

/// The paper's table as HTML, its caption citing it.
pub fn html(table: &Value) -> String {
    let id = table["id"].as_str().unwrap_or("");
    let mut html = format!(
        "<table><caption>Paper (real robot): {}</caption>\n{}",
        escape(table["caption"].as_str().unwrap_or("")),
        header("object")
    );
    for (i, r) in table["rows"].as_array().into_iter().flatten().enumerate() {
        let name = r["object"].as_str().unwrap_or("");
        html.push_str(&row(id, name, &i.to_string(), &r["values"], ""));
    }
    html.push_str(&row(
        id,
        "Average/Overall",
        "overall",
        &table["overall"],
        " class=\"overall\"",
    ));
    html.push_str("</table>\n");
    html
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_the_table_of_approach_study_and_lighting() {
        let t = table_for(Some("model_free"), "sizes", "low").expect("a table");
        assert_eq!(t["id"], "model_free_sizes_low");
        assert_eq!(t["overall"][1], "2.80");
        let t = table_for(mode("model_based"), "three_boxes", "normal").expect("a table");
        assert_eq!(t["rows"][0]["values"][4], "10.70");
        assert!(table_for(Some("model_based"), "shapes", "normal").is_none());
        assert!(table_for(mode("replay"), "sizes", "normal").is_none());
        let page = html(&t);
        assert!(
            page.contains(
                "<td class=\"n\" data-paper=\"model_based_sizes_normal/overall/q_g\">0.690</td>"
            ),
            "{page}"
        );
    }
}
