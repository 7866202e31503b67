//! LZ4 frames decoded straight into one reusable buffer, block by block.
//!
//! AEDAT4 compresses each packet as one LZ4 frame (dv-processing: linked 64 KiB blocks, no
//! checksums). Frame layout (LZ4 Frame Format Description, lz4/doc/lz4_Frame_format.md):
//! magic `0x184D2204` (LE), FLG (version `01` in bits 7-6, B.Indep bit 5, B.Checksum bit 4,
//! C.Size bit 3, C.Checksum bit 2, DictID bit 0), BD (block maximum size in bits 6-4: 4 =
//! 64 KiB ... 7 = 4 MiB), an 8-byte content size if C.Size, a 4-byte dictionary id if
//! DictID, one header-checksum byte; then blocks: a `u32` LE size (high bit set = stored
//! uncompressed, 0 = end mark), the data, a 4-byte checksum if B.Checksum; after the end
//! mark a 4-byte content checksum if C.Checksum. Linked blocks may copy from the 64 KiB
//! before them, which here are the previous bytes of the same buffer. Checksums are
//! skipped, not verified (dv-processing writes none).

use crate::lz4block;

const MAGIC: u32 = 0x184d_2204;
const WINDOW: usize = 64 << 10;

fn u32_at(data: &[u8], at: usize) -> Result<u32, String> {
    data.get(at..at + 4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .ok_or_else(|| format!("LZ4 frame ends at byte {at} (truncated)"))
}

/// Decompresses the LZ4 frame(s) of `data` into `out[..n]`, returning `n`. `out` only grows
/// (its bytes past `n` are scratch), so a reused buffer is not zeroed again per packet.
/// Fails past `limit` decompressed bytes.
pub fn decompress(data: &[u8], out: &mut Vec<u8>, limit: usize) -> Result<usize, String> {
    let mut at = 0;
    let mut len = 0;
    while at < data.len() {
        if u32_at(data, at)? != MAGIC {
            return Err(format!("bad LZ4 frame magic at byte {at}"));
        }
        let flg = *data.get(at + 4).ok_or("LZ4 frame header truncated")?;
        let bd = *data.get(at + 5).ok_or("LZ4 frame header truncated")?;
        if flg >> 6 != 1 {
            return Err(format!("LZ4 frame version {} is not 1", flg >> 6));
        }
        let block_max = match (bd >> 4) & 7 {
            4 => 64 << 10,
            5 => 256 << 10,
            6 => 1 << 20,
            7 => 4 << 20,
            other => return Err(format!("LZ4 block size code {other} is invalid")),
        };
        let block_checksum = flg & 0x10 != 0;
        let content_checksum = flg & 0x04 != 0;
        let independent = flg & 0x20 != 0;
        at += 6 + if flg & 0x08 != 0 { 8 } else { 0 } + if flg & 0x01 != 0 { 4 } else { 0 } + 1;
        loop {
            let word = u32_at(data, at)?;
            at += 4;
            if word == 0 {
                break;
            }
            let size = (word & 0x7fff_ffff) as usize;
            let block = data
                .get(at..at + size)
                .ok_or_else(|| format!("LZ4 block of {size} bytes at byte {at} is truncated"))?;
            if size > block_max {
                return Err(format!(
                    "LZ4 block of {size} bytes exceeds the frame's {block_max}-byte blocks"
                ));
            }
            if len > limit {
                return Err(format!("LZ4 data decompresses to more than {limit} bytes"));
            }
            if out.len() < len + block_max {
                out.resize(len + block_max, 0);
            }
            if word & 0x8000_0000 != 0 {
                out[len..len + size].copy_from_slice(block);
                len += size;
            } else {
                // Linked blocks may copy from the window before them, independent ones not.
                let dict = if independent { 0 } else { WINDOW };
                len += lz4block::decompress(block, &mut out[..len + block_max], len, dict)
                    .map_err(|e| format!("corrupt LZ4 block at byte {at}: {e}"))?;
            }
            at += size + if block_checksum { 4 } else { 0 };
        }
        at += if content_checksum { 4 } else { 0 };
    }
    if len > limit {
        return Err(format!("LZ4 data decompresses to more than {limit} bytes"));
    }
    Ok(len)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn frame(data: &[u8], info: lz4_flex::frame::FrameInfo) -> Vec<u8> {
        let mut encoder = lz4_flex::frame::FrameEncoder::with_frame_info(info, Vec::new());
        encoder.write_all(data).unwrap();
        encoder.finish().unwrap()
    }

    #[test]
    fn linked_and_independent_blocks_with_checksums() {
        use lz4_flex::frame::{BlockMode, BlockSize, FrameInfo};
        let data: Vec<u8> = (0..300_000u32)
            .flat_map(|i| (i / 7 % 251).to_le_bytes())
            .collect();
        let mut out = Vec::new();
        for mode in [BlockMode::Linked, BlockMode::Independent] {
            for checksums in [false, true] {
                let info = FrameInfo::new()
                    .block_mode(mode)
                    .block_size(BlockSize::Max64KB)
                    .block_checksums(checksums)
                    .content_checksum(checksums)
                    .content_size(checksums.then_some(data.len() as u64));
                let n = decompress(&frame(&data, info), &mut out, 1 << 24).unwrap();
                assert_eq!(&out[..n], &data[..]);
            }
        }
    }

    #[test]
    fn damage_is_an_error_never_a_panic() {
        let data: Vec<u8> = (0..100_000u32)
            .flat_map(|i| (i % 1000).to_le_bytes())
            .collect();
        let good = frame(&data, lz4_flex::frame::FrameInfo::new());
        let mut out = Vec::new();
        assert!(decompress(&good, &mut out, 1000).is_err()); // over the limit
        for cut in [0, 3, 6, 7, 11, good.len() / 2, good.len() - 1] {
            let _ = decompress(&good[..cut], &mut out, 1 << 24);
        }
        let mut bad = good.clone();
        for i in (20..bad.len()).step_by(97) {
            bad[i] ^= 0x5a;
        }
        let _ = decompress(&bad, &mut out, 1 << 24);
    }
}
