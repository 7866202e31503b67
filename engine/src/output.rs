//! Output files that replace their target only at a successful end.
//!
//! Every writer of a user-named path writes to `NAME.partial` beside `NAME` and renames it
//! over `NAME` when it is done: a run that fails, or is killed, never leaves a half-written
//! or emptied file where a good one was. What a failed writer wrote is kept in
//! `NAME.partial` (nothing already read is lost), unless it wrote nothing.
//!
//! Outside a graph run an output replaces its target at [`AtomicOutput::commit`]. In a run,
//! the sinks commit as their input ends, but the files replace their targets only once the
//! whole run ended without error ([`Outputs::conclude`]): a sink whose input stopped because
//! a source failed has a complete-looking but short file.

use crate::OpError;
use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};

/// The temporary file an output is written to: `NAME.partial` in the target's folder (the
/// same file system, so the final rename is atomic).
pub fn partial_path(target: &Path) -> PathBuf {
    let mut name = target.as_os_str().to_owned();
    name.push(".partial");
    PathBuf::from(name)
}

/// Writes a whole file at once through its `.partial` file: `path` has the old contents or
/// the new ones, never a part.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), OpError> {
    let mut out = AtomicOutput::create(path)?;
    out.write_all(bytes)
        .map_err(|e| OpError::new(format!("{}: write: {e}", out.partial.display())))?;
    out.commit()
}

/// Where the outputs of one run (or of one command) are settled. The default commits each
/// output at once; [`Outputs::deferred`] waits for [`Outputs::conclude`].
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    deferred: Option<Arc<Mutex<Vec<Pending>>>>,
}

#[derive(Debug)]
struct Pending {
    target: PathBuf,
    partial: PathBuf,
    committed: bool,
}

impl Outputs {
    /// Outputs that replace their targets together, at [`Outputs::conclude`].
    pub fn deferred() -> Self {
        Outputs {
            deferred: Some(Arc::default()),
        }
    }

    /// Starts writing `target` (through its `.partial` file, created or emptied now).
    pub fn create(&self, target: &Path) -> Result<AtomicOutput, OpError> {
        let partial = partial_path(target);
        let file = File::create(&partial).map_err(|e| {
            OpError::new(format!(
                "{}: cannot create {}: {e}",
                target.display(),
                partial.display()
            ))
        })?;
        let slot = self.deferred.as_ref().map(|pending| {
            let mut pending = pending.lock().unwrap_or_else(PoisonError::into_inner);
            pending.push(Pending {
                target: target.to_owned(),
                partial: partial.clone(),
                committed: false,
            });
            pending.len() - 1
        });
        Ok(AtomicOutput {
            file,
            target: target.to_owned(),
            partial,
            outputs: self.clone(),
            slot,
            committed: false,
        })
    }

    /// Settles every output created through `self`, after their writers are closed: when
    /// `ok` (the run succeeded), committed outputs replace their targets; otherwise, or for
    /// an output never committed, the target is left as it was and the `.partial` file is
    /// kept (or removed when empty). Returns one error line per output that did not replace
    /// its target although it held data, or could not be renamed.
    pub fn conclude(&self, ok: bool) -> Vec<String> {
        let Some(pending) = &self.deferred else {
            return Vec::new();
        };
        let pending = std::mem::take(&mut *pending.lock().unwrap_or_else(PoisonError::into_inner));
        let mut errors = Vec::new();
        for p in pending {
            let result = if ok && p.committed {
                replace(&p.partial, &p.target)
            } else {
                let why = if ok {
                    "its writer did not finish"
                } else {
                    "the run failed"
                };
                keep_partial(&p.partial, &p.target, why)
            };
            errors.extend(result.err());
        }
        errors
    }

    fn mark_committed(&self, slot: usize) {
        if let Some(pending) = &self.deferred
            && let Some(p) = pending
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .get_mut(slot)
        {
            p.committed = true;
        }
    }
}

/// Renames `partial` over `target`.
fn replace(partial: &Path, target: &Path) -> Result<(), String> {
    std::fs::rename(partial, target).map_err(|e| {
        format!(
            "{}: cannot replace it with {}: {e}",
            target.display(),
            partial.display()
        )
    })
}

/// After a failure: removes an empty `partial`; keeps one with data and says where it is.
fn keep_partial(partial: &Path, target: &Path, why: &str) -> Result<(), String> {
    match std::fs::metadata(partial) {
        Ok(m) if m.len() == 0 => {
            let _ = std::fs::remove_file(partial);
            Ok(())
        }
        Ok(_) => Err(format!(
            "{}: left as it was ({why}); what was written is in {}",
            target.display(),
            partial.display()
        )),
        Err(_) => Ok(()),
    }
}

/// A file being written under `NAME.partial`; see the module documentation.
#[derive(Debug)]
pub struct AtomicOutput {
    file: File,
    target: PathBuf,
    partial: PathBuf,
    outputs: Outputs,
    /// The output's place in a deferred set.
    slot: Option<usize>,
    committed: bool,
}

impl AtomicOutput {
    /// Starts writing `target` outside a run: it is replaced at [`AtomicOutput::commit`].
    pub fn create(target: &Path) -> Result<Self, OpError> {
        Outputs::default().create(target)
    }

    pub fn target(&self) -> &Path {
        &self.target
    }

    pub fn partial(&self) -> &Path {
        &self.partial
    }

    /// Ends a successful write (after the caller flushed its buffers into this file): the
    /// data is synced, then replaces the target now, or in a run when the run succeeds.
    pub fn commit(&mut self) -> Result<(), OpError> {
        if self.committed {
            return Ok(());
        }
        self.file
            .sync_all()
            .map_err(|e| OpError::new(format!("{}: sync: {e}", self.partial.display())))?;
        match self.slot {
            Some(slot) => self.outputs.mark_committed(slot),
            None => replace(&self.partial, &self.target).map_err(OpError::new)?,
        }
        self.committed = true;
        Ok(())
    }

    /// What happens to the output if it is dropped now, uncommitted, outside a run: the
    /// error line naming the kept `.partial` file, or `None` when it holds nothing.
    pub fn abandon_note(&self) -> Option<String> {
        let len = self.file.metadata().map_or(0, |m| m.len());
        (len > 0).then(|| {
            format!(
                "{}: left as it was; what was written is in {}",
                self.target.display(),
                self.partial.display()
            )
        })
    }
}

/// A byte sink that can be made final, so that a writer generic over its output (a file or
/// memory in tests) ends the same way on both: a file replaces its target, memory does
/// nothing.
pub trait Commit {
    fn commit(&mut self) -> Result<(), OpError>;
    /// The name errors give the sink.
    fn label(&self) -> String;
}

impl Commit for AtomicOutput {
    fn commit(&mut self) -> Result<(), OpError> {
        AtomicOutput::commit(self)
    }
    fn label(&self) -> String {
        self.partial.display().to_string()
    }
}

/// Flushes the buffer first.
impl<W: Write + Commit> Commit for std::io::BufWriter<W> {
    fn commit(&mut self) -> Result<(), OpError> {
        flushed_then_committed(self)
    }
    fn label(&self) -> String {
        self.get_ref().label()
    }
}

/// Flushes the buffer first.
impl<W: Write + Commit> Commit for std::io::LineWriter<W> {
    fn commit(&mut self) -> Result<(), OpError> {
        flushed_then_committed(self)
    }
    fn label(&self) -> String {
        self.get_ref().label()
    }
}

trait Buffered: Write {
    type Inner: Commit;
    fn inner(&mut self) -> &mut Self::Inner;
}

impl<W: Write + Commit> Buffered for std::io::BufWriter<W> {
    type Inner = W;
    fn inner(&mut self) -> &mut W {
        self.get_mut()
    }
}

impl<W: Write + Commit> Buffered for std::io::LineWriter<W> {
    type Inner = W;
    fn inner(&mut self) -> &mut W {
        self.get_mut()
    }
}

fn flushed_then_committed<B: Buffered>(buffer: &mut B) -> Result<(), OpError> {
    if let Err(e) = buffer.flush() {
        let label = buffer.inner().label();
        return Err(OpError::new(format!("{label}: write: {e}")));
    }
    buffer.inner().commit()
}

impl Commit for std::io::Cursor<Vec<u8>> {
    fn commit(&mut self) -> Result<(), OpError> {
        Ok(())
    }
    fn label(&self) -> String {
        "memory".into()
    }
}

/// Where a sink writes: standard output or error (`-`), or a file that replaces its target
/// at a successful end.
pub enum Destination {
    Stdout(std::io::Stdout),
    Stderr(std::io::Stderr),
    File(AtomicOutput),
}

impl Destination {
    /// `path`, or the standard stream `std` ("stdout" or "stderr") when `path` is `-`.
    pub fn open(path: &str, std: StdStream, outputs: &Outputs) -> Result<Self, OpError> {
        Ok(match (path, std) {
            ("-", StdStream::Out) => Destination::Stdout(std::io::stdout()),
            ("-", StdStream::Err) => Destination::Stderr(std::io::stderr()),
            _ => Destination::File(outputs.create(Path::new(path))?),
        })
    }
}

/// The standard stream `-` names for a sink.
#[derive(Clone, Copy, Debug)]
pub enum StdStream {
    Out,
    Err,
}

impl Write for Destination {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Destination::Stdout(out) => out.write(buf),
            Destination::Stderr(out) => out.write(buf),
            Destination::File(out) => out.write(buf),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Destination::Stdout(out) => out.flush(),
            Destination::Stderr(out) => out.flush(),
            Destination::File(out) => out.flush(),
        }
    }
}

impl Commit for Destination {
    fn commit(&mut self) -> Result<(), OpError> {
        match self {
            Destination::File(out) => out.commit(),
            _ => self
                .flush()
                .map_err(|e| OpError::new(format!("{}: flush: {e}", self.label()))),
        }
    }
    fn label(&self) -> String {
        match self {
            Destination::Stdout(_) => "standard output".into(),
            Destination::Stderr(_) => "standard error".into(),
            Destination::File(out) => out.label(),
        }
    }
}

impl Write for AtomicOutput {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl Seek for AtomicOutput {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.file.seek(pos)
    }
}

impl Drop for AtomicOutput {
    /// Outside a run an uncommitted output keeps its target as it was: an empty `.partial`
    /// is removed, one with data stays (a run's set settles its own in `conclude`).
    fn drop(&mut self) {
        if self.committed || self.slot.is_some() {
            return;
        }
        let _ = keep_partial(&self.partial, &self.target, "the write failed");
    }
}

#[cfg(test)]
#[path = "output_tests.rs"]
mod tests;
