//! The episode table on disk: a CSV file written row by row as episodes
//! finish (each row flushed, so an interrupted campaign keeps every
//! finished episode), read back to resume, and rewritten in episode order
//! when the campaign completes, so the same campaign gives the same file
//! on any number of jobs.

use super::episode::{header, EpisodeRow};
use crate::error::Error;
use crate::files::write_atomic;
use std::path::{Path, PathBuf};

/// An episode table being appended to.
pub struct Table {
    path: PathBuf,
    writer: csv::Writer<std::fs::File>,
}

fn io(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// `rows` as CSV text with the header.
pub fn to_csv(rows: &[EpisodeRow]) -> Result<String, Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut put = |cells: &[String]| {
        w.write_record(cells)
            .map_err(|e| Error::Internal(format!("CSV: {e}")))
    };
    put(&header())?;
    for r in rows {
        put(&r.cells())?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Internal(format!("CSV: {e}")))?;
    String::from_utf8(bytes).map_err(|e| Error::Internal(e.to_string()))
}

/// The rows of an episode table's text. A last row cut short (the
/// campaign was killed while writing it) is dropped; any other row that
/// does not parse is an error naming its line.
pub fn parse(text: &str, origin: &str) -> Result<Vec<EpisodeRow>, Error> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut records = r.records();
    let bad = |line: usize, what: &str| Error::Parse {
        origin: origin.to_string(),
        message: format!("line {line}: {what}"),
    };
    let first: Vec<String> = match records.next() {
        Some(Ok(h)) => h.iter().map(String::from).collect(),
        _ => return Err(bad(1, "no header")),
    };
    if first != header() {
        return Err(bad(
            1,
            "not the header of an rdv episode table (of this version)",
        ));
    }
    let complete = text.ends_with('\n');
    let mut rows = Vec::new();
    let all: Vec<_> = records.collect();
    let last = all.len();
    for (i, rec) in all.into_iter().enumerate() {
        let cells: Option<Vec<String>> = rec.ok().map(|r| r.iter().map(String::from).collect());
        match cells.as_deref().and_then(EpisodeRow::from_cells) {
            Some(row) => rows.push(row),
            None if i + 1 == last && !complete => {}
            None => return Err(bad(i + 2, "a row that does not parse")),
        }
    }
    Ok(rows)
}

impl Table {
    /// A new table at `path` with its header (replacing any file there).
    pub fn create(path: &Path) -> Result<Self, Error> {
        write_atomic(path, to_csv(&[])?.as_bytes())?;
        Self::append_to(path)
    }

    /// The rows already at `path` (a campaign being resumed), the file
    /// rewritten without a cut-short last row, and the table to append to.
    pub fn resume(path: &Path) -> Result<(Vec<EpisodeRow>, Self), Error> {
        let text = crate::files::read_table(path)?;
        let rows = parse(&text, &path.display().to_string())?;
        write_atomic(path, to_csv(&rows)?.as_bytes())?;
        Ok((rows, Self::append_to(path)?))
    }

    fn append_to(path: &Path) -> Result<Self, Error> {
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| io(path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            writer: csv::Writer::from_writer(file),
        })
    }

    /// Appends one row, flushed to the file (the writer's buffer holds
    /// the row alone, so it goes out in one write).
    pub fn push(&mut self, row: &EpisodeRow) -> Result<(), Error> {
        self.writer
            .write_record(row.cells())
            .and_then(|()| Ok(self.writer.flush()?))
            .map_err(|e| io(&self.path, e))
    }

    /// Rewrites the table with `rows` in episode order (the completed
    /// campaign's file).
    pub fn finish(self, rows: &mut [EpisodeRow]) -> Result<(), Error> {
        rows.sort_by_key(|r| r.episode);
        write_atomic(&self.path, to_csv(rows)?.as_bytes())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::campaign::dispersions::KEYS;
    use crate::campaign::episode::Outcome;
    use rdv_core::constraints::NC;

    fn row(episode: u64, touchdown: bool) -> EpisodeRow {
        EpisodeRow {
            episode,
            seed: u64::MAX - episode,
            outcome: if touchdown {
                Outcome::Landed
            } else {
                Outcome::Aborted
            },
            reason: if touchdown {
                String::new()
            } else {
                "a reason, with \"quotes\"".into()
            },
            values: (0..KEYS.len()).map(|i| 0.1 * i as f64 + 1e-17).collect(),
            touchdown: touchdown.then_some([61.25, 0.1, -0.2, 0.3, -1.0 / 3.0, 0.5]),
            go_around_s: (!touchdown).then_some(72.0),
            first_plan: ("converged".into(), 12),
            worst_violation: (0..NC).map(|i| i as f64 / 7.0).collect(),
            replans: [111, 1, 0],
            replan_time_s: [0.0114, 0.0289],
            wall_time_s: 2.03,
        }
    }

    #[test]
    fn rows_read_back_to_the_last_bit() {
        let rows = vec![row(0, true), row(1, false)];
        let text = to_csv(&rows).expect("csv");
        assert_eq!(parse(&text, "t").expect("parses"), rows);
    }

    #[test]
    fn a_cut_last_row_is_dropped_and_a_bad_one_named() {
        let text = to_csv(&[row(0, true), row(1, false)]).expect("csv");
        let cut = &text[..text.len() - 9];
        assert_eq!(parse(cut, "t").expect("parses"), vec![row(0, true)]);
        let lines: Vec<&str> = text.lines().collect();
        let bad = format!("{}\n{}\n{}\n", lines[0], &lines[1][..20], lines[2]);
        let e = parse(&bad, "t").expect_err("refused").to_string();
        assert!(e.contains("line 2"), "{e}");
        assert!(parse("a,b\n", "t").is_err(), "another file's header");
    }
}
