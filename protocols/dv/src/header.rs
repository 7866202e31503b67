//! The AEDAT 4.0 file header: the version line, the IOHeader flatbuffer and the stream list
//! in its XML `infoNode`.
//!
//! Layout (iniVation, "AEDAT 4.0" file format docs, and the `IOHeader` schema with file
//! identifier `IOHE`): the 14 bytes `#!AER-DAT4.0\r\n`, an `i32` (LE) byte length of the
//! IOHeader, then the IOHeader flatbuffer (not size-prefixed): `compression: CompressionType
//! = NONE` (0 NONE, 1 LZ4, 2 LZ4_HIGH, 3 ZSTD, 4 ZSTD_HIGH), `dataTablePosition: int64 = -1`
//! (absolute byte offset of the FileDataTable, -1 when absent), `infoNode: string` (XML).
//! The XML names each stream as a `<node name="ID">` under `<node name="outInfo">`, with
//! `typeIdentifier` (`EVTS`, `FRME`, `IMUS`, `TRIG`, ...) and, for events and frames, an
//! `info` node with `sizeX` and `sizeY`.

use crate::flatbuf;
use std::io::Read;

pub const MAGIC: &[u8; 14] = b"#!AER-DAT4.0\r\n";

/// Largest IOHeader accepted: the XML of a many-stream recording is a few tens of KiB.
const MAX_HEADER: usize = 16 << 20;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compression {
    None,
    Lz4,
    Zstd,
}

impl Compression {
    /// The IOHeader enum value; the `_HIGH` levels decode the same way.
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            0 => Some(Compression::None),
            1 | 2 => Some(Compression::Lz4),
            3 | 4 => Some(Compression::Zstd),
            _ => None,
        }
    }

    pub fn code(self) -> i32 {
        match self {
            Compression::None => 0,
            Compression::Lz4 => 1,
            Compression::Zstd => 3,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Compression::None => "NONE",
            Compression::Lz4 => "LZ4",
            Compression::Zstd => "ZSTD",
        }
    }
}

/// One stream of the recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Stream {
    pub id: i32,
    /// `EVTS`, `FRME`, `IMUS`, `TRIG`, or another type identifier.
    pub type_id: String,
    /// `originalOutputName`, e.g. `events`.
    pub name: String,
    pub size: Option<(u16, u16)>,
}

impl Stream {
    pub fn is_events(&self) -> bool {
        self.type_id == "EVTS"
    }
}

#[derive(Clone, Debug)]
pub struct Header {
    pub compression: Compression,
    /// Absolute offset of the FileDataTable, or `None`: then packets run to the end.
    pub data_table: Option<u64>,
    pub streams: Vec<Stream>,
    /// Bytes taken by the header; the first packet starts here.
    pub len: u64,
}

/// Reads the header from the start of `input`. Errors say what is wrong, the caller adds
/// the file name.
pub fn read(input: &mut impl Read, file_len: u64) -> Result<Header, String> {
    let mut magic = [0u8; 14];
    read_exact(input, &mut magic, "the version line")?;
    if &magic != MAGIC {
        return Err(format!(
            "byte offset 0: bad magic {:?}, expected \"#!AER-DAT4.0\\r\\n\" (not an AEDAT 4.0 file)",
            String::from_utf8_lossy(&magic)
        ));
    }
    let header = read_sized(input, 14, file_len - 14)?;
    Ok(Header {
        len: 14 + header.len,
        ..header
    })
}

/// Reads an `i32` (LE) length and the IOHeader flatbuffer of that length, which start at
/// byte `at` of the input and have at most `available` bytes: what follows the version line
/// of a file, and all a DV network stream sends before its packets. `len` of the result is
/// the bytes read.
pub fn read_sized(input: &mut impl Read, at: u64, available: u64) -> Result<Header, String> {
    let mut len = [0u8; 4];
    read_exact(input, &mut len, "the IOHeader length")?;
    let len = i32::from_le_bytes(len);
    if len < 8 || len as usize > MAX_HEADER || 4 + len as u64 > available {
        return Err(format!(
            "byte offset {at}: IOHeader length {len} is impossible ({available} bytes available, limit {MAX_HEADER})"
        ));
    }
    let mut buf = vec![0u8; len as usize];
    read_exact(input, &mut buf, "the IOHeader")?;
    let header =
        parse_ioheader(&buf).map_err(|e| format!("byte offset {}: IOHeader: {e}", at + 4))?;
    Ok(Header {
        len: 4 + len as u64,
        ..header
    })
}

fn read_exact(input: &mut impl Read, buf: &mut [u8], what: &str) -> Result<(), String> {
    input.read_exact(buf).map_err(|e| match e.kind() {
        std::io::ErrorKind::UnexpectedEof => format!("input ends inside {what} (truncated)"),
        _ => format!("read error in {what}: {e}"),
    })
}

/// Parses the IOHeader flatbuffer (fields: 0 compression, 1 dataTablePosition, 2 infoNode).
pub fn parse_ioheader(buf: &[u8]) -> Result<Header, String> {
    if flatbuf::identifier(buf) != Some(b"IOHE") {
        return Err("missing the IOHE file identifier".into());
    }
    let table = flatbuf::root(buf)?;
    let code = table.i32(0, 0)?;
    let compression =
        Compression::from_code(code).ok_or_else(|| format!("unknown compression type {code}"))?;
    let position = table.i64(1, -1)?;
    let xml = table.string(2)?.ok_or("no infoNode (stream list)")?;
    let streams = parse_streams(xml)?;
    Ok(Header {
        compression,
        data_table: u64::try_from(position).ok(),
        streams,
        len: 0,
    })
}

/// The streams described by the `infoNode` XML.
pub fn parse_streams(xml: &str) -> Result<Vec<Stream>, String> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| format!("infoNode XML: {e}"))?;
    fn named<'a, 'i>(node: roxmltree::Node<'a, 'i>, name: &str) -> Option<roxmltree::Node<'a, 'i>> {
        node.children()
            .find(|n| n.has_tag_name("node") && n.attribute("name") == Some(name))
    }
    let attr = |node: roxmltree::Node, key: &str| -> Option<String> {
        node.children()
            .find(|n| n.has_tag_name("attr") && n.attribute("key") == Some(key))
            .map(|n| n.text().unwrap_or("").trim().to_owned())
    };
    let root = doc.root_element();
    let out_info = named(root, "outInfo").ok_or("infoNode XML has no outInfo node")?;
    let mut streams = Vec::new();
    for node in out_info.children().filter(|n| n.has_tag_name("node")) {
        let name = node.attribute("name").unwrap_or("");
        let id: i32 = name
            .parse()
            .map_err(|_| format!("infoNode XML: stream id '{name}' is not a number"))?;
        let type_id = attr(node, "typeIdentifier")
            .ok_or_else(|| format!("stream {id} has no typeIdentifier"))?;
        let size = named(node, "info").and_then(|info| {
            let x = attr(info, "sizeX")?.parse().ok()?;
            let y = attr(info, "sizeY")?.parse().ok()?;
            Some((x, y))
        });
        if streams.iter().any(|s: &Stream| s.id == id) {
            return Err(format!("infoNode XML: stream id {id} appears twice"));
        }
        streams.push(Stream {
            id,
            type_id,
            name: attr(node, "originalOutputName").unwrap_or_default(),
            size,
        });
    }
    Ok(streams)
}

/// Writes a header. The IOHeader has the same layout as dv-processing's, with
/// `dataTablePosition` always present so it can be patched in place at [`TABLE_POSITION_AT`].
pub fn write(compression: Compression, data_table: i64, streams: &[Stream]) -> Vec<u8> {
    write_padded(compression, data_table, streams, 0)
}

/// Length of the stream-list XML of [`write`].
pub fn xml_len(compression: Compression, streams: &[Stream]) -> usize {
    streams_xml(compression, streams, 0).len()
}

/// [`write`], with the XML padded by a comment to at least `xml_len` bytes, so that headers
/// of different stream sizes have the same length and can replace each other in place.
pub fn write_padded(
    compression: Compression,
    data_table: i64,
    streams: &[Stream],
    xml_len: usize,
) -> Vec<u8> {
    let pad = xml_len.saturating_sub(streams_xml(compression, streams, 0).len());
    let xml = streams_xml(compression, streams, pad);
    let mut fb = Vec::with_capacity(64 + xml.len());
    fb.extend_from_slice(&24u32.to_le_bytes()); // root table at 24
    fb.extend_from_slice(b"IOHE");
    fb.extend_from_slice(&[0; 6]);
    // vtable at 14: 10 bytes, table of 20 bytes, fields at +4, +12, +8.
    for v in [10u16, 20, 4, 12, 8] {
        fb.extend_from_slice(&v.to_le_bytes());
    }
    fb.extend_from_slice(&10i32.to_le_bytes()); // table at 24 -> vtable at 14
    fb.extend_from_slice(&compression.code().to_le_bytes());
    fb.extend_from_slice(&12u32.to_le_bytes()); // infoNode string at 32 + 12 = 44
    fb.extend_from_slice(&data_table.to_le_bytes());
    fb.extend_from_slice(&(xml.len() as u32).to_le_bytes());
    fb.extend_from_slice(xml.as_bytes());
    fb.push(0);
    while fb.len() % 4 != 0 {
        fb.push(0);
    }
    let mut out = Vec::with_capacity(18 + fb.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(fb.len() as i32).to_le_bytes());
    out.extend_from_slice(&fb);
    out
}

/// File offset of the `dataTablePosition` value written by [`write`].
pub const TABLE_POSITION_AT: u64 = 18 + 36;

fn streams_xml(compression: Compression, streams: &[Stream], pad: usize) -> String {
    let mut xml =
        String::from("<dv version=\"2.0\">\n    <node name=\"outInfo\" path=\"/outInfo/\">\n");
    for s in streams {
        let id = s.id;
        xml += &format!("        <node name=\"{id}\" path=\"/outInfo/{id}/\">\n");
        xml += &format!(
            "            <attr key=\"compression\" type=\"string\">{}</attr>\n",
            compression.name()
        );
        xml += "            <attr key=\"originalModuleName\" type=\"string\">flowgrasp</attr>\n";
        xml += &format!(
            "            <attr key=\"originalOutputName\" type=\"string\">{}</attr>\n",
            s.name
        );
        xml += "            <attr key=\"typeDescription\" type=\"string\">Array of events (polarity ON/OFF).</attr>\n";
        xml += &format!(
            "            <attr key=\"typeIdentifier\" type=\"string\">{}</attr>\n",
            s.type_id
        );
        xml += &format!("            <node name=\"info\" path=\"/outInfo/{id}/info/\">\n");
        if let Some((w, h)) = s.size {
            xml += &format!("                <attr key=\"sizeX\" type=\"int\">{w}</attr>\n");
            xml += &format!("                <attr key=\"sizeY\" type=\"int\">{h}</attr>\n");
        }
        xml += "                <attr key=\"source\" type=\"string\">flowgrasp</attr>\n";
        xml += "            </node>\n        </node>\n";
    }
    xml += "    </node>\n";
    xml += &format!("    <!--{}-->\n</dv>\n", " ".repeat(pad));
    xml
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_header_reads_back() {
        let streams = vec![Stream {
            id: 0,
            type_id: "EVTS".into(),
            name: "events".into(),
            size: Some((346, 260)),
        }];
        let bytes = write(Compression::Lz4, 1234, &streams);
        let header = read(&mut &bytes[..], bytes.len() as u64).unwrap();
        assert_eq!(header.compression, Compression::Lz4);
        assert_eq!(header.data_table, Some(1234));
        assert_eq!(header.streams, streams);
        assert_eq!(header.len, bytes.len() as u64);
        let at = TABLE_POSITION_AT as usize;
        assert_eq!(
            i64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()),
            1234
        );
    }

    #[test]
    fn bad_magic_and_truncation_are_named() {
        let err = read(&mut &b"#!AER-DAT2.0\r\nxxxx"[..], 18).unwrap_err();
        assert!(err.contains("bad magic"), "{err}");
        let streams = vec![Stream {
            id: 0,
            type_id: "EVTS".into(),
            name: "events".into(),
            size: None,
        }];
        let bytes = write(Compression::None, -1, &streams);
        for cut in 0..bytes.len() {
            assert!(read(&mut &bytes[..cut], cut as u64).is_err());
        }
    }
}
