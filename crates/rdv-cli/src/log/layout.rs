//! The MCAP record layouts, walked over hostile bytes before the `mcap`
//! crate parses them ([`check_fields`]), and the top-level records of a
//! file with their offsets ([`record_starts`]).
//!
//! Why: the crate's parser (binrw) reserves a string's or a byte array's
//! claimed length before reading it, so a 100-byte metadata record that
//! claims a 4 GiB string allocates 4 GiB (found by `cargo fuzz run log`,
//! kept in fuzz/corpus/log). Here every length-prefixed field must fit
//! inside its record before the record is parsed. Layouts are those of the
//! MCAP specification (<https://mcap.dev/spec>), little-endian.

use mcap::records::op;
use std::collections::BTreeMap;

/// One field of a record's layout.
#[derive(Clone, Copy)]
enum Field {
    /// A fixed number of bytes (integers).
    Fixed(usize),
    /// A `u32` byte length, then that many bytes (a string).
    Str,
    /// A `u32` byte length, then pairs of strings.
    StrMap,
    /// A `u32` byte length, then that many bytes of fixed-size entries.
    Array32,
    /// A `u64` byte length, then that many bytes.
    Bytes64,
    /// The rest of the record.
    Rest,
}

use Field::{Array32, Bytes64, Fixed, Rest, Str, StrMap};

/// The layout of the record with opcode `opcode` (`None`: unknown, which
/// the parser keeps as raw bytes).
fn layout(opcode: u8) -> Option<&'static [Field]> {
    Some(match opcode {
        op::HEADER => &[Str, Str],
        op::FOOTER => &[Fixed(20)],
        op::SCHEMA => &[Fixed(2), Str, Str, Array32],
        op::CHANNEL => &[Fixed(4), Str, Str, StrMap],
        op::MESSAGE => &[Fixed(22), Rest],
        op::CHUNK => &[Fixed(28), Str, Bytes64],
        op::MESSAGE_INDEX => &[Fixed(2), Array32],
        op::CHUNK_INDEX => &[Fixed(32), Array32, Fixed(8), Str, Fixed(16)],
        op::ATTACHMENT => &[Fixed(16), Str, Str, Bytes64, Fixed(4)],
        op::ATTACHMENT_INDEX => &[Fixed(40), Str, Str],
        op::STATISTICS => &[Fixed(42), Array32],
        op::METADATA => &[Str, StrMap],
        op::METADATA_INDEX => &[Fixed(16), Str],
        op::SUMMARY_OFFSET => &[Fixed(17)],
        op::DATA_END => &[Fixed(4)],
        _ => return None,
    })
}

/// Reads a little-endian length of `N` bytes at `at`, if it is there.
fn length<const N: usize>(body: &[u8], at: usize) -> Option<u64> {
    let bytes: [u8; N] = body.get(at..at.checked_add(N)?)?.try_into().ok()?;
    let mut wide = [0u8; 8];
    wide.get_mut(..N)?.copy_from_slice(&bytes);
    Some(u64::from_le_bytes(wide))
}

/// The end of a field of `prefix` length bytes that starts at `at`, if it
/// fits within `end`.
fn prefixed<const N: usize>(body: &[u8], at: usize, end: usize) -> Option<usize> {
    let n = usize::try_from(length::<N>(body, at)?).ok()?;
    let stop = at.checked_add(N)?.checked_add(n)?;
    (stop <= end).then_some(stop)
}

/// Checks that a map of string pairs in `body[at..end]` holds whole strings.
fn string_pairs(body: &[u8], mut at: usize, end: usize) -> Option<()> {
    while at < end {
        at = prefixed::<4>(body, at, end)?;
    }
    (at == end).then_some(())
}

/// Checks that every length-prefixed field of a record body fits inside it
/// (and so can be parsed without a claimed length's allocation).
pub fn check_fields(opcode: u8, body: &[u8]) -> Result<(), String> {
    let Some(fields) = layout(opcode) else {
        return Ok(());
    };
    let bad = || format!("a record (opcode {opcode:#04x}) whose fields overrun it");
    let mut at = 0usize;
    for field in fields {
        at = match field {
            Fixed(n) => at.checked_add(*n).filter(|e| *e <= body.len()),
            Str | Array32 => prefixed::<4>(body, at, body.len()),
            StrMap => prefixed::<4>(body, at, body.len())
                .and_then(|stop| string_pairs(body, at + 4, stop).map(|()| stop)),
            Bytes64 => prefixed::<8>(body, at, body.len()),
            Rest => Some(body.len()),
        }
        .ok_or_else(bad)?;
    }
    Ok(())
}

/// The top-level records of an MCAP file: opcode and body length by
/// offset, from after the start magic to the footer.
pub fn record_starts(bytes: &[u8]) -> Result<BTreeMap<u64, (u8, u64)>, String> {
    let mut starts = BTreeMap::new();
    let mut at = mcap::MAGIC.len();
    while let (Some(&opcode), Some(len)) = (bytes.get(at), length::<8>(bytes, at + 1)) {
        let overrun = || format!("the record at byte {at} overruns the file");
        let end = usize::try_from(len)
            .ok()
            .and_then(|n| at.checked_add(9)?.checked_add(n))
            .filter(|e| *e <= bytes.len())
            .ok_or_else(overrun)?;
        starts.insert(at as u64, (opcode, len));
        if opcode == op::FOOTER {
            break;
        }
        at = end;
    }
    Ok(starts)
}
