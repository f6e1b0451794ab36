//! `rdv companion` from the outside, without a vehicle (docs/companion.md):
//! bad flags are refused naming the flag, and with no telemetry it sends
//! only its heartbeat and what it waits for, as MAVLink 2 frames read here
//! byte by byte (not through rust-mavlink), and stops cleanly on SIGTERM
//! with a valid log. The flights themselves are tested against a pymavlink
//! emulator (tests/python/test_companion.py).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::net::UdpSocket;
use std::time::{Duration, Instant};

fn rdv() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("rdv").unwrap()
}

/// Every bad flag exits 2 with an error naming it and its range.
#[test]
fn bad_flags_are_refused_by_name() {
    let cases: [(&[&str], &str); 5] = [
        (&["--rate", "5"], "--rate"),
        (&["--telemetry-timeout", "0"], "--telemetry-timeout"),
        (&["--uav-sysid", "3", "--ugv-sysid", "3"], "two system ids"),
        (&["--kaggr", "2"], "--kaggr"),
        (&["--rate", "nan"], "--rate"),
    ];
    for (args, named) in cases {
        let out = rdv()
            .args(["companion", "--mavlink", "udpout:127.0.0.1:9"])
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(named), "{args:?}: {err}");
    }
    let out = rdv()
        .args(["companion", "--mavlink", "carrier-pigeon:1"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--mavlink carrier-pigeon:1") && err.contains("udpin:"),
        "{err}"
    );
}

/// A MAVLink 2 frame: (system id, component id, message id, payload).
fn frame(bytes: &[u8]) -> Option<(u8, u8, u32, &[u8])> {
    if bytes.first() != Some(&0xFD) || bytes.len() < 12 {
        return None;
    }
    let len = usize::from(bytes[1]);
    let msgid = u32::from(bytes[7]) | u32::from(bytes[8]) << 8 | u32::from(bytes[9]) << 16;
    Some((bytes[5], bytes[6], msgid, bytes.get(10..10 + len)?))
}

/// With no vehicle: a heartbeat a second as an onboard controller
/// (system 1, component 191), `rdv: waiting: UAV telemetry`, no setpoint;
/// SIGTERM stops it with exit 0, `rdv: stopped` and a log `rdv inspect`
/// accepts.
#[test]
fn without_vehicles_it_only_waits_and_stops_cleanly() {
    let peer = UdpSocket::bind("127.0.0.1:0").unwrap();
    peer.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let port = peer.local_addr().unwrap().port();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("c.mcap");
    let bin = assert_cmd::cargo::cargo_bin("rdv");
    let child = std::process::Command::new(bin)
        .args([
            "companion",
            "--mavlink",
            &format!("udpout:127.0.0.1:{port}"),
        ])
        .arg("--log")
        .arg(&log)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let (mut heartbeats, mut texts, mut setpoints) = (Vec::new(), Vec::new(), 0);
    let mut buf = [0u8; 512];
    let mut companion = None;
    while start.elapsed() < Duration::from_millis(3500) {
        let Ok((n, from)) = peer.recv_from(&mut buf) else {
            continue;
        };
        companion = Some(from);
        let Some((sys, comp, id, payload)) = frame(&buf[..n]) else {
            panic!("not a MAVLink 2 frame: {:02x?}", &buf[..n]);
        };
        assert_eq!((sys, comp), (1, 191));
        match id {
            0 => {
                // HEARTBEAT: custom_mode u32, then type (18: onboard controller)
                assert_eq!(payload.get(4), Some(&18), "{payload:?}");
                heartbeats.push(start.elapsed().as_secs_f64());
            }
            253 => texts.push(
                String::from_utf8_lossy(&payload[1..])
                    .trim_end_matches('\0')
                    .to_string(),
            ),
            84 => setpoints += 1,
            other => panic!("unexpected message {other}"),
        }
    }
    assert!(
        heartbeats.len() >= 3 && heartbeats.len() <= 5,
        "{heartbeats:?}"
    );
    assert!(
        texts.iter().any(|t| t == "rdv: waiting: UAV telemetry"),
        "{texts:?}"
    );
    assert_eq!(setpoints, 0);
    // a MAVLink 1 and a MAVLink 2 heartbeat (systems 1 and 2, pymavlink's
    // frames) are read and stored
    let hb = std::fs::read(corpus("heartbeats_v1_v2.bin")).unwrap();
    peer.send_to(&hb, companion.unwrap()).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let status = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // the last words on the link
    let mut last = Vec::new();
    while let Ok(n) = peer.recv(&mut buf) {
        if let Some((_, _, 253, p)) = frame(&buf[..n]) {
            last.push(
                String::from_utf8_lossy(&p[1..])
                    .trim_end_matches('\0')
                    .to_string(),
            );
        }
    }
    assert_eq!(
        last.last().map(String::as_str),
        Some("rdv: stopped"),
        "{last:?}"
    );
    let inspected = rdv().arg("inspect").arg(&log).output().unwrap();
    let text = String::from_utf8_lossy(&inspected.stdout);
    assert!(inspected.status.success(), "{text}");
    assert!(text.contains("valid: a companion flight's log"), "{text}");
    assert!(text.contains("/companion/status"), "{text}");
    assert!(text.contains("\"accepted\": 2"), "{text}");
}

fn corpus(name: &str) -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus/mavlink")
        .join(name)
}

/// The counts of the telemetry after reading `name` of the fuzz corpus
/// (frames written by pymavlink) as the companion does.
fn read_corpus(name: &str) -> rdv_cli::companion::telemetry::Telemetry {
    use mavlink::dialects::common::MavMessage;
    let bytes = std::fs::read(corpus(name)).unwrap();
    let mut reader = mavlink::MavlinkReader::new(bytes.as_slice());
    let mut t = rdv_cli::companion::telemetry::Telemetry::new(1, 2);
    // as the companion's receiver: a parse error is counted, the end of
    // the bytes ends it
    for k in 0..=bytes.len() {
        match reader.read_any_message::<MavMessage>() {
            Ok((h, m)) => {
                t.receive(&h, &m, 0.01 * k as f64, 0.5);
            }
            Err(mavlink::error::MessageReadError::Parse(_)) => t.counters.parse_errors += 1,
            Err(mavlink::error::MessageReadError::Io(_)) => break,
        }
    }
    t
}

/// pymavlink's frames through rust-mavlink into the telemetry: a flight's
/// 20 messages stored, both protocol versions read, a stamp going back,
/// non-finite fields and another system dropped, and of a truncated frame,
/// noise and a whole frame, only the whole one (the 300 zero bytes after
/// it, as the next datagrams would bring, let the parser give up on a
/// false header inside the truncated frame: a parser at the end of its
/// bytes waits for the rest of a frame).
#[test]
fn pymavlink_frames_are_read_and_sorted() {
    let c = read_corpus("flight_v2.bin");
    assert_eq!(c.counters.accepted, 20, "{:?}", c.counters);
    let uav = c.uav.position.unwrap().value;
    assert_eq!(uav.position, [4.0, 2.0, -50.0]);
    assert!(c.uav.wind.is_some() && c.uav.attitude.is_some());
    assert_eq!(read_corpus("heartbeats_v1_v2.bin").counters.accepted, 2);
    let back = read_corpus("time_goes_back.bin").counters;
    assert_eq!((back.accepted, back.out_of_order), (1, 1));
    assert_eq!(read_corpus("non_finite.bin").counters.non_finite, 1);
    assert_eq!(read_corpus("other_system.bin").counters.other_system, 1);
    let noisy = read_corpus("truncated_and_noise.bin").counters;
    // (rust-mavlink resynchronises silently: no parse error reaches rdv)
    assert_eq!((noisy.accepted, noisy.parse_errors), (1, 0), "{noisy:?}");
}
