//! `flowgrasp info` and `flowgrasp convert`.

use super::Failure;
use crate::formats::format::Options;
use std::path::Path;

/// `KEY=VALUE` reader options; values that read as numbers or booleans become those.
fn reader_options(options: &[String]) -> Result<Options, Failure> {
    let mut map = Options::new();
    for option in options {
        let Some((key, text)) = option.split_once('=') else {
            return Err(Failure::usage(format!(
                "error: --opt {option}: expected KEY=VALUE"
            )));
        };
        let value = serde_json::from_str::<serde_json::Value>(text)
            .ok()
            .filter(|v| v.is_number() || v.is_boolean())
            .unwrap_or_else(|| serde_json::Value::String(text.to_owned()));
        map.insert(key.to_owned(), value);
    }
    Ok(map)
}

pub fn info(file: &Path, format: &str, options: &[String]) -> Result<(), Failure> {
    let options = reader_options(options)?;
    let info = crate::formats::tools::info(file, format, &options)
        .map_err(|e| Failure::runtime(format!("error: {e}")))?;
    println!(
        "{}",
        serde_json::to_string_pretty(&info).unwrap_or_default()
    );
    Ok(())
}

pub fn convert(
    input: &Path,
    output: &Path,
    format: &str,
    options: &[String],
) -> Result<(), Failure> {
    let options = reader_options(options)?;
    match crate::formats::tools::convert(input, format, &options, output) {
        Ok(done) => {
            eprintln!(
                "converted {} events: {} -> {}",
                done.events,
                input.display(),
                output.display()
            );
            Ok(())
        }
        Err((done, e)) => {
            let partial = crate::engine::output::partial_path(output);
            let kept = if partial.exists() {
                format!(
                    "\nwrote the {} events read before the error to {}; {} is left as it was",
                    done.events,
                    partial.display(),
                    output.display()
                )
            } else {
                String::new()
            };
            Err(Failure::runtime(format!("error: {e}{kept}")))
        }
    }
}
