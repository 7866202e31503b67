//! A minimal, bounds-checked reader of FlatBuffers tables, enough for the AEDAT4 schemas.
//!
//! FlatBuffers binary layout (flatbuffers.dev, "FlatBuffers internals"): a buffer starts with
//! a `u32` offset to the root table, optionally followed by a 4-byte file identifier. A table
//! starts with an `i32` signed offset back to its vtable; the vtable holds `u16` vtable size,
//! `u16` table size, then one `u16` offset per field (0 = absent). Offsets to strings and
//! vectors are `u32`, relative to where they are stored; both start with a `u32` length.
//! All values are little endian. Every offset read here is checked against the buffer, so
//! a corrupt buffer gives an error, never a panic or an out-of-range read.

/// A table inside a buffer.
#[derive(Clone, Copy)]
pub struct Table<'a> {
    buf: &'a [u8],
    /// Start of the table.
    pos: usize,
    /// Start of its vtable and the vtable's length in bytes.
    vtable: usize,
    vtable_len: usize,
}

fn u16_at(buf: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(
        buf.get(at..at.checked_add(2)?)?.try_into().ok()?,
    ))
}

pub fn u32_at(buf: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(
        buf.get(at..at.checked_add(4)?)?.try_into().ok()?,
    ))
}

fn i64_at(buf: &[u8], at: usize) -> Option<i64> {
    Some(i64::from_le_bytes(
        buf.get(at..at.checked_add(8)?)?.try_into().ok()?,
    ))
}

/// The 4-byte file identifier of a buffer (bytes 4..8), if it has room for one.
pub fn identifier(buf: &[u8]) -> Option<&[u8]> {
    buf.get(4..8)
}

/// The root table of `buf` (a buffer without size prefix).
pub fn root(buf: &[u8]) -> Result<Table<'_>, String> {
    let offset = u32_at(buf, 0).ok_or("buffer shorter than its root offset")?;
    Table::at(buf, offset as usize)
}

impl<'a> Table<'a> {
    fn at(buf: &'a [u8], pos: usize) -> Result<Self, String> {
        let soffset = u32_at(buf, pos).ok_or_else(|| {
            format!(
                "table offset {pos} is outside the {}-byte buffer",
                buf.len()
            )
        })? as i32;
        let vtable = (pos as i64) - soffset as i64;
        if vtable < 0 || vtable as usize + 4 > buf.len() {
            return Err(format!(
                "vtable offset {vtable} of the table at {pos} is outside the {}-byte buffer",
                buf.len()
            ));
        }
        let vtable = vtable as usize;
        let vtable_len = u16_at(buf, vtable).unwrap_or(0) as usize;
        let table_len = u16_at(buf, vtable + 2).unwrap_or(0) as usize;
        if vtable_len < 4 || vtable_len % 2 != 0 || vtable + vtable_len > buf.len() {
            return Err(format!("vtable at {vtable} has a bad length {vtable_len}"));
        }
        if table_len < 4 || pos + table_len > buf.len() {
            return Err(format!(
                "table at {pos} of {table_len} bytes runs past the {}-byte buffer",
                buf.len()
            ));
        }
        Ok(Table {
            buf,
            pos,
            vtable,
            vtable_len,
        })
    }

    /// Where field `slot` (0-based, in schema order) is stored, `None` if absent.
    fn field(&self, slot: usize, size: usize) -> Result<Option<usize>, String> {
        let entry = 4 + 2 * slot;
        if entry + 2 > self.vtable_len {
            return Ok(None);
        }
        let offset = u16_at(self.buf, self.vtable + entry).unwrap_or(0) as usize;
        if offset == 0 {
            return Ok(None);
        }
        let at = self.pos + offset;
        if at + size > self.buf.len() {
            return Err(format!(
                "field {slot} of the table at {} is outside the buffer",
                self.pos
            ));
        }
        Ok(Some(at))
    }

    pub fn i32(&self, slot: usize, default: i32) -> Result<i32, String> {
        Ok(match self.field(slot, 4)? {
            Some(at) => u32_at(self.buf, at).unwrap_or(0) as i32,
            None => default,
        })
    }

    pub fn i64(&self, slot: usize, default: i64) -> Result<i64, String> {
        Ok(match self.field(slot, 8)? {
            Some(at) => i64_at(self.buf, at).unwrap_or(0),
            None => default,
        })
    }

    /// Follows the `u32` offset stored in field `slot`; returns the position it points to.
    fn indirect(&self, slot: usize) -> Result<Option<usize>, String> {
        let Some(at) = self.field(slot, 4)? else {
            return Ok(None);
        };
        let target = at + u32_at(self.buf, at).unwrap_or(0) as usize;
        if target + 4 > self.buf.len() {
            return Err(format!(
                "offset in field {slot} of the table at {} points outside the buffer",
                self.pos
            ));
        }
        Ok(Some(target))
    }

    /// A vector of `elem_size`-byte structs: its bytes and element count.
    pub fn vector(
        &self,
        slot: usize,
        elem_size: usize,
    ) -> Result<Option<(&'a [u8], usize)>, String> {
        let Some(at) = self.indirect(slot)? else {
            return Ok(None);
        };
        let count = u32_at(self.buf, at).unwrap_or(0) as usize;
        let start = at + 4;
        let bytes = count
            .checked_mul(elem_size)
            .and_then(|len| self.buf.get(start..start.checked_add(len)?))
            .ok_or_else(|| {
                format!(
                    "vector of {count} elements at {at} runs past the end of the {}-byte buffer",
                    self.buf.len()
                )
            })?;
        Ok(Some((bytes, count)))
    }

    /// A string field (UTF-8 checked).
    pub fn string(&self, slot: usize) -> Result<Option<&'a str>, String> {
        let Some((bytes, _)) = self.vector(slot, 1)? else {
            return Ok(None);
        };
        std::str::from_utf8(bytes)
            .map(Some)
            .map_err(|e| format!("string in field {slot} is not UTF-8: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An EventPacket as dv-processing 2.0.4 writes it (the payload of a packet in
    /// `t_none.aedat4` made by `MonoCameraWriter`), without its size prefix.
    const PACKET: [u8; 44] = [
        0x10, 0, 0, 0, b'E', b'V', b'T', b'S', 0, 0, 6, 0, 8, 0, 4, 0, 6, 0, 0, 0, 4, 0, 0, 0, 1,
        0, 0, 0, 0x07, 0x40, 0x1e, 0x18, 0x24, 0x0a, 0x06, 0, 0x1f, 0, 0x17, 0, 1, 0, 0, 0,
    ];

    #[test]
    fn reads_a_dv_event_packet() {
        let table = root(&PACKET).unwrap();
        let (bytes, count) = table.vector(0, 16).unwrap().unwrap();
        assert_eq!(count, 1);
        assert_eq!(
            i64::from_le_bytes(bytes[..8].try_into().unwrap()),
            1_700_000_000_000_007
        );
        assert_eq!(identifier(&PACKET), Some(&b"EVTS"[..]));
    }

    #[test]
    fn out_of_range_offsets_are_errors() {
        let mut bad = PACKET;
        bad[0] = 0xf0; // root offset past the end
        assert!(root(&bad).is_err());
        let mut bad = PACKET;
        bad[16] = 0x7f; // vtable offset before the buffer start
        assert!(root(&bad).is_err());
        let mut bad = PACKET;
        bad[24] = 0xff; // vector length far too large
        assert!(root(&bad).unwrap().vector(0, 16).is_err());
        for len in 0..PACKET.len() {
            // Any truncation is an error or a shorter valid view, never a panic.
            let _ = root(&PACKET[..len]).and_then(|t| t.vector(0, 16));
        }
    }
}
