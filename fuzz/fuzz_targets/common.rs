// Shared by the fuzz targets: read a whole stream, as the replay source does.
use flowgrasp_engine::replay::EventReader;
use flowgrasp_formats::format::Options;

/// Options from the first input byte: bit 0 chooses `on_error: skip`.
pub fn options(flags: u8) -> Options {
    let mut options = Options::new();
    let mode = if flags & 1 == 1 { "skip" } else { "fail" };
    options.insert("on_error".into(), serde_json::Value::from(mode));
    options
}

pub fn drain(mut reader: Box<dyn EventReader>) {
    let mut out = Vec::new();
    for _ in 0..1_000_000 {
        out.clear();
        match reader.read(&mut out, 977) {
            Ok(true) => {}
            Ok(false) | Err(_) => break,
        }
    }
    let _ = reader.locate(3);
}
