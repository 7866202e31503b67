//! The ASCII header of Prophesee RAW files (EVT 2.0 / EVT 3.0): lines that start with `%`,
//! optionally closed by `% end`, before the binary event words.
//!
//! Geometry is read from, in this order: `% format EVT3;height=H;width=W` (OpenEB 3.x and
//! later), `% geometry WxH` (OpenEB 2.x), `% Width W` / `% Height H` (old DAT-style files), and
//! last from the sensor or plugin name of files that declare none (OpenEB derives it the same
//! way for old recordings). See the OpenEB documentation, "RAW file format".

use flowgrasp_engine::{OpError, Resolution};
use std::io::Read;

/// Largest header accepted: a header is a few hundred bytes; this only bounds memory.
const MAX_HEADER: usize = 1 << 20;

/// Which word format the header declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    Evt2,
    Evt3,
}

/// What a RAW header says.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RawHeader {
    pub encoding: Option<Encoding>,
    /// A format the header names that is neither EVT 2.0 nor EVT 3.0 (e.g. `EVT4`, `EVT21`),
    /// with the 1-based number of its header line: such words must not be decoded as either.
    pub unknown: Option<(usize, String)>,
    pub resolution: Option<Resolution>,
    /// Byte length of the header: where the event words start.
    pub len: usize,
}

/// Whether the first bytes of a file look like a RAW header of the given encoding.
pub fn sniff(head: &[u8], encoding: Encoding) -> bool {
    head.starts_with(b"%") && parse_bytes(head).is_some_and(|h| h.encoding == Some(encoding))
}

/// Reads the header from the start of `input`; returns it and the bytes read past it.
pub fn read(input: &mut impl Read, name: &str) -> Result<(RawHeader, Vec<u8>), OpError> {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 4096];
    loop {
        let n = read_some(input, &mut chunk)
            .map_err(|e| OpError::new(format!("{name}: read error in header: {e}")))?;
        buf.extend_from_slice(&chunk[..n]);
        let complete = n == 0 || header_complete(&buf);
        if complete {
            let header = parse_bytes(&buf).unwrap_or_default();
            let rest = buf.split_off(header.len);
            return Ok((header, rest));
        }
        if buf.len() > MAX_HEADER {
            return Err(OpError::new(format!(
                "{name}: header longer than {MAX_HEADER} bytes: not a RAW file"
            )));
        }
    }
}

fn read_some(input: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match input.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            other => return other,
        }
    }
}

/// True once `buf` holds the whole header (the next byte after a complete line is not `%`,
/// or `% end` was seen).
fn header_complete(buf: &[u8]) -> bool {
    let mut at = 0;
    while at < buf.len() {
        if buf[at] != b'%' {
            return true;
        }
        let Some(nl) = buf[at..].iter().position(|b| *b == b'\n') else {
            return false;
        };
        if is_end(&buf[at..at + nl]) {
            return true;
        }
        at += nl + 1;
    }
    false
}

fn is_end(line: &[u8]) -> bool {
    line.strip_prefix(b"%").map(|l| l.trim_ascii()) == Some(b"end")
}

/// Parses the header lines at the start of `buf` (a partial last line is not part of it).
fn parse_bytes(buf: &[u8]) -> Option<RawHeader> {
    let mut header = RawHeader::default();
    let (mut width, mut height) = (None, None);
    let mut sensor_hint = None;
    let mut at = 0;
    let mut number = 0;
    while at < buf.len() && buf[at] == b'%' {
        let nl = buf[at..].iter().position(|b| *b == b'\n')?;
        let line = &buf[at..at + nl];
        at += nl + 1;
        number += 1;
        if is_end(line) {
            break;
        }
        let line = std::str::from_utf8(&line[1..]).ok()?.trim();
        let (key, value) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        let value = value.trim();
        let mut declare = |name: &str| match encoding_of(name) {
            Some(e) => header.encoding = Some(e),
            None if !name.trim().is_empty() => {
                header
                    .unknown
                    .get_or_insert((number, name.trim().to_owned()));
            }
            None => {}
        };
        match key.to_ascii_lowercase().as_str() {
            "evt" => declare(value),
            "format" => {
                let mut parts = value.split(';');
                declare(parts.next().unwrap_or_default());
                for part in parts {
                    match part.split_once('=') {
                        Some(("width", w)) => width = w.trim().parse().ok(),
                        Some(("height", h)) => height = h.trim().parse().ok(),
                        _ => {}
                    }
                }
            }
            "geometry" => {
                if let Some((w, h)) = value.split_once('x') {
                    width = width.or(w.trim().parse().ok());
                    height = height.or(h.trim().parse().ok());
                }
            }
            "width" => width = width.or(value.parse().ok()),
            "height" => height = height.or(value.parse().ok()),
            "sensor_generation" | "plugin_name" | "integrator_name" | "sensor_name" => {
                sensor_hint = sensor_hint.or(geometry_of_sensor(value))
            }
            _ => {}
        }
    }
    header.len = at;
    header.resolution = match (width, height) {
        (Some(width), Some(height)) if width > 0 && height > 0 => {
            Some(Resolution { width, height })
        }
        _ => sensor_hint,
    };
    Some(header)
}

fn encoding_of(value: &str) -> Option<Encoding> {
    match value.trim().to_ascii_lowercase().as_str() {
        "2.0" | "evt2" | "evt 2.0" => Some(Encoding::Evt2),
        "3.0" | "evt3" | "evt 3.0" => Some(Encoding::Evt3),
        _ => None,
    }
}

/// The geometry of Prophesee sensors by generation or plugin name, for headers without one:
/// Gen3/Gen3.1 VGA is 640x480, Gen4/Gen4.1 and IMX636 HD are 1280x720, IMX8 is 320x320.
fn geometry_of_sensor(value: &str) -> Option<Resolution> {
    let v = value.to_ascii_lowercase();
    let r = |width, height| Some(Resolution { width, height });
    if v.contains("imx636") || v.contains("gen4") || v.contains("gen41") || v.starts_with('4') {
        r(1280, 720)
    } else if v.contains("imx8") || v.contains("genx320") {
        r(320, 320)
    } else if v.contains("gen3") || v.contains("gen31") || v.starts_with('3') {
        r(640, 480)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &[u8]) -> (RawHeader, Vec<u8>) {
        read(&mut &text[..], "t.raw").unwrap()
    }

    #[test]
    fn openeb_header_with_format_line_and_end() {
        let (h, rest) = parse(b"% camera_integrator_name Prophesee\n% evt 3.0\n% format EVT3;height=720;width=1280\n% end\n\x00\x80");
        assert_eq!(h.encoding, Some(Encoding::Evt3));
        assert_eq!(
            h.resolution,
            Some(Resolution {
                width: 1280,
                height: 720
            })
        );
        assert_eq!(rest, b"\x00\x80");
    }

    #[test]
    fn geometry_line_without_end_marker() {
        let (h, rest) = parse(b"% evt 2.0\n% geometry 640x480\n\x01\x02\x03\x04");
        assert_eq!(h.encoding, Some(Encoding::Evt2));
        assert_eq!(
            h.resolution,
            Some(Resolution {
                width: 640,
                height: 480
            })
        );
        assert_eq!(rest.len(), 4);
    }

    #[test]
    fn no_geometry_falls_back_to_the_sensor_or_none() {
        let (h, _) = parse(b"% evt 2.0\n% plugin_name hal_plugin_gen31_fx3\n% end\n");
        assert_eq!(
            h.resolution,
            Some(Resolution {
                width: 640,
                height: 480
            })
        );
        let (h, _) = parse(b"% evt 2.0\n% end\n");
        assert_eq!(h.resolution, None);
    }

    #[test]
    fn unknown_formats_are_kept_by_name_and_line() {
        let (h, _) = parse(b"% date 2024-01-01\n% format EVT4;height=720;width=1280\n% end\n");
        assert_eq!(h.encoding, None);
        assert_eq!(h.unknown, Some((2, "EVT4".to_owned())));
        let (h, _) = parse(b"% evt 2.1\n% end\n");
        assert_eq!((h.encoding, h.unknown), (None, Some((1, "2.1".to_owned()))));
        let (h, _) = parse(b"% evt 3.0\n% format EVT3;height=480;width=640\n% end\n");
        assert_eq!((h.encoding, h.unknown), (Some(Encoding::Evt3), None));
    }

    #[test]
    fn a_percent_byte_after_end_is_data() {
        let (h, rest) = parse(b"% evt 3.0\n% end\n%\x80");
        assert_eq!(h.len, 16);
        assert_eq!(rest, b"%\x80");
    }
}

/// Opens a RAW stream whose header must not name another encoding than `expected`, and
/// reads its words with `decoder` (shared by the EVT 2.0 and EVT 3.0 readers). A header
/// that names no encoding is read as `expected`.
pub fn open_raw<R, D>(
    mut file: R,
    name: &str,
    options: &crate::format::Options,
    expected: Encoding,
    decoder: impl FnOnce(Option<Resolution>) -> D,
) -> Result<Box<dyn flowgrasp_engine::replay::EventReader>, OpError>
where
    R: std::io::Read + 'static,
    D: crate::word_stream::WordDecoder + 'static,
{
    let (header, rest) = read(&mut file, name)?;
    if let Some((line, format)) = &header.unknown {
        return Err(OpError::new(format!(
            "{name}: header line {line}: unknown event format '{format}' (flowgrasp reads EVT 2.0 and EVT 3.0)"
        )));
    }
    match header.encoding {
        Some(found) if found != expected => {
            let (what, format) = match found {
                Encoding::Evt2 => ("EVT 2.0", "evt2"),
                Encoding::Evt3 => ("EVT 3.0", "evt3"),
            };
            return Err(OpError::new(format!(
                "{name}: this is an {what} file: use format {format}"
            )));
        }
        None if header.len == 0 => {
            return Err(OpError::new(format!(
                "{name}: bad magic: no `%` header lines, not a Prophesee RAW file"
            )));
        }
        _ => {}
    }
    let on_error = crate::word_stream::OnError::from_options(options)?;
    Ok(Box::new(crate::word_stream::WordStreamReader::new(
        file,
        name,
        decoder(header.resolution),
        header.resolution,
        rest,
        header.len as u64,
        on_error,
    )))
}
