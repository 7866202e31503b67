//! The table of event file formats: how each is recognised, opened and written.
//!
//! A new format is one module with a `pub fn format() -> Format` and one line in [`all`].

use flowgrasp_engine::replay::{EventReader, EventWriter};
use flowgrasp_engine::spec::ParamSpec;
use flowgrasp_engine::{OpError, Resolution};
use std::io::Read;
use std::path::Path;

/// Format-specific options: the replay source's parameters (e.g. `topic` of a bag).
pub type Options = serde_json::Map<String, serde_json::Value>;

/// One file format.
pub struct Format {
    /// Short name (`text`, `csv`, `native`, `evt3`, ...); the replay source is `replay.<name>`.
    pub name: &'static str,
    /// Name of the graph source that replays it (`replay.<name>`).
    pub source: &'static str,
    pub doc: &'static str,
    /// File name endings, without the dot, lower case.
    pub extensions: &'static [&'static str],
    /// Whether the first bytes of a file (up to 4 KiB) are this format's magic.
    pub sniff: fn(&[u8]) -> bool,
    pub open: fn(&Path, &Options) -> Result<Box<dyn EventReader>, OpError>,
    /// Creates a writer, for formats flowgrasp can write.
    pub create: Option<fn(&Path, Option<Resolution>) -> Result<Box<dyn EventWriter>, OpError>>,
    /// Extra replay parameters of this format.
    pub params: fn() -> Vec<ParamSpec>,
}

pub fn no_params() -> Vec<ParamSpec> {
    Vec::new()
}

/// Opens a file for reading; the error names it.
pub fn open_file(path: &Path) -> Result<std::fs::File, OpError> {
    std::fs::File::open(path)
        .map_err(|e| OpError::new(format!("{}: cannot open: {e}", path.display())))
}

/// Every format, in detection order (magic bytes first, then extensions).
pub fn all() -> Vec<Format> {
    vec![
        crate::native::format(),
        crate::es::format(),
        crate::aedat4::format(),
        crate::evt3::format(),
        crate::evt2::format(),
        crate::rosbag1::format(),
        crate::rosbag2::format(),
        crate::text::csv_format(),
        crate::text::text_format(),
    ]
}

pub fn by_name(name: &str) -> Option<Format> {
    all().into_iter().find(|f| f.name == name)
}

/// The format of a file: by magic bytes first, then by extension.
pub fn detect(path: &Path) -> Result<Format, OpError> {
    if crate::rosbag2::is_bag_dir(path) {
        return by_name("rosbag2").ok_or_else(|| OpError::new("rosbag2 format missing"));
    }
    let mut head = Vec::new();
    let mut file = crate::format::open_file(path)?;
    (&mut file)
        .take(4096)
        .read_to_end(&mut head)
        .map_err(|e| OpError::new(format!("{}: cannot read: {e}", path.display())))?;
    if let Some(format) = all().into_iter().find(|f| (f.sniff)(&head)) {
        return Ok(format);
    }
    for_extension(path).ok_or_else(|| {
        let known: Vec<_> = all().iter().map(|f| f.name).collect();
        OpError::new(format!(
            "{}: unknown event file format (known: {}); give the format explicitly",
            path.display(),
            known.join(", ")
        ))
    })
}

/// The format named by a file's extension (for output files, which have no content yet).
pub fn for_extension(path: &Path) -> Option<Format> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    all()
        .into_iter()
        .find(|f| f.extensions.contains(&ext.as_str()))
}

/// Opens a reader for `path`, detecting the format when `format` is `auto`.
pub fn open(path: &Path, format: &str, options: &Options) -> Result<Box<dyn EventReader>, OpError> {
    let format = if format == "auto" {
        detect(path)?
    } else {
        by_name(format)
            .ok_or_else(|| OpError::new(format!("unknown event file format '{format}'")))?
    };
    (format.open)(path, options)
}
