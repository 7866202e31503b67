//! Deserialisation of the ROS messages flowgrasp reads from bags, in both wire formats:
//! ROS 1 (little-endian, packed, `uint32` length before strings and arrays; ROS wiki
//! "msg serialization") and ROS 2 CDR (4-byte encapsulation header, then fields aligned to
//! their size relative to the end of that header; OMG DDS-XTypes / CDR).
//!
//! Messages: `event_camera_msgs/EventPacket`, `dvs_msgs/EventArray`,
//! `geometry_msgs/PoseStamped` and `sensor_msgs/CameraInfo`.

use flowgrasp_engine::camera::{CameraGeometry, Distortion, Intrinsics};
use flowgrasp_engine::payload::StampedPose;
use flowgrasp_engine::{Event, Resolution};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

/// Wire format of a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wire {
    Ros1,
    Cdr,
}

/// A bounds-checked reader over one serialised message.
pub struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
    /// Start of the aligned payload (after the CDR encapsulation header).
    origin: usize,
    align: bool,
    big_endian: bool,
}

pub type Result<T> = std::result::Result<T, String>;

impl<'a> Cursor<'a> {
    pub fn new(data: &'a [u8], wire: Wire) -> Result<Self> {
        match wire {
            Wire::Ros1 => Ok(Cursor {
                data,
                pos: 0,
                origin: 0,
                align: false,
                big_endian: false,
            }),
            Wire::Cdr => {
                let Some(head) = data.get(..4) else {
                    return Err("CDR message shorter than its 4-byte header".into());
                };
                let big_endian = match head[1] {
                    0x00 | 0x02 => true,
                    0x01 | 0x03 => false,
                    other => return Err(format!("unknown CDR encapsulation kind {other:#x}")),
                };
                Ok(Cursor {
                    data,
                    pos: 4,
                    origin: 4,
                    align: true,
                    big_endian,
                })
            }
        }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|end| *end <= self.data.len())
            .ok_or_else(|| {
                format!(
                    "message truncated: {what} needs {n} bytes at offset {}, message has {}",
                    self.pos,
                    self.data.len()
                )
            })?;
        let bytes = &self.data[self.pos..end];
        self.pos = end;
        Ok(bytes)
    }

    fn align_to(&mut self, size: usize) {
        if self.align {
            let rel = self.pos - self.origin;
            self.pos += (size - rel % size) % size;
        }
    }

    fn fixed<const N: usize>(&mut self, what: &str) -> Result<[u8; N]> {
        self.align_to(N);
        let bytes = self.take(N, what)?;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        if self.big_endian {
            out.reverse();
        }
        Ok(out)
    }

    pub fn u8(&mut self, what: &str) -> Result<u8> {
        Ok(self.fixed::<1>(what)?[0])
    }
    pub fn u16(&mut self, what: &str) -> Result<u16> {
        Ok(u16::from_le_bytes(self.fixed(what)?))
    }
    pub fn u32(&mut self, what: &str) -> Result<u32> {
        Ok(u32::from_le_bytes(self.fixed(what)?))
    }
    pub fn u64(&mut self, what: &str) -> Result<u64> {
        Ok(u64::from_le_bytes(self.fixed(what)?))
    }
    pub fn f64(&mut self, what: &str) -> Result<f64> {
        Ok(f64::from_le_bytes(self.fixed(what)?))
    }

    /// A length before a string or sequence, checked against the bytes left.
    fn len(&mut self, element: usize, what: &str) -> Result<usize> {
        let n = self.u32(what)? as usize;
        let left = self.data.len() - self.pos.min(self.data.len());
        if n.saturating_mul(element) > left {
            return Err(format!(
                "{what}: length {n} at offset {} exceeds the {left} bytes left",
                self.pos - 4
            ));
        }
        Ok(n)
    }

    pub fn string(&mut self, what: &str) -> Result<&'a str> {
        let n = self.len(1, what)?;
        let bytes = self.take(n, what)?;
        // CDR strings count and carry their terminating NUL; ROS 1 strings have none.
        let bytes = if self.align {
            bytes.strip_suffix(b"\0").unwrap_or(bytes)
        } else {
            bytes
        };
        std::str::from_utf8(bytes).map_err(|_| format!("{what}: not UTF-8"))
    }

    pub fn bytes(&mut self, what: &str) -> Result<&'a [u8]> {
        let n = self.len(1, what)?;
        self.take(n, what)
    }

    /// A ROS time: µs since the epoch (ROS 1 `time` is u32 s + u32 ns; ROS 2 i32 s + u32 ns).
    pub fn time_us(&mut self, what: &str) -> Result<u64> {
        let sec = self.u32(what)?;
        let nsec = self.u32(what)?;
        if self.align && (sec as i32) < 0 {
            return Err(format!("{what}: negative time {}", sec as i32));
        }
        Ok(sec as u64 * 1_000_000 + nsec as u64 / 1000)
    }

    /// `std_msgs/Header`: returns its stamp in µs (the frame id is skipped).
    pub fn header(&mut self) -> Result<u64> {
        if !self.align {
            self.u32("header.seq")?;
        }
        let stamp = self.time_us("header.stamp")?;
        self.string("header.frame_id")?;
        Ok(stamp)
    }
}

/// `event_camera_msgs/EventPacket`: the fields flowgrasp uses, borrowing the payload.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EventPacket<'a> {
    pub width: u32,
    pub height: u32,
    pub time_base: u64,
    pub encoding: &'a str,
    pub events: &'a [u8],
}

pub fn event_packet(data: &[u8], wire: Wire) -> Result<EventPacket<'_>> {
    let mut c = Cursor::new(data, wire)?;
    c.header()?;
    let height = c.u32("height")?;
    let width = c.u32("width")?;
    c.u64("seq")?;
    let time_base = c.u64("time_base")?;
    let encoding = c.string("encoding")?;
    c.u8("is_bigendian")?;
    let events = c.bytes("events")?;
    Ok(EventPacket {
        width,
        height,
        time_base,
        encoding,
        events,
    })
}

/// `dvs_msgs/EventArray`: appends its events (time = each event's `ts`, in µs) to `out`.
/// Returns the declared sensor size.
pub fn dvs_event_array(data: &[u8], wire: Wire, out: &mut Vec<Event>) -> Result<Resolution> {
    let mut c = Cursor::new(data, wire)?;
    c.header()?;
    let height = c.u32("height")?;
    let width = c.u32("width")?;
    // 13 bytes per event in ROS 1, at least 13 in CDR: a bound on the count before reserving.
    let n = c.len(13, "events")?;
    out.reserve(n);
    for _ in 0..n {
        let x = c.u16("event.x")?;
        let y = c.u16("event.y")?;
        let t = c.time_us("event.ts")?;
        let polarity = c.u8("event.polarity")? != 0;
        out.push(Event { t, x, y, polarity });
    }
    let size = |v: u32, what| u16::try_from(v).map_err(|_| format!("{what} {v} is too large"));
    Ok(Resolution {
        width: size(width, "width")?,
        height: size(height, "height")?,
    })
}

/// `geometry_msgs/PoseStamped` as a stamped pose (position in metres, unit quaternion).
pub fn pose_stamped(data: &[u8], wire: Wire) -> Result<StampedPose> {
    let mut c = Cursor::new(data, wire)?;
    let t = c.header()?;
    let mut v = [0.0; 7];
    for (value, what) in v.iter_mut().zip(["x", "y", "z", "qx", "qy", "qz", "qw"]) {
        *value = c.f64(what)?;
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err("pose has a non-finite value".into());
    }
    let q = Quaternion::new(v[6], v[3], v[4], v[5]);
    if q.norm() < 1e-9 {
        return Err("pose orientation is a zero quaternion".into());
    }
    let pose = Isometry3::from_parts(
        Translation3::new(v[0], v[1], v[2]),
        UnitQuaternion::from_quaternion(q),
    );
    Ok(StampedPose { t, pose })
}

/// `sensor_msgs/CameraInfo` as camera geometry (K and the plumb-bob / radial-tangential D).
pub fn camera_info(data: &[u8], wire: Wire) -> Result<(u64, CameraGeometry)> {
    let mut c = Cursor::new(data, wire)?;
    let t = c.header()?;
    let height = c.u32("height")?;
    let width = c.u32("width")?;
    let model = c.string("distortion_model")?;
    let n = c.len(8, "D")?;
    let mut d = [0.0; 5];
    for i in 0..n {
        let value = c.f64("D")?;
        if let Some(slot) = d.get_mut(i) {
            *slot = value;
        }
    }
    if !(model.is_empty() || model == "plumb_bob" || model == "rational_polynomial")
        && d.iter().any(|v| *v != 0.0)
    {
        return Err(format!(
            "distortion model '{model}' is not supported (plumb_bob only)"
        ));
    }
    let mut k = [0.0; 9];
    for value in &mut k {
        *value = c.f64("K")?;
    }
    let size = |v: u32, what| u16::try_from(v).map_err(|_| format!("{what} {v} is too large"));
    let geometry = CameraGeometry {
        resolution: Resolution {
            width: size(width, "width")?,
            height: size(height, "height")?,
        },
        intrinsics: Intrinsics {
            fx: k[0],
            fy: k[4],
            cx: k[2],
            cy: k[5],
        },
        distortion: Distortion {
            k1: d[0],
            k2: d[1],
            p1: d[2],
            p2: d[3],
            k3: d[4],
        },
        hand_eye: None,
    };
    Ok((t, geometry))
}

#[cfg(test)]
pub mod tests {
    use super::*;

    /// Writes ROS 1 or CDR (little-endian) messages for tests.
    pub struct Writer {
        pub buf: Vec<u8>,
        wire: Wire,
    }

    impl Writer {
        pub fn new(wire: Wire) -> Self {
            let buf = if wire == Wire::Cdr {
                vec![0, 1, 0, 0]
            } else {
                Vec::new()
            };
            Writer { buf, wire }
        }
        fn align(&mut self, n: usize) {
            if self.wire == Wire::Cdr {
                while !(self.buf.len() - 4).is_multiple_of(n) {
                    self.buf.push(0);
                }
            }
        }
        pub fn u8(&mut self, v: u8) -> &mut Self {
            self.buf.push(v);
            self
        }
        pub fn u16(&mut self, v: u16) -> &mut Self {
            self.align(2);
            self.buf.extend(v.to_le_bytes());
            self
        }
        pub fn u32(&mut self, v: u32) -> &mut Self {
            self.align(4);
            self.buf.extend(v.to_le_bytes());
            self
        }
        pub fn u64(&mut self, v: u64) -> &mut Self {
            self.align(8);
            self.buf.extend(v.to_le_bytes());
            self
        }
        pub fn f64(&mut self, v: f64) -> &mut Self {
            self.align(8);
            self.buf.extend(v.to_le_bytes());
            self
        }
        pub fn string(&mut self, s: &str) -> &mut Self {
            let nul = (self.wire == Wire::Cdr) as usize;
            self.u32((s.len() + nul) as u32);
            self.buf.extend(s.as_bytes());
            if nul == 1 {
                self.buf.push(0);
            }
            self
        }
        pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
            self.u32(b.len() as u32);
            self.buf.extend(b);
            self
        }
        pub fn header(&mut self, sec: u32, nsec: u32) -> &mut Self {
            if self.wire == Wire::Ros1 {
                self.u32(0);
            }
            self.u32(sec).u32(nsec).string("cam")
        }
    }

    pub fn packet(wire: Wire, encoding: &str, time_base: u64, events: &[u8]) -> Vec<u8> {
        let mut w = Writer::new(wire);
        w.header(1, 2)
            .u32(480)
            .u32(640)
            .u64(7)
            .u64(time_base)
            .string(encoding)
            .u8(0)
            .bytes(events);
        w.buf
    }

    #[test]
    fn event_packet_in_both_wires() {
        for wire in [Wire::Ros1, Wire::Cdr] {
            let data = packet(wire, "evt3", 5, &[1, 2, 3]);
            let p = event_packet(&data, wire).unwrap();
            assert_eq!(
                p,
                EventPacket {
                    width: 640,
                    height: 480,
                    time_base: 5,
                    encoding: "evt3",
                    events: &[1, 2, 3]
                }
            );
            let err = event_packet(&data[..data.len() - 1], wire).unwrap_err();
            assert!(err.starts_with("events: length 3"), "{err}");
        }
    }

    #[test]
    fn dvs_event_array_in_both_wires() {
        for wire in [Wire::Ros1, Wire::Cdr] {
            let mut w = Writer::new(wire);
            w.header(0, 0).u32(180).u32(240).u32(2);
            w.u16(3).u16(4).u32(1).u32(2500).u8(1);
            w.u16(5).u16(6).u32(2).u32(999).u8(0);
            let mut out = Vec::new();
            let r = dvs_event_array(&w.buf, wire, &mut out).unwrap();
            assert_eq!(r, Resolution::DAVIS240);
            assert_eq!(
                out,
                vec![
                    Event::new(1_000_002, 3, 4, true),
                    Event::new(2_000_000, 5, 6, false)
                ]
            );
        }
    }

    #[test]
    fn huge_sequence_length_is_refused_without_allocating() {
        let mut w = Writer::new(Wire::Ros1);
        w.header(0, 0).u32(180).u32(240).u32(u32::MAX);
        let err = dvs_event_array(&w.buf, Wire::Ros1, &mut Vec::new()).unwrap_err();
        assert!(err.starts_with("events: length 4294967295"), "{err}");
    }

    #[test]
    fn pose_and_camera_info() {
        for wire in [Wire::Ros1, Wire::Cdr] {
            let mut w = Writer::new(wire);
            w.header(3, 4000)
                .f64(1.0)
                .f64(2.0)
                .f64(3.0)
                .f64(0.0)
                .f64(0.0)
                .f64(0.0)
                .f64(2.0);
            let p = pose_stamped(&w.buf, wire).unwrap();
            assert_eq!(p.t, 3_000_004);
            assert_eq!(p.pose.translation.vector.z, 3.0);
            assert!((p.pose.rotation.w - 1.0).abs() < 1e-12);

            let mut w = Writer::new(wire);
            w.header(1, 0).u32(260).u32(346).string("plumb_bob").u32(5);
            for d in [0.1, 0.2, 0.3, 0.4, 0.5] {
                w.f64(d);
            }
            for k in [200.0, 0.0, 170.0, 0.0, 201.0, 130.0, 0.0, 0.0, 1.0] {
                w.f64(k);
            }
            let (t, g) = camera_info(&w.buf, wire).unwrap();
            assert_eq!(t, 1_000_000);
            assert_eq!(g.resolution, Resolution::DAVIS346);
            assert_eq!(
                g.intrinsics,
                Intrinsics {
                    fx: 200.0,
                    fy: 201.0,
                    cx: 170.0,
                    cy: 130.0
                }
            );
            assert_eq!(g.distortion.k3, 0.5);
        }
    }
}
