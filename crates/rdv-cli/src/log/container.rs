//! The MCAP container of a log, checked before anything in it is used
//! ([`Container::parse`]): the magic at both ends, every record's length,
//! the data section's, the summary section's and every chunk's CRC, the
//! statistics against the records counted, and every chunk, attachment
//! and metadata index against the record it points to. The bytes are
//! hostile until this has passed: every offset is checked before it is
//! used, every record's fields are checked to fit inside it before it is
//! parsed ([`super::layout`]), and no record may claim more than
//! [`RECORD_LIMIT`] bytes.

use super::layout::{check_fields, record_starts};
use mcap::records::{self, op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::collections::BTreeMap;

/// The largest record (or decompressed chunk) a log may hold \[bytes\]:
/// rdv's chunks are under 1 MiB and its attachments under the scenario
/// file's 1 MiB limit; a claim beyond this is a damaged or hostile file.
pub const RECORD_LIMIT: usize = 64 << 20;

/// A message of a log, as the data section holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct LoggedMessage {
    /// The channel's topic.
    pub topic: String,
    /// Log time \[ns\].
    pub log_time: u64,
    /// The message's bytes (JSON for rdv's channels).
    pub data: Vec<u8>,
}

/// What an MCAP file holds, after its container checks passed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Container {
    /// The messages in file order.
    pub messages: Vec<LoggedMessage>,
    /// Schema name by topic (topics whose channel has a schema).
    pub schemas: BTreeMap<String, String>,
    /// Metadata records: name and key-value pairs, in file order.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Attachments: name and bytes, in file order.
    pub attachments: Vec<(String, Vec<u8>)>,
}

/// What the summary section holds, gathered for the index checks.
#[derive(Default)]
struct SummarySection {
    statistics: Option<records::Statistics>,
    chunk_indexes: Vec<records::ChunkIndex>,
    attachment_indexes: Vec<records::AttachmentIndex>,
    metadata_indexes: Vec<records::MetadataIndex>,
}

/// Counts met in the data section, to check the statistics against.
#[derive(Default)]
struct Counted {
    channels: BTreeMap<u16, String>,
    per_channel: BTreeMap<u16, u64>,
    schemas: BTreeMap<u16, String>,
}

impl Container {
    /// Message count per topic.
    pub fn counts(&self) -> BTreeMap<String, usize> {
        let mut counts = BTreeMap::new();
        for m in &self.messages {
            *counts.entry(m.topic.clone()).or_insert(0) += 1;
        }
        counts
    }

    /// The messages on `topic`, in order.
    pub fn on<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a LoggedMessage> + 'a {
        self.messages.iter().filter(move |m| m.topic == topic)
    }

    /// The key-value pairs of the first metadata record named `name`.
    pub fn metadata(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, m)| m)
    }

    /// The bytes of the first attachment named `name`.
    pub fn attachment(&self, name: &str) -> Option<&[u8]> {
        self.attachments
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, d)| d.as_slice())
    }

    /// Parses and checks MCAP bytes; the error names the first defect.
    pub fn parse(bytes: &[u8]) -> Result<Self, String> {
        let starts = checked_records(bytes)?;
        let mut out = Container::default();
        let mut counted = Counted::default();
        let summary = out.read_linear(bytes, &mut counted)?;
        check_statistics(&out, &counted, &summary)?;
        check_chunk_indexes(bytes, &starts, &counted, &summary.chunk_indexes)?;
        out.check_attachment_indexes(bytes, &starts, &summary.attachment_indexes)?;
        out.check_metadata_indexes(bytes, &starts, &summary.metadata_indexes)?;
        Ok(out)
    }

    /// Reads every record from start to end, CRCs checked, and keeps the
    /// data section's messages, metadata and attachments.
    fn read_linear(
        &mut self,
        bytes: &[u8],
        counted: &mut Counted,
    ) -> Result<SummarySection, String> {
        let options = LinearReaderOptions::default()
            .with_check_finishes_after_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(RECORD_LIMIT);
        let mut reader = LinearReader::new_with_options(options);
        let mut rest = bytes;
        let mut summary = SummarySection::default();
        let (mut data_ended, mut footer) = (false, false);
        while let Some(event) = reader.next_event() {
            match event.map_err(|e| e.to_string())? {
                LinearReadEvent::ReadRequest(n) => {
                    let n = n.min(rest.len());
                    let (now, later) = rest.split_at(n);
                    reader.insert(n).copy_from_slice(now);
                    reader.notify_read(n);
                    rest = later;
                }
                LinearReadEvent::Record { data, opcode } => {
                    check_fields(opcode, data)?;
                    let record = mcap::parse_record(opcode, data).map_err(|e| e.to_string())?;
                    match record {
                        Record::DataEnd(_) => data_ended = true,
                        Record::Footer(_) => footer = true,
                        r if data_ended => summary.add(r),
                        r => self.add(r, counted)?,
                    }
                }
            }
        }
        if !footer {
            return Err("the file ends before its footer (truncated)".into());
        }
        Ok(summary)
    }

    /// Keeps one record of the data section.
    fn add(&mut self, record: Record<'_>, counted: &mut Counted) -> Result<(), String> {
        match record {
            Record::Schema { header, .. } => {
                counted.schemas.insert(header.id, header.name);
            }
            Record::Channel(c) => {
                if c.schema_id != 0 {
                    let name = counted.schemas.get(&c.schema_id).ok_or_else(|| {
                        format!("channel {:?} before its schema {}", c.topic, c.schema_id)
                    })?;
                    self.schemas.insert(c.topic.clone(), name.clone());
                }
                counted.channels.insert(c.id, c.topic);
            }
            Record::Message { header, data } => {
                let topic = counted.channels.get(&header.channel_id).ok_or_else(|| {
                    format!(
                        "a message on channel {} before that channel",
                        header.channel_id
                    )
                })?;
                *counted.per_channel.entry(header.channel_id).or_insert(0) += 1;
                self.messages.push(LoggedMessage {
                    topic: topic.clone(),
                    log_time: header.log_time,
                    data: data.into_owned(),
                });
            }
            Record::Attachment { header, data, .. } => {
                self.attachments.push((header.name, data.into_owned()));
            }
            Record::Metadata(m) => self.metadata.push((m.name, m.metadata)),
            _ => {}
        }
        Ok(())
    }

    /// Every attachment index points at an attachment record of the data
    /// section with that name and size.
    fn check_attachment_indexes(
        &self,
        bytes: &[u8],
        starts: &Starts,
        indexes: &[records::AttachmentIndex],
    ) -> Result<(), String> {
        if indexes.len() != self.attachments.len() {
            return Err(format!(
                "the summary indexes {} attachments, the file holds {}",
                indexes.len(),
                self.attachments.len()
            ));
        }
        for idx in indexes {
            let what = format!("the index of attachment {:?}", idx.name);
            record_span(starts, idx.offset, idx.length, op::ATTACHMENT, &what)?;
            let a = mcap::read::attachment(bytes, idx).map_err(|e| format!("{what}: {e}"))?;
            let found = self.attachment(&a.name) == Some(&a.data[..]);
            if a.name != idx.name || a.data.len() as u64 != idx.data_size || !found {
                return Err(format!("{what} does not match the attachment it points to"));
            }
        }
        Ok(())
    }

    /// Every metadata index points at a metadata record of that name.
    fn check_metadata_indexes(
        &self,
        bytes: &[u8],
        starts: &Starts,
        indexes: &[records::MetadataIndex],
    ) -> Result<(), String> {
        if indexes.len() != self.metadata.len() {
            return Err(format!(
                "the summary indexes {} metadata records, the file holds {}",
                indexes.len(),
                self.metadata.len()
            ));
        }
        for idx in indexes {
            let what = format!("the index of metadata {:?}", idx.name);
            record_span(starts, idx.offset, idx.length, op::METADATA, &what)?;
            let m = mcap::read::metadata(bytes, idx).map_err(|e| format!("{what}: {e}"))?;
            if m.name != idx.name || self.metadata(&m.name) != Some(&m.metadata) {
                return Err(format!("{what} does not match the record it points to"));
            }
        }
        Ok(())
    }
}

impl SummarySection {
    /// Keeps one record of the summary section.
    fn add(&mut self, record: Record<'_>) {
        match record {
            Record::Statistics(s) => self.statistics = Some(s),
            Record::ChunkIndex(c) => self.chunk_indexes.push(c),
            Record::AttachmentIndex(a) => self.attachment_indexes.push(a),
            Record::MetadataIndex(m) => self.metadata_indexes.push(m),
            _ => {}
        }
    }
}

/// The top-level records by offset: opcode and body length.
type Starts = BTreeMap<u64, (u8, u64)>;

/// The top-level records of `bytes`, each one's fields checked to fit
/// inside it before anything parses it ([`check_fields`]).
fn checked_records(bytes: &[u8]) -> Result<Starts, String> {
    let starts = record_starts(bytes)?;
    for (&at, &(opcode, len)) in &starts {
        // record_starts checked that every body lies inside the file
        let body = usize::try_from(at + 9)
            .ok()
            .zip(usize::try_from(len).ok())
            .and_then(|(a, n)| bytes.get(a..a.checked_add(n)?))
            .ok_or_else(|| format!("the record at byte {at} overruns the file"))?;
        check_fields(opcode, body)?;
    }
    Ok(starts)
}

/// Checks that an index's `[offset, offset + length)` is exactly one
/// top-level record, of opcode `opcode`.
fn record_span(
    starts: &Starts,
    offset: u64,
    length: u64,
    opcode: u8,
    what: &str,
) -> Result<(), String> {
    match (starts.get(&offset), length.checked_sub(9)) {
        (Some(&(op_found, len)), Some(body)) if op_found == opcode && len == body => Ok(()),
        _ => Err(format!("{what} does not point at its record")),
    }
}

/// The statistics record (required) against what the data section holds.
fn check_statistics(
    out: &Container,
    counted: &Counted,
    summary: &SummarySection,
) -> Result<(), String> {
    let s = summary
        .statistics
        .as_ref()
        .ok_or("the summary has no statistics record")?;
    let pairs = [
        ("messages", s.message_count, out.messages.len()),
        ("schemas", u64::from(s.schema_count), counted.schemas.len()),
        (
            "channels",
            u64::from(s.channel_count),
            counted.channels.len(),
        ),
        (
            "attachments",
            u64::from(s.attachment_count),
            out.attachments.len(),
        ),
        (
            "metadata records",
            u64::from(s.metadata_count),
            out.metadata.len(),
        ),
        (
            "chunks",
            u64::from(s.chunk_count),
            summary.chunk_indexes.len(),
        ),
    ];
    for (what, said, found) in pairs {
        if said != found as u64 {
            return Err(format!(
                "the statistics count {said} {what}, the file holds {found}"
            ));
        }
    }
    let per_channel: BTreeMap<u16, u64> = s
        .channel_message_counts
        .iter()
        .filter(|(_, n)| **n > 0)
        .map(|(c, n)| (*c, *n))
        .collect();
    if per_channel != counted.per_channel {
        return Err("the statistics' message counts per channel do not match the messages".into());
    }
    Ok(())
}

/// Every chunk index points at a chunk record whose times match and whose
/// messages, summed over all chunks, are the data section's messages.
fn check_chunk_indexes(
    bytes: &[u8],
    starts: &Starts,
    counted: &Counted,
    indexes: &[records::ChunkIndex],
) -> Result<(), String> {
    let mut per_channel: BTreeMap<u16, u64> = BTreeMap::new();
    for (i, idx) in indexes.iter().enumerate() {
        let what = format!("chunk index {i}");
        record_span(
            starts,
            idx.chunk_start_offset,
            idx.chunk_length,
            op::CHUNK,
            &what,
        )?;
        // a top-level chunk, so inside the file and its fields checked
        let body = usize::try_from(idx.chunk_start_offset)
            .ok()
            .zip(usize::try_from(idx.chunk_length).ok())
            .and_then(|(a, n)| bytes.get(a.checked_add(9)?..a.checked_add(n)?))
            .ok_or_else(|| format!("{what} points outside the file"))?;
        let (header, data) = match mcap::parse_record(op::CHUNK, body) {
            Ok(Record::Chunk { header, data }) => (header, data),
            _ => return Err(format!("{what} does not point at a chunk")),
        };
        let times = (header.message_start_time, header.message_end_time);
        if times != (idx.message_start_time, idx.message_end_time)
            || header.compressed_size != idx.compressed_size
            || header.uncompressed_size != idx.uncompressed_size
            || header.uncompressed_size > RECORD_LIMIT as u64
        {
            return Err(format!("{what} does not match its chunk"));
        }
        let reader =
            mcap::read::ChunkReader::new(header, &data).map_err(|e| format!("{what}: {e}"))?;
        for record in reader {
            if let Record::Message { header: m, .. } = record.map_err(|e| format!("{what}: {e}"))? {
                if m.log_time < times.0 || m.log_time > times.1 {
                    return Err(format!("{what}: a message outside the chunk's times"));
                }
                *per_channel.entry(m.channel_id).or_insert(0) += 1;
            }
        }
    }
    if per_channel != counted.per_channel {
        return Err("the chunk indexes do not cover the file's messages".into());
    }
    Ok(())
}
