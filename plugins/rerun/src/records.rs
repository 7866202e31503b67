//! The cell's metrics: per grasp attempt the paper's errors as scalars, every record as text.

use crate::entities as e;
use crate::stream::Recorder;
use flowgrasp_engine::OpError;
use flowgrasp_engine::payload::Record;
use re_sdk_types::archetypes::{Scalars, TextLog};

pub fn metrics(out: &Recorder, time: u64, records: &[Record]) -> Result<(), OpError> {
    for record in records {
        let r = &record.0;
        out.at(r["t"].as_u64().unwrap_or(time));
        if r["type"] == "grasp" {
            for (entity, key) in [(e::E_GP, "e_gp_cm"), (e::E_GR, "e_gr_deg")] {
                if let Some(v) = r[key].as_f64() {
                    out.log(entity, &Scalars::single(v))?;
                }
            }
        }
        let level = match r["type"].as_str() {
            Some("refused" | "notice") => "WARN",
            _ => "INFO",
        };
        let line = flowgrasp_operators::sink_log::line(time, r);
        out.log(e::METRICS_LOG, &TextLog::new(line).with_level(level))?;
    }
    Ok(())
}
