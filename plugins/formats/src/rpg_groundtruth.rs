//! RPG/UZH Event Camera Dataset `groundtruth.txt`: one camera pose per line,
//! `t px py pz qx qy qz qw` (t in seconds, position in metres, orientation as a unit
//! quaternion of the camera in the world frame), and the `replay.poses` source that emits
//! them as `Payload::Poses`.
//!
//! Format: Mueggler et al., "The Event-Camera Dataset and Simulator", IJRR 2017, and the
//! dataset's README (rpg.ifi.uzh.ch/davis_data.html). Lines starting with `#` are comments.
//! Seconds become microseconds with integer arithmetic (nearest µs, half up), as for the
//! dataset's event files.

use flowgrasp_engine::operator::{Source, SourceOutput, SourceStatus};
use flowgrasp_engine::payload::StampedPose;
use flowgrasp_engine::spec::{OperatorSpec, ParamSpec, PathRole, PortSpec};
use flowgrasp_engine::{OpError, Payload, PortKind};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A streaming reader of `groundtruth.txt`.
pub struct PoseReader<R: Read> {
    lines: BufReader<R>,
    name: String,
    /// 1-based number of the last line read.
    line: u64,
    last_t: Option<u64>,
    text: String,
}

impl PoseReader<File> {
    pub fn open(path: &Path) -> Result<Self, OpError> {
        let file = crate::format::open_file(path)?;
        Ok(PoseReader::new(file, &path.display().to_string()))
    }
}

impl<R: Read> PoseReader<R> {
    pub fn new(input: R, name: &str) -> Self {
        PoseReader {
            lines: BufReader::new(input),
            name: name.to_owned(),
            line: 0,
            last_t: None,
            text: String::new(),
        }
    }

    /// Appends up to `max` poses to `out`; `Ok(false)` at the end. On error, `out` has the
    /// poses before the bad line, and the error names the file and line.
    pub fn read(&mut self, out: &mut Vec<StampedPose>, max: usize) -> Result<bool, OpError> {
        for _ in 0..max.max(1) {
            self.text.clear();
            // Lines are short; a line longer than 4 KiB is not a pose line.
            let n = (&mut self.lines)
                .take(4096)
                .read_line(&mut self.text)
                .map_err(|e| {
                    OpError::new(format!("{}:{}: read error: {e}", self.name, self.line + 1))
                })?;
            if n == 0 {
                return Ok(false);
            }
            self.line += 1;
            let line = self.text.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let pose = parse_pose(line).map_err(|what| self.error(&what))?;
            if let Some(last) = self.last_t
                && pose.t < last
            {
                return Err(
                    self.error(&format!("timestamp {} µs goes back from {last} µs", pose.t))
                );
            }
            self.last_t = Some(pose.t);
            out.push(pose);
        }
        Ok(true)
    }

    fn error(&self, what: &str) -> OpError {
        OpError::new(format!("{}:{}: {what}", self.name, self.line))
    }
}

/// Every pose of a file (for tools and tests; graphs stream them with `replay.poses`).
pub fn read_all(path: &Path) -> Result<Vec<StampedPose>, OpError> {
    let mut reader = PoseReader::open(path)?;
    let mut poses = Vec::new();
    while reader.read(&mut poses, 4096)? {}
    Ok(poses)
}

fn parse_pose(line: &str) -> Result<StampedPose, String> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    if fields.len() != 8 {
        return Err(format!(
            "expected 8 fields 't px py pz qx qy qz qw', found {}",
            fields.len()
        ));
    }
    let t = seconds_to_us(fields[0])
        .ok_or_else(|| format!("bad time '{}': expected seconds >= 0", fields[0]))?;
    let mut v = [0.0f64; 7];
    for (value, text) in v.iter_mut().zip(&fields[1..]) {
        *value = text
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite())
            .ok_or_else(|| format!("bad number '{text}'"))?;
    }
    let [px, py, pz, qx, qy, qz, qw] = v;
    let q = Quaternion::new(qw, qx, qy, qz);
    // A quaternion far from unit length is a corrupt line, not a rounding artefact.
    if (q.norm() - 1.0).abs() > 1e-3 {
        return Err(format!(
            "quaternion ({qx}, {qy}, {qz}, {qw}) has norm {:.6}, expected 1",
            q.norm()
        ));
    }
    let pose = Isometry3::from_parts(
        Translation3::new(px, py, pz),
        UnitQuaternion::from_quaternion(q),
    );
    Ok(StampedPose { t, pose })
}

/// `SSS.fffffff` seconds to microseconds, rounding the seventh fractional digit half up.
pub fn seconds_to_us(text: &str) -> Option<u64> {
    let (int, frac) = text.split_once('.').unwrap_or((text, ""));
    if (int.is_empty() && frac.is_empty()) || int.len() > 12 {
        return None;
    }
    if !int.bytes().all(|b| b.is_ascii_digit()) || !frac.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let seconds: u64 = if int.is_empty() { 0 } else { int.parse().ok()? };
    let digit = |i: usize| frac.as_bytes().get(i).map_or(0, |d| (d - b'0') as u64);
    let micros = (0..6).fold(0, |acc, i| acc * 10 + digit(i));
    Some(seconds * 1_000_000 + micros + (digit(6) >= 5) as u64)
}

/// `replay.poses`: the poses of a `groundtruth.txt` as `poses` batches at their times.
pub fn replay_poses_spec() -> OperatorSpec {
    OperatorSpec::source(
        "replay.poses",
        "replay camera poses from an RPG/UZH groundtruth.txt (t px py pz qx qy qz qw, t in seconds)",
        |ctx| {
            let path = PathBuf::from(ctx.params.get("path").and_then(|p| p.as_str()).unwrap_or_default());
            let speed = ctx.params.get("speed").and_then(|v| v.as_f64()).unwrap_or(0.0);
            let batch = ctx.params.get("batch_poses").and_then(|v| v.as_u64()).unwrap_or(1).max(1) as usize;
            Ok(Box::new(PoseReplay::new(PoseReader::open(&path)?, speed, batch)) as Box<dyn Source>)
        },
    )
    .output(PortSpec::new("poses", PortKind::Poses, "camera-to-world poses, each batch at its first pose's time"))
    .param(ParamSpec::path("path", PathRole::InputFile, "groundtruth.txt"))
    .param(ParamSpec::float("speed", 0.0, "0 = as fast as possible; S > 0 paces poses at S x real time").range(0.0, 1e6))
    .param(ParamSpec::int("batch_poses", 1, "poses per batch (equal times are never split)").range(1.0, 1e6))
}

/// Emits poses in batches whose time is their first pose's time; batch times strictly
/// increase because a run of equal timestamps is never split.
pub struct PoseReplay<R: Read> {
    reader: PoseReader<R>,
    speed: f64,
    batch: usize,
    pending: Vec<StampedPose>,
    done: bool,
    error: Option<OpError>,
    clock: Option<(Instant, u64)>,
}

impl<R: Read> PoseReplay<R> {
    pub fn new(reader: PoseReader<R>, speed: f64, batch: usize) -> Self {
        PoseReplay {
            reader,
            speed,
            batch,
            pending: Vec::new(),
            done: false,
            error: None,
            clock: None,
        }
    }
}

impl<R: Read> Source for PoseReplay<R> {
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        // Read until the batch (extended over equal times) has a pose after it, or the end.
        let len = loop {
            let finished = self.done || self.error.is_some();
            let mut len = self.batch.min(self.pending.len());
            if len > 0 {
                let last_t = self.pending[len - 1].t;
                len += self.pending[len..]
                    .iter()
                    .take_while(|p| p.t == last_t)
                    .count();
            }
            if finished || (len > 0 && len < self.pending.len()) {
                break len;
            }
            match self.reader.read(&mut self.pending, self.batch + 1) {
                Ok(more) => self.done = !more,
                Err(e) => self.error = Some(e),
            }
        };
        if len > 0 {
            let last_t = self.pending[len - 1].t;
            let t0 = self.pending[0].t;
            if self.speed > 0.0 {
                let (start, first) = *self.clock.get_or_insert((Instant::now(), t0));
                let due = start + Duration::from_secs_f64((t0 - first) as f64 / 1e6 / self.speed);
                if Instant::now() < due {
                    return Ok(SourceStatus::WaitUntil(due));
                }
            }
            let rest = self.pending.split_off(len);
            let batch = std::mem::replace(&mut self.pending, rest);
            out.emit(0, t0, Payload::Poses(batch));
            out.advance_to(last_t + 1);
        }
        if (self.done || self.error.is_some()) && self.pending.is_empty() {
            return match self.error.take() {
                Some(e) => Err(e),
                None => Ok(SourceStatus::Done),
            };
        }
        Ok(SourceStatus::Continue)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> (Vec<StampedPose>, Option<OpError>) {
        let mut reader = PoseReader::new(text.as_bytes(), "groundtruth.txt");
        let mut out = Vec::new();
        loop {
            match reader.read(&mut out, 2) {
                Ok(true) => {}
                Ok(false) => return (out, None),
                Err(e) => return (out, Some(e)),
            }
        }
    }

    #[test]
    fn parses_rpg_lines_exactly() {
        let (poses, error) = read(
            "# timestamp tx ty tz qx qy qz qw\n\
             1.8036000000 0.4 0.5 0.6 0 0 0 1\n\
             1.8086000004 -0.1 0.2 1.5 0.0 0.7071068 0.0 0.7071068\n",
        );
        assert!(error.is_none());
        assert_eq!(poses.len(), 2);
        assert_eq!(poses[0].t, 1_803_600);
        assert_eq!(poses[1].t, 1_808_600);
        assert_eq!(
            poses[0].pose.translation.vector,
            nalgebra::Vector3::new(0.4, 0.5, 0.6)
        );
        let rotated = poses[1].pose.rotation * nalgebra::Vector3::x();
        assert!(
            (rotated - nalgebra::Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-6,
            "{rotated}"
        );
    }

    #[test]
    fn bad_lines_are_named_after_the_poses_before() {
        let (poses, error) = read("1.0 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0\n");
        assert_eq!(poses.len(), 1);
        assert_eq!(
            error.unwrap().message(),
            "groundtruth.txt:2: expected 8 fields 't px py pz qx qy qz qw', found 7"
        );
        let (_, error) = read("1.0 0 0 0 0 0 0 2\n");
        assert!(error.unwrap().message().contains("has norm 2.000000"));
        let (_, error) = read("1.0 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n");
        assert_eq!(
            error.unwrap().message(),
            "groundtruth.txt:2: timestamp 500000 µs goes back from 1000000 µs"
        );
        let (_, error) = read("-1.0 0 0 0 0 0 0 1\n");
        assert!(error.unwrap().message().contains("bad time '-1.0'"));
    }

    #[test]
    fn source_emits_batches_at_their_first_time_without_splitting_equal_times() {
        let text = "1.0 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n2.0 0 0 0 0 0 0 1\n3.0 0 0 0 0 0 0 1\n";
        let mut source = PoseReplay::new(PoseReader::new(text.as_bytes(), "g.txt"), 0.0, 1);
        let mut emitted = Vec::new();
        let mut out = SourceOutput::new(0);
        loop {
            let status = source.poll(&mut out).unwrap();
            for (port, time, payload) in out.take() {
                let Payload::Poses(poses) = payload else {
                    panic!("not poses")
                };
                emitted.push((port, time, poses.len()));
            }
            if status == SourceStatus::Done {
                break;
            }
        }
        assert_eq!(
            emitted,
            [(0, 1_000_000, 2), (0, 2_000_000, 1), (0, 3_000_000, 1)]
        );
        assert_eq!(out.frontier(), 3_000_001);
    }
}
