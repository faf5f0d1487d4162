//! Blosc 1 buffers, as OpenVDB's `COMPRESS_BLOSC` writes each node's values: a 16-byte
//! header, then blocks, each split into one stream per byte of the type where blosc split it,
//! each stream LZ4 (OpenVDB's codec) or zlib, then byte-unshuffled. Decoded in Rust, so that
//! the library builds for wasm32 (the C library does not).
//!
//! The format: c-blosc's README_HEADER.rst (version 2 of the format, c-blosc 1.x).

use std::io::Read;

/// The header's flags.
const SHUFFLE: u8 = 0x01;
const MEMCPYED: u8 = 0x02;
const BIT_SHUFFLE: u8 = 0x04;
const DONT_SPLIT: u8 = 0x10;
/// The header's length, and the blosc format version c-blosc 1.x writes.
const HEADER: usize = 16;
const FORMAT_VERSION: u8 = 2;
/// c-blosc splits a block into a stream per byte of the type only for types of at most this
/// many bytes and blocks of at least `MIN_SPLIT_ELEMENTS` elements.
const MAX_SPLITS: usize = 16;
const MIN_SPLIT_ELEMENTS: usize = 128;

/// Decodes one blosc buffer that holds exactly `expected` bytes, or says what is wrong.
pub(crate) fn decode(src: &[u8], expected: usize) -> Result<Vec<u8>, String> {
    if src.len() < HEADER {
        return Err(format!(
            "a blosc buffer of {} bytes, shorter than its header",
            src.len()
        ));
    }
    let word = |at: usize| u32::from_le_bytes([src[at], src[at + 1], src[at + 2], src[at + 3]]);
    let (version, flags, type_size) = (src[0], src[2], usize::from(src[3]));
    let (size, block_size, compressed) = (word(4) as usize, word(8) as usize, word(12) as usize);
    if version != FORMAT_VERSION {
        return Err(format!(
            "blosc format version {version} (c-blosc 1.x writes 2)"
        ));
    }
    if size != expected {
        return Err(format!(
            "a blosc buffer of {size} bytes where {expected} were expected"
        ));
    }
    if compressed > src.len() {
        return Err(format!(
            "a blosc buffer that claims {compressed} bytes but has {}",
            src.len()
        ));
    }
    if size == 0 {
        return Ok(Vec::new());
    }
    if flags & MEMCPYED != 0 {
        return src
            .get(HEADER..HEADER + size)
            .map(<[u8]>::to_vec)
            .ok_or_else(|| "a stored blosc buffer shorter than its data".to_string());
    }
    if flags & BIT_SHUFFLE != 0 {
        return Err("a bit-shuffled blosc buffer (OpenVDB byte-shuffles)".into());
    }
    let codec = flags >> 5;
    if codec != 1 && codec != 3 {
        return Err(format!(
            "blosc codec {} (this reads LZ4, OpenVDB's, and zlib)",
            match codec {
                0 => "blosclz".to_string(),
                2 => "snappy".to_string(),
                4 => "zstd".to_string(),
                other => other.to_string(),
            }
        ));
    }
    if block_size == 0 || type_size == 0 {
        return Err("a blosc buffer with blocks or elements of 0 bytes".into());
    }
    let blocks = size.div_ceil(block_size);
    let starts = src
        .get(HEADER..HEADER + 4 * blocks)
        .ok_or_else(|| "a blosc buffer shorter than its block offsets".to_string())?;
    let shuffled = flags & SHUFFLE != 0 && type_size > 1;
    let mut out = vec![0u8; size];
    let mut scratch = vec![0u8; block_size];
    for block in 0..blocks {
        let begin = block * block_size;
        let length = block_size.min(size - begin);
        let leftover = length < block_size;
        let splits = if flags & DONT_SPLIT == 0
            && type_size <= MAX_SPLITS
            && length / type_size >= MIN_SPLIT_ELEMENTS
            && !leftover
        {
            type_size
        } else {
            1
        };
        let stream = length / splits;
        let start = starts[4 * block..4 * block + 4]
            .try_into()
            .expect("four bytes");
        let mut at = u32::from_le_bytes(start) as usize;
        let target = if shuffled {
            &mut scratch[..length]
        } else {
            &mut out[begin..begin + length]
        };
        for split in 0..splits {
            let bytes = src
                .get(at..at + 4)
                .ok_or_else(|| format!("blosc block {block} past the buffer's end"))?;
            let count = u32::from_le_bytes(bytes.try_into().expect("four bytes")) as usize;
            at += 4;
            let data = src
                .get(at..at + count)
                .ok_or_else(|| format!("blosc block {block} past the buffer's end"))?;
            at += count;
            let part = &mut target[split * stream..(split + 1) * stream];
            if count == stream {
                part.copy_from_slice(data);
            } else if codec == 1 {
                let n = lz4_flex::block::decompress_into(data, part)
                    .map_err(|e| format!("blosc block {block}: LZ4 data unreadable ({e})"))?;
                if n != stream {
                    return Err(format!(
                        "blosc block {block}: LZ4 gave {n} bytes where {stream} were expected"
                    ));
                }
            } else {
                inflate(data, part).map_err(|e| format!("blosc block {block}: {e}"))?;
            }
        }
        if shuffled {
            unshuffle(
                type_size,
                &scratch[..length],
                &mut out[begin..begin + length],
            );
        }
    }
    Ok(out)
}

/// Byte `b` of element `i` sits at `b * elements + i` in a shuffled block; bytes past the last
/// whole element are stored as they are.
fn unshuffle(type_size: usize, src: &[u8], dest: &mut [u8]) {
    let elements = src.len() / type_size;
    for i in 0..elements {
        for b in 0..type_size {
            dest[i * type_size + b] = src[b * elements + i];
        }
    }
    let whole = elements * type_size;
    dest[whole..].copy_from_slice(&src[whole..]);
}

/// A zlib stream that must fill `out` exactly.
pub(crate) fn inflate(data: &[u8], out: &mut [u8]) -> Result<(), String> {
    let mut decoder = flate2::read::ZlibDecoder::new(data);
    let mut filled = 0;
    while filled < out.len() {
        match decoder.read(&mut out[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) => return Err(format!("zlib data unreadable ({e})")),
        }
    }
    let mut extra = [0u8; 1];
    let more = decoder.read(&mut extra).unwrap_or(0);
    if filled != out.len() || more != 0 {
        return Err(format!(
            "zlib data of {}{} bytes where {} were expected",
            filled,
            if more != 0 { " or more" } else { "" },
            out.len()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shuffled_block_is_put_back_in_element_order() {
        // Three 4-byte elements and two bytes past them.
        let elements: [u8; 14] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14];
        let shuffled: [u8; 14] = [1, 5, 9, 2, 6, 10, 3, 7, 11, 4, 8, 12, 13, 14];
        let mut back = [0u8; 14];
        unshuffle(4, &shuffled, &mut back);
        assert_eq!(back, elements);
    }

    #[test]
    fn bad_buffers_are_refused_not_read_past() {
        let header = |flags: u8, size: u32, block: u32, compressed: u32| {
            let mut h = vec![2, 1, flags, 4];
            for word in [size, block, compressed] {
                h.extend_from_slice(&word.to_le_bytes());
            }
            h
        };
        assert!(decode(&[2, 1, 0], 4)
            .expect_err("refused")
            .contains("shorter than its header"));
        let wrong_size = header(0x21, 8, 8, 16);
        assert!(decode(&wrong_size, 4)
            .expect_err("refused")
            .contains("where 4 were expected"));
        let no_offsets = header(0x21, 8, 8, 16);
        assert!(decode(&no_offsets, 8)
            .expect_err("refused")
            .contains("block offsets"));
        let mut past_end = header(0x21, 8, 8, 24);
        past_end.extend_from_slice(&20u32.to_le_bytes());
        past_end.extend_from_slice(&100u32.to_le_bytes());
        assert!(decode(&past_end, 8)
            .expect_err("refused")
            .contains("past the buffer's end"));
        let zstd = header(0x81, 8, 8, 16);
        assert!(decode(&zstd, 8).expect_err("refused").contains("zstd"));
        let mut stored = header(0x02, 4, 4, 20);
        stored.extend_from_slice(&[9, 8, 7, 6]);
        assert_eq!(decode(&stored, 4).expect("stored"), vec![9, 8, 7, 6]);
    }
}
