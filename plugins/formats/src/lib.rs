//! flowgrasp-formats: event file readers and writers, their replay sources, and the
//! generic `record` and `sink.jsonl` sinks. One module per format; [`format::all`] lists them.

pub mod aedat4;
pub mod bag;
pub mod bag_events;
pub mod bag_poses;
pub mod db3;
pub mod dv_net;
pub mod es;
pub mod evt2;
pub mod evt3;
pub mod evt3_writer;
pub mod format;
pub mod jsonl;
pub mod mcap;
pub mod native;
pub mod prophesee_header;
pub mod ros_msgs;
pub mod rosbag1;
pub mod rosbag2;
pub mod rpg_calib;
pub mod rpg_groundtruth;
pub mod text;
pub mod tools;
pub mod word_stream;

use flowgrasp_engine::replay::{ReplayOptions, ReplaySource};
use flowgrasp_engine::spec::{OperatorSpec, ParamProblem, ParamSpec, PathRole, PortSpec};
use flowgrasp_engine::{OpError, PortKind, Registry, Source};
use std::path::{Path, PathBuf};

/// Registers a replay source per format, `replay.file` (any format, detected), `record` and
/// `sink.jsonl`.
pub fn register(registry: &mut Registry) {
    for format in format::all() {
        if format.name == "native" {
            continue; // replay.native replays any kind, not only events
        }
        registry.register(replay_spec(
            format.source,
            format.doc,
            Some(format.name),
            (format.params)(),
        ));
    }
    registry.register(replay_spec(
        "replay.file",
        "replay an event file of any format (format: auto detects it by magic bytes or extension)",
        None,
        Vec::new(),
    ));
    registry.register(native::replay_spec());
    registry.register(native::record_spec());
    registry.register(jsonl::spec());
    registry.register(rpg_groundtruth::replay_poses_spec());
    registry.register(rpg_calib::replay_camera_spec());
    registry.register(bag_poses::replay_poses_spec());
    registry.register(bag_poses::replay_camera_spec());
    dv_net::register(registry);
}

/// The replay source of one format (or of any, when `format` is `None`).
fn replay_spec(
    name: &'static str,
    doc: &'static str,
    format: Option<&'static str>,
    extra: Vec<ParamSpec>,
) -> OperatorSpec {
    // A ROS 2 bag is a folder; every other format is one file.
    let role = match format {
        None | Some("rosbag2") => PathRole::InputFileOrFolder,
        Some(_) => PathRole::InputFile,
    };
    let mut spec = OperatorSpec::source(name, doc, move |ctx| {
        let path = ctx
            .params
            .get("path")
            .and_then(|p| p.as_str())
            .map(PathBuf::from)
            .unwrap_or_default();
        let format = match format {
            Some(name) => name.to_owned(),
            None => ctx
                .params
                .get("format")
                .and_then(|f| f.as_str())
                .unwrap_or("auto")
                .to_owned(),
        };
        let reader = format::open(&path, &format, &ctx.params)?;
        let options = ReplayOptions::from_params(&ctx.params)?;
        Ok(Box::new(ReplaySource::new(reader, options)) as Box<dyn Source>)
    })
    .output(PortSpec::new(
        "events",
        PortKind::Events,
        "the recorded events, with their recorded timestamps",
    ))
    .param(ParamSpec::path("path", role, "event file"));
    if role == PathRole::InputFileOrFolder {
        spec = spec.validate(|p: &PathParam, _| {
            bag_folder_problem(Path::new(&p.path)).into_iter().collect()
        });
    }
    if format.is_none() {
        spec = spec.param(ParamSpec::choice(
            "format",
            format_names(),
            "auto",
            "file format; auto detects it",
        ));
    }
    spec.params(extra).params(ReplayOptions::params())
}

#[derive(serde::Deserialize)]
pub(crate) struct PathParam {
    pub path: String,
}

/// A folder given as an input must be a ROS 2 bag (metadata.yaml and its storage files).
pub(crate) fn bag_folder_problem(path: &Path) -> Option<ParamProblem> {
    (path.is_dir() && !rosbag2::is_bag_dir(path)).then(|| {
        ParamProblem::new(
            "path",
            format!("names a folder that is not a ROS 2 bag: {}", path.display()),
        )
    })
}

/// `auto` and the name of every format, for the `format` parameter.
fn format_names() -> &'static [&'static str] {
    static NAMES: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
    NAMES.get_or_init(|| {
        std::iter::once("auto")
            .chain(format::all().iter().map(|f| f.name))
            .collect()
    })
}

/// Opens any event file for tools and tests.
pub fn open(
    path: &std::path::Path,
) -> Result<Box<dyn flowgrasp_engine::replay::EventReader>, OpError> {
    format::open(path, "auto", &format::Options::new())
}
