//! Rules on parameters beyond their type and range, checked by `flowgrasp check` (and `run`
//! before it starts) so that a graph that checks clean does not fail on its parameters once
//! running: what a path must name (its [`PathRole`]), and each operator's own rules (a
//! [`Validator`], such as "a list of 4 numbers" or "min below max").

use crate::OpError;
use serde::de::DeserializeOwned;
use serde_json::{Map, Value};
use std::path::Path;
use std::sync::Arc;

/// What a path parameter names; the checker tests it after resolving the path against the
/// graph's folder (`-`, standard input or output, is not tested).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathRole {
    /// An existing file that is read.
    InputFile,
    /// An existing file or folder that is read (a ROS 2 bag is a folder).
    InputFileOrFolder,
    /// A file that is written (replaced if it exists) in an existing folder.
    OutputFile,
    /// A folder that is written into; created with its parents if missing.
    OutputFolder,
}

impl PathRole {
    pub fn is_input(self) -> bool {
        matches!(self, PathRole::InputFile | PathRole::InputFileOrFolder)
    }

    /// Why `path` cannot serve in this role, as the rest of "parameter 'P' ...".
    pub fn problem(self, path: &Path) -> Option<String> {
        let shown = path.display();
        let folder = path.is_dir();
        match self {
            PathRole::InputFile | PathRole::InputFileOrFolder if !path.exists() => {
                Some(format!("names no file: {shown}"))
            }
            PathRole::InputFile if folder => Some(format!("names a folder, not a file: {shown}")),
            PathRole::OutputFile if folder => Some(format!("names a folder, not a file: {shown}")),
            PathRole::OutputFile => {
                let parent = match path.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p,
                    _ => Path::new("."),
                };
                (!parent.is_dir())
                    .then(|| format!("is in a folder that does not exist: {}", parent.display()))
            }
            PathRole::OutputFolder => {
                // The nearest existing ancestor must be a folder for create_dir_all.
                let existing = path.ancestors().find(|p| p.exists());
                match existing {
                    Some(p) if !p.is_dir() => {
                        Some(format!("cannot be a folder: {} is a file", p.display()))
                    }
                    _ => None,
                }
            }
            _ => None,
        }
    }
}

/// A problem with one parameter: its name (located by the checker at its value) and the
/// rest of the sentence "parameter 'P' ...", such as "must be 4 numbers, got 1".
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamProblem {
    pub param: String,
    pub message: String,
}

impl ParamProblem {
    pub fn new(param: impl Into<String>, message: impl Into<String>) -> Self {
        ParamProblem {
            param: param.into(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for ParamProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "parameter '{}' {}", self.param, self.message)
    }
}

/// The problems as the constructor's error, or `Ok` when there are none (constructors call
/// the same rules as the checker, for callers that build nodes without checking a graph).
pub fn refuse(problems: Vec<ParamProblem>) -> Result<(), OpError> {
    if problems.is_empty() {
        return Ok(());
    }
    Err(refusal(&problems))
}

/// The problems as one error, `; ` between them.
pub fn refusal(problems: &[ParamProblem]) -> OpError {
    let lines: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
    OpError::new(lines.join("; "))
}

/// An operator's own rules over its parameters (defaults filled in, paths resolved); the
/// graph's folder resolves other relative names (a scene file).
pub type Validator = Arc<dyn Fn(&Map<String, Value>, &Path) -> Vec<ParamProblem> + Send + Sync>;

/// A validator over the operator's typed params struct.
pub fn typed<P: DeserializeOwned>(
    rules: impl Fn(&P, &Path) -> Vec<ParamProblem> + Send + Sync + 'static,
) -> Validator {
    Arc::new(move |params, base| {
        match serde_json::from_value::<P>(Value::Object(params.clone())) {
            Ok(p) => rules(&p, base),
            // The declarations and the struct disagree: a defect of the operator, reported
            // rather than hidden (the registry test deserialises every spec's defaults).
            Err(e) => vec![ParamProblem::new("", format!("cannot be read: {e}"))],
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_role_says_what_its_path_must_name() {
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        std::fs::write(d.join("f.txt"), "x").expect("write");
        std::fs::create_dir(d.join("sub")).expect("mkdir");
        let problem = |role: PathRole, name: &str| role.problem(&d.join(name));
        let at = |name: &str| d.join(name).display().to_string();
        assert_eq!(problem(PathRole::InputFile, "f.txt"), None);
        assert_eq!(
            problem(PathRole::InputFile, "no.txt"),
            Some(format!("names no file: {}", at("no.txt")))
        );
        assert_eq!(
            problem(PathRole::InputFile, "sub"),
            Some(format!("names a folder, not a file: {}", at("sub")))
        );
        assert_eq!(problem(PathRole::InputFileOrFolder, "sub"), None);
        assert_eq!(
            problem(PathRole::InputFileOrFolder, "no"),
            Some(format!("names no file: {}", at("no")))
        );
        assert_eq!(problem(PathRole::OutputFile, "f.txt"), None);
        assert_eq!(problem(PathRole::OutputFile, "new.txt"), None);
        assert_eq!(
            problem(PathRole::OutputFile, "sub"),
            Some(format!("names a folder, not a file: {}", at("sub")))
        );
        assert_eq!(
            problem(PathRole::OutputFile, "no/new.txt"),
            Some(format!("is in a folder that does not exist: {}", at("no")))
        );
        assert_eq!(problem(PathRole::OutputFolder, "no/deeper"), None);
        assert_eq!(
            problem(PathRole::OutputFolder, "f.txt/png"),
            Some(format!("cannot be a folder: {} is a file", at("f.txt")))
        );
        // A bare file name is written in the working folder.
        assert_eq!(PathRole::OutputFile.problem(Path::new("out.jsonl")), None);
    }

    #[test]
    fn problems_read_as_one_sentence_each() {
        assert_eq!(refuse(Vec::new()), Ok(()));
        let problems = vec![
            ParamProblem::new("a", "must be 2 numbers, got 1"),
            ParamProblem::new("b", "= 3 must be even"),
        ];
        assert_eq!(
            refuse(problems).unwrap_err().message(),
            "parameter 'a' must be 2 numbers, got 1; parameter 'b' = 3 must be even"
        );
    }
}
