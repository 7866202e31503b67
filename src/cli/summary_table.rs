//! The summary of an experiment set from its runs' reports: per experiment the paper's
//! means over every grasp attempt of every seed (e_gp, e_gr, SS, D_P, D_R, Q_G), runs
//! completed and with every object placed, collisions, refusals, protective stops, the mean
//! real-time factor and the control latency (median of the runs' p50, largest run p99).
//! Written as summary.csv, summary.md (with the per-object table of each experiment) and
//! runs.csv (one row per run).

use super::{Failure, html};
use crate::sim::table::{paper_table, rows};
use serde_json::Value;
use std::path::Path;

/// What one run left behind.
pub struct RunOutcome {
    pub experiment: String,
    pub seed: u32,
    /// Why the run failed (exit status, its last stderr line), if it did.
    pub error: Option<String>,
    /// Its `--report` file, if written.
    pub report: Option<Value>,
    pub wall_s: f64,
}

pub const SUMMARY_HEADER: &str = "experiment,graph,runs,completed,all_placed,grasps,e_gp_cm,e_gr_deg,ss,d_p_cm,d_r_deg,q_g,collisions,refused,protective_stops,rtf,latency_p50_us,latency_p99_us";
pub const RUNS_HEADER: &str = "experiment,seed,status,placed,objects,grasps,e_gp_cm,e_gr_deg,ss,d_p_cm,d_r_deg,q_g,collisions,refused,protective_stops,rtf,latency_p50_us,latency_p99_us,wall_s";

impl RunOutcome {
    fn summary(&self, key: &str) -> &Value {
        self.report
            .as_ref()
            .map_or(&Value::Null, |r| &r["summary"][key])
    }

    fn latency(&self, key: &str) -> Option<f64> {
        self.report.as_ref()?["timing"]["latency"][key].as_f64()
    }

    fn rtf(&self) -> Option<f64> {
        self.report.as_ref()?["timing"]["real_time_factor"].as_f64()
    }

    fn grasps(&self) -> Vec<Value> {
        self.report
            .as_ref()
            .and_then(|r| r["grasps"].as_array().cloned())
            .unwrap_or_default()
    }

    fn completed(&self) -> bool {
        self.error.is_none() && self.report.as_ref().is_some_and(|r| r["ok"] == true)
    }

    /// The progress line of a finished run.
    pub fn line(&self) -> String {
        let head = format!("{} seed {}", self.experiment, self.seed);
        match &self.error {
            Some(e) => format!("{head}: FAILED ({e}) in {:.1} s", self.wall_s),
            None => format!(
                "{head}: {} of {} placed, {} grasp(s), RTF {} in {:.1} s",
                self.summary("placed"),
                self.summary("objects_total"),
                self.grasps().len(),
                fixed(self.rtf(), 2),
                self.wall_s
            ),
        }
    }
}

fn fixed(v: Option<f64>, decimals: usize) -> String {
    v.filter(|v| v.is_finite())
        .map_or(String::new(), |v| format!("{v:.decimals$}"))
}

fn count(v: &Value) -> Option<u64> {
    v.as_u64()
}

/// Sum of a count over runs; empty when no run reports it.
fn total(outcomes: &[&RunOutcome], key: &str) -> String {
    let known: Vec<u64> = outcomes
        .iter()
        .filter_map(|o| count(o.summary(key)))
        .collect();
    if known.is_empty() {
        String::new()
    } else {
        known.iter().sum::<u64>().to_string()
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(v[n / 2]),
        _ => Some((v[n / 2 - 1] + v[n / 2]) / 2.0),
    }
}

/// e_gp, e_gr, SS, D_P, D_R, Q_G: the means over `grasps`, empty fields without grasps.
fn means(grasps: &[Value]) -> [String; 6] {
    let (_, overall) = rows(grasps);
    let o = overall.as_ref();
    [
        fixed(o.map(|r| r.e_gp_cm), 3),
        fixed(o.map(|r| r.e_gr_deg), 3),
        fixed(o.map(|r| r.ss), 3),
        fixed(o.map(|r| r.d_p_cm), 3),
        fixed(o.map(|r| r.d_r_deg), 3),
        fixed(o.map(|r| r.q_g), 3),
    ]
}

/// One summary row per experiment (in set order), as CSV fields.
fn summary_rows(experiments: &[(String, String)], outcomes: &[RunOutcome]) -> Vec<Vec<String>> {
    experiments
        .iter()
        .map(|(name, graph)| {
            let runs: Vec<&RunOutcome> =
                outcomes.iter().filter(|o| &o.experiment == name).collect();
            let grasps: Vec<Value> = runs.iter().flat_map(|o| o.grasps()).collect();
            let rtf: Vec<f64> = runs.iter().filter_map(|o| o.rtf()).collect();
            let mean_rtf = (!rtf.is_empty()).then(|| rtf.iter().sum::<f64>() / rtf.len() as f64);
            let p50 = median(runs.iter().filter_map(|o| o.latency("p50_us")).collect());
            let p99 = runs
                .iter()
                .filter_map(|o| o.latency("p99_us"))
                .max_by(f64::total_cmp);
            let mut row = vec![
                name.clone(),
                graph.clone(),
                runs.len().to_string(),
                runs.iter().filter(|o| o.completed()).count().to_string(),
                runs.iter()
                    .filter(|o| o.completed() && *o.summary("all_placed") == true)
                    .count()
                    .to_string(),
                grasps.len().to_string(),
            ];
            row.extend(means(&grasps));
            row.extend([
                total(&runs, "collisions"),
                total(&runs, "refused"),
                total(&runs, "protective_stops"),
                fixed(mean_rtf, 2),
                fixed(p50, 0),
                fixed(p99, 0),
            ]);
            row
        })
        .collect()
}

fn run_rows(outcomes: &[RunOutcome]) -> Vec<Vec<String>> {
    outcomes
        .iter()
        .map(|o| {
            let grasps = o.grasps();
            let mut row = vec![
                o.experiment.clone(),
                o.seed.to_string(),
                if o.completed() { "ok" } else { "failed" }.into(),
                count(o.summary("placed")).map_or(String::new(), |n| n.to_string()),
                count(o.summary("objects_total")).map_or(String::new(), |n| n.to_string()),
                grasps.len().to_string(),
            ];
            row.extend(means(&grasps));
            row.extend([
                total(&[o], "collisions"),
                total(&[o], "refused"),
                total(&[o], "protective_stops"),
                fixed(o.rtf(), 2),
                fixed(o.latency("p50_us"), 0),
                fixed(o.latency("p99_us"), 0),
                format!("{:.1}", o.wall_s),
            ]);
            row
        })
        .collect()
}

/// A CSV field: quoted when it holds a comma, a quote or a line break.
fn csv_field(f: &str) -> String {
    if f.contains([',', '"', '\n']) {
        format!("\"{}\"", f.replace('"', "\"\""))
    } else {
        f.to_owned()
    }
}

fn csv(header: &str, rows: &[Vec<String>]) -> String {
    let mut text = format!("{header}\n");
    for row in rows {
        let fields: Vec<String> = row.iter().map(|f| csv_field(f)).collect();
        text.push_str(&fields.join(","));
        text.push('\n');
    }
    text
}

fn markdown(
    experiments: &[(String, String)],
    outcomes: &[RunOutcome],
    rows: &[Vec<String>],
) -> String {
    let first = outcomes.iter().map(|o| o.seed).min().unwrap_or(0);
    let last = outcomes.iter().map(|o| o.seed).max().unwrap_or(0);
    let mut md = if first == last {
        format!("# Experiments (seed {first})\n\n")
    } else {
        format!("# Experiments (seeds {first}-{last})\n\n")
    };
    let header = "| experiment | graph | runs | completed | all placed | grasps | e_gp (cm) | e_gr (°) | SS | D_P (cm) | D_R (°) | Q_G | collisions | refused | protective stops | RTF | latency p50 (µs) | latency p99 (µs) |";
    md.push_str(header);
    md.push('\n');
    md.push_str(&"|---".repeat(header.matches(" | ").count() + 1));
    md.push_str("|\n");
    for row in rows {
        md.push_str(&format!("| {} |\n", row.join(" | ")));
    }
    md.push_str(
        "\nMeans over every grasp attempt of every seed; SS = successful attempts / attempts. \
        Completed: the run exited cleanly; all placed: and every object lay in the drop box. \
        RTF: mean real-time factor of the runs; latency: median of the runs' p50, largest run p99 \
        (slice emitted by sim.cell to its last command back at the cell, docs/report.md).\n",
    );
    for (name, graph) in experiments {
        let grasps: Vec<Value> = outcomes
            .iter()
            .filter(|o| &o.experiment == name)
            .flat_map(|o| o.grasps())
            .collect();
        md.push_str(&format!(
            "\n## {name} ({graph})\n\n```\n{}```\n",
            paper_table(&grasps)
        ));
    }
    let failed: Vec<&RunOutcome> = outcomes.iter().filter(|o| !o.completed()).collect();
    if !failed.is_empty() {
        md.push_str("\n## Failed runs\n\n");
        for o in failed {
            let why = o
                .error
                .as_deref()
                .unwrap_or("the report says the run failed");
            md.push_str(&format!("- {} seed {}: {why}\n", o.experiment, o.seed));
        }
    }
    md
}

/// summary.html: the same rows as the CSV files, drawn.
fn html_page(
    experiments: &[(String, String)],
    outcomes: &[RunOutcome],
    rows: &[Vec<String>],
    runs: &[Vec<String>],
) -> String {
    let described: Vec<html::Described> = experiments
        .iter()
        .map(|(name, _)| html::Described {
            name,
            report: outcomes
                .iter()
                .find(|o| &o.experiment == name && o.report.is_some())
                .and_then(|o| o.report.as_ref()),
        })
        .collect();
    let csv_rows = |file, header, rows| html::Csv { file, header, rows };
    html::summary_page(
        &described,
        &csv_rows("summary.csv", SUMMARY_HEADER, rows),
        &csv_rows("runs.csv", RUNS_HEADER, runs),
    )
}

/// Writes summary.csv, summary.md, runs.csv and summary.html into `dir`; returns what it wrote, for the
/// closing message.
pub fn write(
    dir: &Path,
    experiments: &[(String, String)],
    outcomes: &[RunOutcome],
) -> Result<String, Failure> {
    let rows = summary_rows(experiments, outcomes);
    let runs = run_rows(outcomes);
    let files = [
        ("summary.csv", csv(SUMMARY_HEADER, &rows)),
        ("summary.md", markdown(experiments, outcomes, &rows)),
        ("runs.csv", csv(RUNS_HEADER, &runs)),
        (
            "summary.html",
            html_page(experiments, outcomes, &rows, &runs),
        ),
    ];
    for (name, text) in &files {
        let path = dir.join(name);
        flowgrasp_engine::output::write_file(&path, text.as_bytes())
            .map_err(|e| Failure::runtime(format!("error: {e}")))?;
    }
    Ok(files
        .iter()
        .map(|(name, _)| dir.join(name).display().to_string())
        .collect::<Vec<_>>()
        .join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn outcome(
        experiment: &str,
        seed: u32,
        e_gp: f64,
        p99: f64,
        error: Option<&str>,
    ) -> RunOutcome {
        let report = json!({
            "ok": error.is_none(),
            "grasps": [{"shape": "box", "size_cm": [15.0, 10.0, 10.0], "e_gp_cm": e_gp, "e_gr_deg": 1.0,
                        "success": true, "d_p_cm": 0.5, "d_r_deg": 2.0, "q_g": 0.8}],
            "summary": {"placed": 1, "objects_total": 1, "all_placed": true, "refused": 1, "protective_stops": 0, "collisions": null},
            "timing": {"real_time_factor": 1.5, "latency": {"p50_us": p99 / 2.0, "p99_us": p99}},
        });
        RunOutcome {
            experiment: experiment.into(),
            seed,
            error: error.map(String::from),
            report: Some(report),
            wall_s: 2.0,
        }
    }

    #[test]
    fn pools_grasps_over_seeds_and_counts_failed_runs() {
        let outcomes = vec![
            outcome("a", 1, 1.0, 400.0, None),
            outcome("a", 2, 2.0, 900.0, Some("exit 1: error: boom")),
            outcome("b", 1, 0.5, 100.0, None),
        ];
        let experiments = vec![
            ("a".to_string(), "g.yaml".to_string()),
            ("b".into(), "g.yaml".into()),
        ];
        let text = csv(SUMMARY_HEADER, &summary_rows(&experiments, &outcomes));
        assert_eq!(
            text,
            format!(
                "{SUMMARY_HEADER}\n\
                 a,g.yaml,2,1,1,2,1.500,1.000,1.000,0.500,2.000,0.800,,2,0,1.50,325,900\n\
                 b,g.yaml,1,1,1,1,0.500,1.000,1.000,0.500,2.000,0.800,,1,0,1.50,50,100\n"
            )
        );
        let md = markdown(
            &experiments,
            &outcomes,
            &summary_rows(&experiments, &outcomes),
        );
        assert!(md.contains("- a seed 2: exit 1: error: boom"), "{md}");
        assert!(md.contains("## b (g.yaml)"), "{md}");
        assert_eq!(csv_field("x, \"y\""), "\"x, \"\"y\"\"\"");
    }
}
