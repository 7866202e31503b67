//! `flowgrasp info` and `flowgrasp convert`.

use super::Failure;
use std::path::Path;

pub fn info(file: &Path, format: &str) -> Result<(), Failure> {
    let info = flowgrasp::formats::tools::info(file, format)
        .map_err(|e| Failure::runtime(format!("error: {e}")))?;
    println!(
        "{}",
        serde_json::to_string_pretty(&info).unwrap_or_default()
    );
    Ok(())
}

pub fn convert(input: &Path, output: &Path, format: &str) -> Result<(), Failure> {
    match flowgrasp::formats::tools::convert(input, format, output) {
        Ok(done) => {
            eprintln!(
                "converted {} events: {} -> {}",
                done.events,
                input.display(),
                output.display()
            );
            Ok(())
        }
        Err((done, e)) => Err(Failure::runtime(format!(
            "error: {e}\nwrote the {} events read before the error to {}",
            done.events,
            output.display()
        ))),
    }
}
