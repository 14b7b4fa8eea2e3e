//! The journal's tests: encoding round trips, refusals, the plan's arrays beside it, fingerprints.

use super::*;
use crate::source::hash::{combine_digests, content_hash, content_hash_of, ShareHasher};

fn params() -> JobParams {
    JobParams {
        input: "a.las".into(),
        axis: "z".into(),
        thickness: Some(1.0),
        slices: None,
        range: None,
        adaptive: false,
        formats: vec![OutputFormat::Jsonl],
        extract: "{}".into(),
        output: "{}".into(),
        carry: "{}".into(),
    }
}

#[test]
fn save_load_round_trip_and_changes() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.bin");
    std::fs::write(&input, vec![7u8; 200_000]).unwrap();
    let fp = Fingerprint::of(&input).unwrap();
    let j = Journal {
        version: VERSION,
        fingerprint: fp.clone(),
        params: params(),
        plan: Some(Plan {
            normal: [0.0, 0.0, 1.0],
            edges: SliceArray::from_vec(vec![0.0, 1.0, 2.0]),
            uniform: Some((0.0, 1.0, 0)),
            counts: SliceArray::from_vec(vec![3, 4]),
            clamp: true,
            outside: 0,
            skipped_nonfinite: 2,
            thickness_note: "given".into(),
            extent_from: "header".into(),
            warnings: Vec::new(),
        }),
        written: 1,
        sinks: vec![SinkState {
            bytes: 12,
            state: vec![1, 2],
        }],
        totals: Totals::default(),
        carry_state: Vec::new(),
        finished: false,
        outputs: vec![OutputHash {
            name: "curves.jsonl".into(),
            len: 12,
            hash: 7,
        }],
    };
    let p = dir.path().join("journal.bin");
    assert_eq!(Journal::load(&p).unwrap(), None);
    if let Some(plan) = &j.plan {
        plan.save_arrays(dir.path()).unwrap();
    }
    j.save(&p).unwrap();
    assert_eq!(Journal::load(&p).unwrap(), Some(j.clone()));
    assert!(!dir.path().join("journal.bin.tmp").exists());
    // a plan file that is not the one the journal recorded is refused
    let counts = dir.path().join(PLAN_COUNTS_FILE);
    let good = std::fs::read(&counts).unwrap();
    let mut bad = good.clone();
    bad[0] ^= 1;
    std::fs::write(&counts, &bad).unwrap();
    let e = Journal::load(&p).err().unwrap().to_string();
    assert!(e.contains("digest differs") && e.contains("--force"), "{e}");
    std::fs::write(&counts, &good[..8]).unwrap();
    assert!(Journal::load(&p).is_err());
    // a missing one says what to do, as a damaged one does
    std::fs::remove_file(&counts).unwrap();
    let e = Journal::load(&p).err().unwrap().to_string();
    assert!(e.contains(PLAN_COUNTS_FILE) && e.contains("--force"), "{e}");
    std::fs::write(&counts, &good).unwrap();
    assert_eq!(Journal::load(&p).unwrap(), Some(j.clone()));

    // the whole-file hash does not depend on the thread count, and sees
    // a change in the middle that the head/tail hash does not
    let big: Vec<u8> = (0..9_000_000u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 24) as u8)
        .collect();
    let h1 = content_hash_of(&big, 1);
    assert_eq!(h1, content_hash_of(&big, 3));
    let mut changed = big.clone();
    changed[4_500_000] ^= 1;
    assert_ne!(h1, content_hash_of(&changed, 2));
    assert_ne!(h1, content_hash_of(&big[..8_999_999], 1));
    // pass 1's threads hash their shares a little at a time: same hash
    for parts in [1, 2, 3, 7] {
        let mut digests = Vec::new();
        for p in 0..parts {
            let mut sh = ShareHasher::new(&big, p, parts);
            for k in 0..13 {
                sh.advance(k as f64 / 11.0);
            }
            digests.extend(sh.finish());
        }
        assert_eq!(
            combine_digests(big.len() as u64, digests),
            h1,
            "{parts} parts"
        );
    }
    assert_eq!(content_hash_of(&[], 2), combine_digests(0, []));
    // read from the file block by block: the same hash
    let big_file = dir.path().join("big.bin");
    std::fs::write(&big_file, &big).unwrap();
    for threads in [1, 2, 5] {
        assert_eq!(content_hash(&big_file, threads).unwrap(), h1);
    }
    std::fs::write(&big_file, []).unwrap();
    assert_eq!(content_hash(&big_file, 2).unwrap(), combine_digests(0, []));

    // a change in the tail of the file changes the hash
    let mut bytes = std::fs::read(&input).unwrap();
    bytes[199_999] = 8;
    std::fs::write(&input, &bytes).unwrap();
    let fp2 = Fingerprint::of(&input).unwrap();
    assert!(fp2.changes(&fp).iter().any(|c| c.contains("content")));

    let mut q = params();
    q.thickness = Some(0.5);
    let c = q.changes(&params());
    assert_eq!(c, vec!["--thickness changed: 1 → 0.5".to_string()]);

    // a journal of another version is refused by name, not misread
    let mut old = bincode::encode_to_vec(2u32, bincode::config::standard()).unwrap();
    old.extend_from_slice(&[0u8; 64]);
    std::fs::write(&p, &old).unwrap();
    let e = Journal::load(&p).err().unwrap().to_string();
    assert!(
        e.contains("older version of xsect") && e.contains("journal version 2"),
        "{e}"
    );
    assert!(e.contains("--force"), "{e}");

    std::fs::write(&p, b"garbage").unwrap();
    let e = Journal::load(&p).err().unwrap().to_string();
    assert!(e.contains("--force"), "{e}");
}
