// Shared by the fuzz targets: read a whole stream, as the replay source does.
use flowgrasp_engine::replay::{Anomalies, EventChecks, EventReader};
use flowgrasp_formats::format::Options;

/// Options from the first input byte: bit 0 chooses `on_error: skip`.
#[allow(dead_code)] // the text reader has no options
pub fn options(flags: u8) -> Options {
    let mut options = Options::new();
    let mode = if flags & 1 == 1 { "skip" } else { "fail" };
    options.insert("on_error".into(), serde_json::Value::from(mode));
    options
}

/// Reads everything, checking the events for anomalies as `info` does.
pub fn drain(mut reader: Box<dyn EventReader>) {
    let mut out = Vec::new();
    let (mut checks, mut anomalies) = (EventChecks::default(), Anomalies::default());
    for _ in 0..1_000_000 {
        out.clear();
        let more = reader.read(&mut out, 977);
        checks.check(&out, reader.resolution(), &mut anomalies);
        match more {
            Ok(true) => {}
            Ok(false) | Err(_) => break,
        }
    }
    let _ = reader.locate(3);
    let _ = reader.anomalies().merged(&anomalies);
}
