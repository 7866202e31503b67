//! One LZ4 block decompressed by the reference C library (liblz4 1.10, built from source by
//! the lz4-sys crate).
//!
//! Why C: LZ4 decompression is nine tenths of the AEDAT4 decode after the conversion was
//! made cheap, and on the bench's packets liblz4 decompresses about 12 % faster than
//! lz4_flex (same run, thread CPU: 119-131 vs 108-114 M events/s), which is what lifts the
//! whole decode over issue 3's 100 M events/s. lz4_flex still writes the files.
//!
//! `LZ4_decompress_safe_usingDict` is liblz4's bounds-checked decoder (its documented
//! guarantee: it never writes outside the output buffer nor reads outside the input, even
//! on malicious data, and returns a negative number for malformed input); lz4.h declares it
//! in the stable API. lz4-sys links the library but does not declare this function.

use std::ffi::{c_char, c_int};

// Only linked for the library it builds.
use lz4_sys as _;

unsafe extern "C" {
    /// lz4.h: `int LZ4_decompress_safe_usingDict(const char* src, char* dst, int srcSize,
    /// int dstCapacity, const char* dictStart, int dictSize)`. The dictionary may (as here)
    /// end right where `dst` starts: the library's fast "prefix" case.
    fn LZ4_decompress_safe_usingDict(
        src: *const c_char,
        dst: *mut c_char,
        src_size: c_int,
        dst_capacity: c_int,
        dict_start: *const c_char,
        dict_size: c_int,
    ) -> c_int;
}

/// Decompresses `block` into `buf[at..]` (at most that many bytes), with the `dict` bytes
/// before `at` as the dictionary its matches may copy from (0 for an independent block).
/// Returns the number of bytes written.
pub fn decompress(block: &[u8], buf: &mut [u8], at: usize, dict: usize) -> Result<usize, String> {
    let (before, after) = buf.split_at_mut(at.min(buf.len()));
    let dict = &before[before.len() - dict.min(before.len())..];
    let too_large = |what: &str, n: usize| format!("LZ4 {what} of {n} bytes is too large");
    let src_size = c_int::try_from(block.len()).map_err(|_| too_large("block", block.len()))?;
    let capacity = c_int::try_from(after.len()).map_err(|_| too_large("output", after.len()))?;
    let dict_size = c_int::try_from(dict.len()).map_err(|_| too_large("window", dict.len()))?;
    // SAFETY: each pointer comes with the length of the slice it points into; `dict` and
    // `after` are disjoint parts of `buf`, and `block` is borrowed apart from `buf`. The
    // decoder reads only `block` and `dict` and writes only `after` (see the module doc).
    let n = unsafe {
        LZ4_decompress_safe_usingDict(
            block.as_ptr().cast(),
            after.as_mut_ptr().cast(),
            src_size,
            capacity,
            dict.as_ptr().cast(),
            dict_size,
        )
    };
    // On malformed input liblz4 returns -(bytes of the block read before the fault) - 1.
    usize::try_from(n).map_err(|_| {
        format!(
            "malformed LZ4 sequence near byte {} of the block (or it decompresses to more \
             than {} bytes)",
            -(n as i64) - 1,
            after.len()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: u32) -> Vec<u8> {
        (0..n).flat_map(|i| (i / 5 % 253).to_le_bytes()).collect()
    }

    #[test]
    fn independent_and_dictionary_blocks() {
        let first = data(20_000);
        let block = lz4_flex::block::compress(&first);
        let mut buf = vec![0u8; 200_000];
        assert_eq!(decompress(&block, &mut buf, 0, 0).unwrap(), first.len());
        assert_eq!(&buf[..first.len()], &first[..]);
        // A second block compressed against the first as its dictionary.
        let second: Vec<u8> = first.iter().rev().copied().chain(data(3000)).collect();
        let linked = lz4_flex::block::compress_with_dict(&second, &first);
        let n = decompress(&linked, &mut buf, first.len(), first.len()).unwrap();
        assert_eq!(&buf[first.len()..first.len() + n], &second[..]);
        // Without the dictionary its matches point before the output: an error.
        assert!(decompress(&linked, &mut vec![0u8; 200_000], 0, 0).is_err());
    }

    #[test]
    fn damage_and_small_output_are_errors_never_a_panic() {
        let plain = data(10_000);
        let block = lz4_flex::block::compress(&plain);
        let mut buf = vec![0u8; plain.len()];
        let err = decompress(&block, &mut buf[..plain.len() - 1], 0, 0).unwrap_err();
        assert!(
            err.starts_with("malformed LZ4 sequence near byte "),
            "{err}"
        );
        let mut errors = 0;
        for cut in [0, 1, 5, block.len() / 3, block.len() - 1] {
            errors += decompress(&block[..cut], &mut buf, 0, 0).is_err() as usize;
        }
        assert_eq!(errors, 5);
        for i in (0..block.len()).step_by(7) {
            let mut bad = block.clone();
            bad[i] ^= 0xb7;
            // Whatever it decodes stays inside `buf`; most damage is reported.
            if let Ok(n) = decompress(&bad, &mut buf, 0, 0) {
                assert!(n <= buf.len());
            }
        }
    }
}
