//! Every writer, interrupted after any slice (with torn, unflushed writes
//! after its checkpoint) and resumed from its `SinkState`, produces files
//! byte-identical to an uninterrupted run. Plus the IGES fixed-column layout.

mod common;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use common::*;
use glam::{DVec2, DVec3};
use xsect::output::{create, OutputFormat, OutputOptions, SinkState};
use xsect::record::SliceRecord;

fn scene() -> Vec<(SliceRecord, Vec<DVec2>)> {
    let mut s = plate_scene(7, DVec3::new(1000.0, -200.0, 5.0));
    // an empty slice and a failed one in the middle
    let mut empty = s[3].0.clone();
    empty.loops.clear();
    empty.slice = 7;
    let mut failed = empty.clone();
    failed.slice = 8;
    failed.error = Some("too few points".into());
    s.push((empty, Vec::new()));
    s.push((failed, vec![DVec2::new(1.0, 2.0)]));
    let mut o = oblique_scene(3);
    for (i, (r, _)) in o.iter_mut().enumerate() {
        r.slice = 9 + i as u64;
    }
    s.extend(o);
    s
}

/// Every file under `dir`, by relative name (spools and temporaries included,
/// so leftovers would show up as differences).
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let name = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(name, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn options() -> OutputOptions {
    OutputOptions {
        units: "mm".into(),
        feature_polylines: true,
    }
}

#[test]
fn resumed_outputs_are_byte_identical() {
    let s = scene();
    for format in OutputFormat::ALL {
        let full = tempfile::tempdir().unwrap();
        write_all(format, full.path(), &options(), &s);
        let want = snapshot(full.path());
        assert!(!want.is_empty());
        for stop in 0..s.len() {
            let dir = tempfile::tempdir().unwrap();
            let mut sink = create(format, dir.path(), &options(), None).unwrap();
            let mut state = SinkState::default();
            for (i, (r, p)) in s.iter().enumerate() {
                sink.write_slice(r, p).unwrap();
                if i <= stop {
                    state = sink.checkpoint().unwrap();
                }
                if i == stop + 2 {
                    break;
                }
            }
            // the crash: unflushed data is lost, torn bytes follow the checkpoint
            drop(sink);
            if format == OutputFormat::Svg {
                // a torn file of a slice after the checkpoint
                if let Some((r, _)) = s.get(stop + 1) {
                    let name = xsect::output::svg::slice_file_name(r.slice);
                    std::fs::write(dir.path().join("svg").join(name), b"<svg torn").unwrap();
                }
            }
            for (name, _) in snapshot(dir.path()) {
                if format == OutputFormat::Svg {
                    break;
                }
                let mut f = std::fs::OpenOptions::new()
                    .append(true)
                    .open(dir.path().join(name))
                    .unwrap();
                f.write_all(b"torn write \x00\xff").unwrap();
            }
            // the journal stores the state with bincode; round-trip it
            let bytes = bincode::encode_to_vec(&state, bincode::config::standard()).unwrap();
            let (state, _): (SinkState, _) =
                bincode::decode_from_slice(&bytes, bincode::config::standard()).unwrap();
            let mut sink = create(format, dir.path(), &options(), Some(&state)).unwrap();
            for (r, p) in &s[stop + 1..] {
                sink.write_slice(r, p).unwrap();
                sink.checkpoint().unwrap();
            }
            sink.finish().unwrap();
            let got = snapshot(dir.path());
            assert_eq!(
                got.keys().collect::<Vec<_>>(),
                want.keys().collect::<Vec<_>>(),
                "{format:?} stop {stop}: files"
            );
            for (name, bytes) in &want {
                assert!(
                    &got[name] == bytes,
                    "{format:?} resumed after slice {stop}: {name} differs"
                );
            }
        }
    }
}

#[test]
fn a_crash_after_finish_but_before_the_journal_resumes_identically() {
    // finish() has run (spools assembled and removed), but the run did not
    // record that it was done: resuming from the last checkpoint must work
    let s = scene();
    for format in OutputFormat::ALL {
        let full = tempfile::tempdir().unwrap();
        write_all(format, full.path(), &options(), &s);
        let want = snapshot(full.path());
        let dir = tempfile::tempdir().unwrap();
        let mut sink = create(format, dir.path(), &options(), None).unwrap();
        let mut state = SinkState::default();
        for (r, p) in &s {
            sink.write_slice(r, p).unwrap();
            state = sink.checkpoint().unwrap();
        }
        sink.finish().unwrap();
        drop(sink);
        let mut sink = create(format, dir.path(), &options(), Some(&state)).unwrap();
        sink.finish().unwrap();
        let got = snapshot(dir.path());
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            want.keys().collect::<Vec<_>>(),
            "{format:?}"
        );
        for (name, bytes) in &want {
            assert!(&got[name] == bytes, "{format:?}: {name} differs");
        }
    }
}

#[test]
fn writer_state_stays_small_however_many_slices() {
    // the resume state is counters only: it does not grow with the slices
    let base = plate_scene(2, DVec3::ZERO);
    for format in OutputFormat::ALL {
        let dir = tempfile::tempdir().unwrap();
        let mut sink = create(format, dir.path(), &options(), None).unwrap();
        let mut sizes = Vec::new();
        for i in 0..1200u64 {
            let (mut r, p) = base[(i % 2) as usize].clone();
            r.slice = i;
            sink.write_slice(&r, if i % 100 == 0 { &p } else { &[] })
                .unwrap();
            if i == 1 || i == 1199 {
                sizes.push(sink.checkpoint().unwrap().state.len());
            }
        }
        sink.finish().unwrap();
        assert!(sizes[1] <= 64, "{format:?}: state of {} bytes", sizes[1]);
        assert!(sizes[1] <= sizes[0] + 8, "{format:?}: state grew {sizes:?}");
    }
}

#[test]
fn resuming_from_a_shortened_file_is_refused_clearly() {
    let s = scene();
    let dir = tempfile::tempdir().unwrap();
    let mut sink = create(OutputFormat::Step, dir.path(), &options(), None).unwrap();
    sink.write_slice(&s[0].0, &s[0].1).unwrap();
    let state = sink.checkpoint().unwrap();
    drop(sink);
    let path = dir.path().join("curves.step.part");
    let f = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
    f.set_len(state.bytes / 2).unwrap();
    let err = create(OutputFormat::Step, dir.path(), &options(), Some(&state))
        .err()
        .expect("refused");
    let msg = err.to_string();
    assert!(
        msg.contains("curves.step") && msg.contains("--force"),
        "{msg}"
    );
    // and a state that is not ours
    let bad = SinkState {
        bytes: 0,
        state: vec![0xff; 3],
    };
    let msg = create(OutputFormat::Dxf, dir.path(), &options(), Some(&bad))
        .err()
        .expect("refused")
        .to_string();
    assert!(
        msg.contains("checkpoint") && msg.contains("--force"),
        "{msg}"
    );
}

#[test]
fn iges_is_80_column_with_consistent_pointers() {
    let s = scene();
    let dir = tempfile::tempdir().unwrap();
    let path = write_all(OutputFormat::Iges, dir.path(), &options(), &s);
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut counts = BTreeMap::new();
    let mut order = String::new();
    for l in &lines {
        assert_eq!(l.len(), 80, "{l:?}");
        let letter = l.as_bytes()[72] as char;
        let seq: usize = l[73..].trim().parse().unwrap();
        let c = counts.entry(letter).or_insert(0usize);
        *c += 1;
        assert_eq!(seq, *c, "sequence of {letter}");
        if !order.ends_with(letter) {
            order.push(letter);
        }
    }
    assert_eq!(order, "SGDPT");
    let d: Vec<&str> = lines
        .iter()
        .filter(|l| &l[72..73] == "D")
        .copied()
        .collect();
    let p: Vec<&str> = lines
        .iter()
        .filter(|l| &l[72..73] == "P")
        .copied()
        .collect();
    let loops: usize = s.iter().map(|(r, _)| r.loops.len()).sum();
    assert_eq!(d.len(), 2 * loops);
    // T section counts
    let t = lines.last().unwrap();
    assert_eq!(
        &t[..32],
        format!(
            "S{:>7}G{:>7}D{:>7}P{:>7}",
            counts[&'S'], counts[&'G'], counts[&'D'], counts[&'P']
        )
    );
    // each directory entry points at its parameter lines, which point back
    for (e, pair) in d.chunks(2).enumerate() {
        let field = |l: &str, i: usize| l[i * 8..i * 8 + 8].trim().to_string();
        assert_eq!(field(pair[0], 0), "126");
        let start: usize = field(pair[0], 1).parse().unwrap();
        let n: usize = field(pair[1], 3).parse().unwrap();
        let de = 2 * e + 1;
        for k in start..start + n {
            let back: usize = p[k - 1][65..72].trim().parse().unwrap();
            assert_eq!(back, de, "P line {k} points back to DE {de}");
        }
        let params: String = p[start - 1..start - 1 + n]
            .iter()
            .map(|l| l[..64].trim_end())
            .collect();
        assert!(params.starts_with("126,") && params.ends_with(';'));
    }
}
