//! Atomic outputs: the target changes only at a successful end.

use super::*;
use std::io::Write;

fn setup() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    let target = dir.path().join("out.txt");
    std::fs::write(&target, "old contents\n").expect("write old");
    (dir, target)
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| format!("<{e}>"))
}

#[test]
fn the_partial_name_is_the_target_name_with_partial_appended() {
    assert_eq!(
        partial_path(Path::new("a/run.fgr")),
        PathBuf::from("a/run.fgr.partial")
    );
}

#[test]
fn a_commit_replaces_the_target_and_leaves_no_partial() {
    let (_dir, target) = setup();
    let mut out = AtomicOutput::create(&target).unwrap();
    out.write_all(b"new\n").unwrap();
    assert_eq!(
        read(&target),
        "old contents\n",
        "replaced before the commit"
    );
    out.commit().unwrap();
    drop(out);
    assert_eq!(read(&target), "new\n");
    assert!(!partial_path(&target).exists());
}

#[test]
fn a_dropped_output_keeps_the_target_and_its_data_in_the_partial() {
    let (_dir, target) = setup();
    let mut out = AtomicOutput::create(&target).unwrap();
    out.write_all(b"half").unwrap();
    assert_eq!(
        out.abandon_note().as_deref(),
        Some(
            format!(
                "{}: left as it was; what was written is in {}.partial",
                target.display(),
                target.display()
            )
            .as_str()
        )
    );
    drop(out);
    assert_eq!(read(&target), "old contents\n");
    assert_eq!(read(&partial_path(&target)), "half");
}

#[test]
fn a_dropped_empty_output_leaves_nothing_behind() {
    let (_dir, target) = setup();
    let out = AtomicOutput::create(&target).unwrap();
    assert_eq!(out.abandon_note(), None);
    drop(out);
    assert_eq!(read(&target), "old contents\n");
    assert!(!partial_path(&target).exists());
}

#[test]
fn a_run_replaces_its_targets_only_when_it_succeeds() {
    let (_dir, target) = setup();
    let outputs = Outputs::deferred();
    let mut out = outputs.create(&target).unwrap();
    out.write_all(b"new\n").unwrap();
    out.commit().unwrap();
    drop(out);
    assert_eq!(
        read(&target),
        "old contents\n",
        "replaced before the run ended"
    );
    assert_eq!(outputs.conclude(true), Vec::<String>::new());
    assert_eq!(read(&target), "new\n");
    assert!(!partial_path(&target).exists());
}

#[test]
fn a_failed_run_keeps_every_target_even_a_committed_one() {
    let (dir, target) = setup();
    let empty_target = dir.path().join("empty.txt");
    let outputs = Outputs::deferred();
    let mut out = outputs.create(&target).unwrap();
    out.write_all(b"short\n").unwrap();
    out.commit().unwrap();
    let empty = outputs.create(&empty_target).unwrap();
    drop((out, empty));
    assert_eq!(
        outputs.conclude(false),
        vec![format!(
            "{}: left as it was (the run failed); what was written is in {}.partial",
            target.display(),
            target.display()
        )]
    );
    assert_eq!(read(&target), "old contents\n");
    assert_eq!(read(&partial_path(&target)), "short\n");
    assert!(!empty_target.exists() && !partial_path(&empty_target).exists());
}

#[test]
fn a_successful_run_with_an_unfinished_output_reports_it() {
    let (_dir, target) = setup();
    let outputs = Outputs::deferred();
    let mut out = outputs.create(&target).unwrap();
    out.write_all(b"x").unwrap();
    drop(out);
    assert_eq!(
        outputs.conclude(true),
        vec![format!(
            "{}: left as it was (its writer did not finish); what was written is in {}.partial",
            target.display(),
            target.display()
        )]
    );
    assert_eq!(read(&target), "old contents\n");
}

#[test]
fn an_output_into_a_missing_folder_names_target_and_partial() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("no/such/out.txt");
    let e = AtomicOutput::create(&target).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!(
            "{}: cannot create {}.partial: ",
            target.display(),
            target.display()
        )),
        "{e}"
    );
}
