//! LZF (Lehmann's fast Lempel-Ziv variant), the compression of PCD's `binary_compressed`.
//!
//! A stream of chunks, each led by a control byte `c`: `c < 32` is a run of `c + 1` literal
//! bytes; otherwise `len = c >> 5` (7 means "add the next byte"), the back-reference copies
//! `len + 2` bytes starting `((c & 31) << 8 | next byte) + 1` bytes back in the output.

use crate::error::{Error, Result};

/// The largest output / input ratio of a valid stream: a 3-byte back-reference yields at most
/// 264 bytes.
pub const MAX_EXPANSION: usize = 88;

const MAX_LITERAL: usize = 32;
const MAX_OFFSET: usize = 1 << 13;
const MAX_MATCH: usize = 264;
const HASH_BITS: u32 = 14;

/// Decompresses `input`, which must expand to exactly `expected_len` bytes.
/// `expected_len` is checked against [`MAX_EXPANSION`] before anything is allocated.
pub fn decompress(input: &[u8], expected_len: usize) -> Result<Vec<u8>> {
    let bad = |why: String| Error::format("LZF", "compressed data", why);
    if expected_len > input.len().saturating_mul(MAX_EXPANSION) {
        return Err(bad(format!(
            "{} compressed bytes cannot expand to the claimed {expected_len}",
            input.len()
        )));
    }
    let mut out = Vec::with_capacity(expected_len);
    let mut i = 0;
    while i < input.len() {
        let ctrl = input[i] as usize;
        i += 1;
        if ctrl < 32 {
            let run = ctrl + 1;
            let lit = input
                .get(i..i + run)
                .ok_or_else(|| bad(format!("literal run of {run} bytes cut off at byte {i}")))?;
            if out.len() + run > expected_len {
                return Err(bad(format!(
                    "output exceeds the claimed {expected_len} bytes"
                )));
            }
            out.extend_from_slice(lit);
            i += run;
        } else {
            let mut len = ctrl >> 5;
            if len == 7 {
                len += *input
                    .get(i)
                    .ok_or_else(|| bad(format!("back-reference length cut off at byte {i}")))?
                    as usize;
                i += 1;
            }
            len += 2;
            let low = *input
                .get(i)
                .ok_or_else(|| bad(format!("back-reference offset cut off at byte {i}")))?
                as usize;
            i += 1;
            let back = ((ctrl & 31) << 8 | low) + 1;
            if back > out.len() {
                return Err(bad(format!(
                    "back-reference {back} bytes before the start of the output at byte {i}"
                )));
            }
            if out.len() + len > expected_len {
                return Err(bad(format!(
                    "output exceeds the claimed {expected_len} bytes"
                )));
            }
            let start = out.len() - back;
            // Byte by byte: a reference may overlap the bytes it produces (a run).
            for k in 0..len {
                let b = out[start + k];
                out.push(b);
            }
        }
    }
    if out.len() != expected_len {
        return Err(bad(format!(
            "expands to {} bytes, the header claims {expected_len}",
            out.len()
        )));
    }
    Ok(out)
}

/// Compresses `input` (greedy matching on a hash of the next three bytes).
pub fn compress(input: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(input.len() / 2 + 16);
    let mut table = vec![usize::MAX; 1 << HASH_BITS];
    let mut literal_start = 0;
    let mut i = 0;
    while i + 3 <= input.len() {
        let key = u32::from_le_bytes([input[i], input[i + 1], input[i + 2], 0]);
        let h = (key.wrapping_mul(2_654_435_761) >> (32 - HASH_BITS)) as usize;
        let candidate = table[h];
        table[h] = i;
        if candidate != usize::MAX
            && i - candidate <= MAX_OFFSET
            && input[candidate..candidate + 3] == input[i..i + 3]
        {
            let max_len = MAX_MATCH.min(input.len() - i);
            let mut len = 3;
            while len < max_len && input[candidate + len] == input[i + len] {
                len += 1;
            }
            emit_literals(&mut out, &input[literal_start..i]);
            let offset = i - candidate - 1;
            let l = len - 2;
            if l < 7 {
                out.push(((l << 5) | (offset >> 8)) as u8);
            } else {
                out.push(((7 << 5) | (offset >> 8)) as u8);
                out.push((l - 7) as u8);
            }
            out.push((offset & 0xff) as u8);
            i += len;
            literal_start = i;
        } else {
            i += 1;
        }
    }
    emit_literals(&mut out, &input[literal_start..]);
    out
}

fn emit_literals(out: &mut Vec<u8>, mut literals: &[u8]) {
    while !literals.is_empty() {
        let run = literals.len().min(MAX_LITERAL);
        out.push((run - 1) as u8);
        out.extend_from_slice(&literals[..run]);
        literals = &literals[run..];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_runs_text_and_noise() {
        let mut noise = crate::perception::rng::SplitMix64::new(3);
        let cases: Vec<Vec<u8>> = vec![
            vec![],
            vec![7],
            vec![0; 10_000],
            b"abcabcabcabcabcabcxyzxyz hello hello hello".repeat(50),
            (0..5000).map(|_| noise.next_u64() as u8).collect(),
        ];
        for data in cases {
            let packed = compress(&data);
            assert_eq!(decompress(&packed, data.len()).unwrap(), data);
        }
        // A run compresses well: 10,000 zeros in well under 200 bytes.
        assert!(compress(&[0; 10_000]).len() < 200);
    }

    #[test]
    fn hand_made_stream_and_errors() {
        // Literal "ab", then a back-reference of length 4 at distance 2: "ababab".
        let stream = [1, b'a', b'b', 2 << 5, 1];
        assert_eq!(decompress(&stream, 6).unwrap(), b"ababab");
        assert!(decompress(&stream, 5).is_err());
        assert!(decompress(&stream, 7).is_err());
        assert!(decompress(&[2 << 5, 0], 4).is_err()); // reference before the start
        assert!(decompress(&[5, b'a'], 6).is_err()); // literal run cut off
        assert!(decompress(&[0, 1], 1 << 40).is_err()); // absurd claim, no allocation
    }
}
