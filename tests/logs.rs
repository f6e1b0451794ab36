//! Every log is verified before it is used (issue 23): `rdv inspect
//! --verify`, `rdv certify` and the readers refuse, with exit 2 and the
//! first defect named, a log whose CRCs, indexes, statistics, summary,
//! attachments, message counts or states do not hold; a log that is whole
//! passes. The damaged logs are made from a real one: bytes flipped, cut
//! or overwritten, or its records written again without some of them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::run;
use rdv_cli::log::container::{Container, LoggedMessage};
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

/// A solve's log (coarse grid, so small), its bytes and its container.
fn solved(dir: &Path, name: &str, extra: &[&str]) -> (Vec<u8>, Container) {
    let mut args = vec!["solve", "--dt", "1", "--quiet", "--out", name];
    args.extend_from_slice(extra);
    let (code, _, err) = run(dir, &args);
    assert!(code == 0 || code == 3, "{err}");
    let bytes = std::fs::read(dir.join(name)).unwrap();
    let c = Container::parse(&bytes).unwrap();
    (bytes, c)
}

/// A message's new bytes in a rewrite, or `None` to leave it out.
type Keep = fn(usize, &LoggedMessage) -> Option<Vec<u8>>;

/// What a rewrite changes.
#[derive(Default)]
struct Edit {
    /// Leave the attachments out.
    no_attachments: bool,
    /// Leave the metadata out.
    no_metadata: bool,
    /// Each message's new bytes, or `None` to leave it out.
    message: Option<Keep>,
    /// The run summary's JSON, changed.
    summary: Option<fn(&mut serde_json::Value)>,
    /// Write no CRCs (zero: "not available", which readers accept).
    no_crcs: bool,
}

/// The container's records written again as an MCAP file, with `edit`.
fn rewrite(c: &Container, edit: &Edit) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .calculate_chunk_crcs(!edit.no_crcs)
        .calculate_data_section_crc(!edit.no_crcs)
        .calculate_summary_section_crc(!edit.no_crcs)
        .calculate_attachment_crcs(!edit.no_crcs)
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let mut channels = BTreeMap::new();
    for topic in c.counts().keys() {
        let schema = c.schemas.get(topic).cloned().unwrap_or_default();
        let s = w.add_schema(&schema, "jsonschema", b"{}").unwrap();
        let id = w.add_channel(s, topic, "json", &BTreeMap::new()).unwrap();
        channels.insert(topic.clone(), id);
    }
    for (i, m) in c.messages.iter().enumerate() {
        let data = match edit.message {
            Some(f) => f(i, m),
            None => Some(m.data.clone()),
        };
        let Some(data) = data else { continue };
        let header = mcap::records::MessageHeader {
            channel_id: channels[&m.topic],
            sequence: 0,
            log_time: m.log_time,
            publish_time: m.log_time,
        };
        w.write_to_known_channel(&header, &data).unwrap();
    }
    if !edit.no_metadata {
        for (name, pairs) in &c.metadata {
            let mut pairs = pairs.clone();
            if let (Some(f), Some(text)) = (edit.summary, pairs.get_mut("summary")) {
                let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
                f(&mut v);
                *text = v.to_string();
            }
            let md = mcap::records::Metadata {
                name: name.clone(),
                metadata: pairs,
            };
            w.write_metadata(&md).unwrap();
        }
    }
    if !edit.no_attachments {
        for (name, data) in &c.attachments {
            w.attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: name.clone(),
                media_type: "application/toml".into(),
                data: std::borrow::Cow::Borrowed(data),
            })
            .unwrap();
        }
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// `rdv inspect --verify` on `bytes`: exit 2 and an error that contains
/// `defect`; `certify` refuses it the same way.
fn refused(dir: &Path, bytes: &[u8], defect: &str) {
    let path = dir.join("damaged.mcap");
    std::fs::write(&path, bytes).unwrap();
    for args in [
        vec!["inspect", "--verify", "damaged.mcap"],
        vec!["certify", "damaged.mcap"],
    ] {
        let (code, out, err) = run(dir, &args);
        assert_eq!(code, 2, "{args:?} on a log with {defect:?}: {out}{err}");
        assert!(
            err.contains("damaged.mcap: not a valid rdv MCAP log: "),
            "{err}"
        );
        assert!(err.contains(defect), "{args:?}: wanted {defect:?} in {err}");
        assert!(out.is_empty(), "{out}");
    }
}

#[test]
fn a_whole_log_and_its_faithful_rewrite_pass_verification() {
    let dir = tempfile::tempdir().unwrap();
    let (_, c) = solved(dir.path(), "a.mcap", &[]);
    let (code, out, err) = run(dir.path(), &["inspect", "--verify", "a.mcap"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("verdict    valid: a solve's log"), "{out}");
    assert_eq!(out.matches("\nverified   ").count(), 4, "{out}");
    // the rewrite used for the damaged variants is itself a valid log
    std::fs::write(dir.path().join("b.mcap"), rewrite(&c, &Edit::default())).unwrap();
    let (code, _, err) = run(dir.path(), &["inspect", "--verify", "b.mcap"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn damaged_bytes_are_named_by_the_check_they_fail() {
    let dir = tempfile::tempdir().unwrap();
    let (bytes, _) = solved(dir.path(), "a.mcap", &[]);
    let n = bytes.len();
    let flip = |at: usize| {
        let mut b = bytes.clone();
        b[at] ^= 0x10;
        b
    };
    // the header record's length, then its library name "rdv" (the data
    // section, outside any chunk)
    refused(
        dir.path(),
        &flip(12),
        "the record at byte 8 overruns the file",
    );
    assert_eq!(&bytes[25..28], b"rdv");
    refused(dir.path(), &flip(26), "CRC");
    // inside the first chunk
    refused(dir.path(), &flip(n / 4), "CRC");
    // the footer's summary CRC (the 4 bytes before the end magic)
    refused(dir.path(), &flip(n - 10), "Summary section CRC failed");
    refused(dir.path(), &bytes[..n / 2], "overruns the file");
    refused(dir.path(), &bytes[..n - 8], "");
    let mut longer = bytes.clone();
    longer.extend_from_slice(b"trailing bytes");
    refused(dir.path(), &longer, "");
    refused(dir.path(), b"not an mcap file at all", "");
}

/// The offset of the first top-level record with opcode `opcode`.
fn first_record(bytes: &[u8], opcode: u8) -> usize {
    let mut at = 8;
    loop {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        if bytes[at] == opcode {
            return at;
        }
        at += 9 + len;
    }
}

#[test]
fn a_length_claimed_beyond_its_record_is_refused_without_allocating_it() {
    // the mcap crate reserves a string's claimed length before reading it:
    // a metadata record claiming a 4 GiB name, in a log without CRCs (so
    // nothing stops the parse earlier), under a 1.5 GB address-space limit
    let dir = tempfile::tempdir().unwrap();
    let (_, c) = solved(dir.path(), "a.mcap", &[]);
    let edit = Edit {
        no_crcs: true,
        ..Edit::default()
    };
    let mut bytes = rewrite(&c, &edit);
    let at = first_record(&bytes, 0x0c) + 9;
    bytes[at..at + 4].copy_from_slice(&0xffff_ff00u32.to_le_bytes());
    std::fs::write(dir.path().join("claim.mcap"), &bytes).unwrap();
    let rdv = assert_cmd::cargo::cargo_bin("rdv");
    let script = format!(
        "ulimit -v 1500000; exec {} inspect --verify claim.mcap",
        rdv.display()
    );
    let out = std::process::Command::new("sh")
        .args(["-c", &script])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("a record (opcode 0x0c) whose fields overrun it"),
        "{err}"
    );
}

#[test]
fn two_writers_interleaved_give_a_log_that_is_refused() {
    // the failure two runs sharing one temporary file produced: the
    // shorter log's bytes over the start of the longer one's
    let dir = tempfile::tempdir().unwrap();
    let (short, _) = solved(dir.path(), "short.mcap", &["--max-iter", "2"]);
    let (long, _) = solved(dir.path(), "long.mcap", &[]);
    assert_ne!(short.len(), long.len());
    let (a, b) = if short.len() < long.len() {
        (short, long)
    } else {
        (long, short)
    };
    let mut mixed = b.clone();
    mixed[..a.len()].copy_from_slice(&a);
    refused(dir.path(), &mixed, "");
}

#[test]
fn missing_parts_and_wrong_counts_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let (_, c) = solved(dir.path(), "a.mcap", &[]);
    let no_attachment = Edit {
        no_attachments: true,
        ..Edit::default()
    };
    refused(
        dir.path(),
        &rewrite(&c, &no_attachment),
        "no scenario.toml attachment",
    );
    let no_metadata = Edit {
        no_metadata: true,
        ..Edit::default()
    };
    refused(
        dir.path(),
        &rewrite(&c, &no_metadata),
        "no rdv.run, rdv.simulate or rdv.companion metadata",
    );
    let no_messages = Edit {
        message: Some(|_, _| None),
        ..Edit::default()
    };
    refused(
        dir.path(),
        &rewrite(&c, &no_messages),
        "0 messages on /rdv/state",
    );
    let half_states = Edit {
        message: Some(|i, m| (m.topic != "/rdv/state" || i % 2 == 0).then(|| m.data.clone())),
        ..Edit::default()
    };
    refused(
        dir.path(),
        &rewrite(&c, &half_states),
        "on /rdv/state, where the run summary calls for",
    );
    let fewer_knots = Edit {
        summary: Some(|v| v["knots"] = serde_json::json!(3)),
        ..Edit::default()
    };
    refused(
        dir.path(),
        &rewrite(&c, &fewer_knots),
        "where the run summary calls for 3 (one per knot)",
    );
    let bad_summary = Edit {
        summary: Some(|v| v["kaggr"] = serde_json::json!("half")),
        ..Edit::default()
    };
    refused(dir.path(), &rewrite(&c, &bad_summary), "the run summary: ");
    let bad_state = Edit {
        message: Some(|_, m| {
            Some(if m.topic == "/rdv/state" {
                b"{}".to_vec()
            } else {
                m.data.clone()
            })
        }),
        ..Edit::default()
    };
    refused(
        dir.path(),
        &rewrite(&c, &bad_state),
        "/rdv/state message 0: ",
    );
}

/// Every `/rdv/state` message with `e_x` set to null (a NaN state).
fn null_states(_: usize, m: &LoggedMessage) -> Option<Vec<u8>> {
    if m.topic != "/rdv/state" {
        return Some(m.data.clone());
    }
    let mut v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
    v["e_x"] = serde_json::Value::Null;
    Some(v.to_string().into_bytes())
}

#[test]
fn non_finite_states_pass_only_in_a_run_that_says_it_failed() {
    let dir = tempfile::tempdir().unwrap();
    let (_, c) = solved(dir.path(), "a.mcap", &[]);
    let claims_converged = Edit {
        message: Some(null_states),
        ..Edit::default()
    };
    refused(
        dir.path(),
        &rewrite(&c, &claims_converged),
        "has a non-finite value, but the run summary says converged",
    );
    let says_failed = Edit {
        message: Some(null_states),
        summary: Some(|v| {
            v["converged"] = serde_json::json!(false);
            v["status"] = serde_json::json!("numerical_failure");
        }),
        ..Edit::default()
    };
    std::fs::write(dir.path().join("f.mcap"), rewrite(&c, &says_failed)).unwrap();
    let (code, out, err) = run(dir.path(), &["inspect", "--verify", "f.mcap"]);
    assert_eq!(code, 0, "{out}{err}");
}

#[test]
fn a_simulation_log_is_checked_against_its_own_summary() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["simulate", "--turbulence", "none", "--out", "s.mcap"];
    let (code, _, err) = run(dir.path(), &args);
    assert!(code == 0 || code == 3, "{err}");
    let (code, out, err) = run(dir.path(), &["inspect", "--verify", "s.mcap"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.starts_with("verdict    valid: a simulated flight's log"),
        "{out}"
    );
    let c = Container::parse(&std::fs::read(dir.path().join("s.mcap")).unwrap()).unwrap();
    let fewer_replans = Edit {
        message: Some(|i, m| (m.topic != "/replan" || i % 2 == 0).then(|| m.data.clone())),
        ..Edit::default()
    };
    let path = dir.path().join("damaged.mcap");
    std::fs::write(&path, rewrite(&c, &fewer_replans)).unwrap();
    let (code, _, err) = run(dir.path(), &["inspect", "--verify", "damaged.mcap"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("on /replan, where"), "{err}");
    // certify needs a solve's log and says so
    let (code, _, err) = run(dir.path(), &["certify", "s.mcap"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("a simulated flight's log, not a solve's"),
        "{err}"
    );
}

/// The first 3 s of messages (a small log for the fuzz corpus).
fn first_few(_: usize, m: &LoggedMessage) -> Option<Vec<u8>> {
    (m.log_time < 3_000_000_000).then(|| m.data.clone())
}

/// The first 0.2 s of a flight's messages, without the plans' scenes.
fn first_moments(_: usize, m: &LoggedMessage) -> Option<Vec<u8>> {
    (m.log_time < 200_000_000 && m.topic != "/plan").then(|| m.data.clone())
}

/// Writes the seed corpus of the `log` fuzz target (fuzz/corpus/log):
/// small solve and simulation logs with and without CRCs (a fuzzer's
/// mutations of a log with CRCs stop at the first CRC; without, they
/// reach the parsers behind it). Run by hand:
/// `cargo test --release -p rdv-cli --test logs -- --ignored`.
#[test]
#[ignore]
fn write_the_log_fuzz_corpus() {
    let dir = tempfile::tempdir().unwrap();
    let (_, solve) = solved(dir.path(), "a.mcap", &[]);
    let args = ["simulate", "--turbulence", "none", "--out", "s.mcap"];
    run(dir.path(), &args);
    let sim = Container::parse(&std::fs::read(dir.path().join("s.mcap")).unwrap()).unwrap();
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/log");
    std::fs::create_dir_all(&out).unwrap();
    let cut: [(_, _, Keep); 2] = [
        ("solve", &solve, first_few),
        ("simulation", &sim, first_moments),
    ];
    for (name, c, keep) in cut {
        for no_crcs in [false, true] {
            let edit = Edit {
                message: Some(keep),
                no_crcs,
                ..Edit::default()
            };
            let file = format!("{name}{}.mcap", if no_crcs { "-no-crc" } else { "" });
            std::fs::write(out.join(file), rewrite(c, &edit)).unwrap();
        }
    }
}
