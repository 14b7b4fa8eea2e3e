//! `kill -9` at random moments, then `--resume`: every output must be
//! byte-identical to an uninterrupted run. Runs the built `xsect` binary.
//!
//! Bounded for CI: about 10 kill/resume rounds on a 150k-point shuffled
//! cloud (with a small --memory so the spill path is exercised too).
//! `XSECT_KILL_ROUNDS` and `XSECT_KILL_SEED` change the rounds and the seed.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use glam::DVec3;
use xsect::source::cache::write_raw_points;

fn cloud(n: usize) -> Vec<DVec3> {
    // a tube with a few features and a bore (r = 22) that an occluder hides
    // in part for z in 62..70 and wholly for z in 70..85 (so the hole
    // continuation's state crosses checkpoints), in shuffled order
    common::waisted_tube(n)
        .into_iter()
        .enumerate()
        .filter_map(|(i, p)| {
            if i % 3 != 0 {
                return Some(p);
            }
            // every third point moves onto the bore, unless hidden
            let a = p.y.atan2(p.x) + std::f64::consts::PI; // 0..2π
            let hidden = (p.z > 70.0 && p.z < 85.0)
                || (p.z > 62.0 && p.z <= 70.0 && a < (p.z - 62.0) / 8.0 * 6.0);
            (!hidden).then(|| DVec3::new(22.0 * a.cos(), 22.0 * a.sin(), p.z))
        })
        .collect()
}

fn xsect(input: &Path, out: &Path, resume: bool) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xsect"));
    c.arg("run")
        .arg(input)
        .args(["--axis", "z", "--thickness", "0.5", "-o"])
        .arg(out)
        .args([
            "--formats",
            "jsonl",
            "--progress",
            "never",
            "--memory",
            "3MiB",
            "--threads",
            "2",
        ])
        .env("XSECT_CHECKPOINT_MS", "15")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if resume {
        c.arg("--resume");
    }
    c
}

fn outputs(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("curves.jsonl")).unwrap_or_default()
}

#[test]
fn kill_at_random_moments_then_resume_gives_identical_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("tube.pts");
    write_raw_points(&input, &cloud(150_000)).unwrap();

    let reference = dir.path().join("ref");
    let t = Instant::now();
    let o = xsect(&input, &reference, false).output().unwrap();
    let full = t.elapsed();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want = outputs(&reference);
    assert_eq!(want.iter().filter(|&&b| b == b'\n').count(), 200);
    // real curves, so resuming must reproduce the geometry's output exactly
    assert!(String::from_utf8_lossy(&want).contains("\"control_points\""));
    // and holes carried across the occluder, so its state is resumed too
    assert!(String::from_utf8_lossy(&want).contains("\"carried\""));

    let rounds: u64 = std::env::var("XSECT_KILL_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10);
    let seed: u64 = std::env::var("XSECT_KILL_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64)
                | 1
        });
    println!("uninterrupted run: {full:?}; seed {seed} (XSECT_KILL_SEED to replay)");
    let mut s = seed;
    let mut rnd = move |max: Duration| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        max.mul_f64((s % 10_000) as f64 / 10_000.0)
    };
    let budget = Instant::now();
    let mut killed_midway = 0;
    for round in 0..rounds {
        if budget.elapsed() > Duration::from_secs(90) {
            println!("stopping after {round} rounds (time bound)");
            break;
        }
        let out = dir.path().join(format!("run{round}"));
        // one to three kills, each at a random moment of a (resumed) run
        let kills = 1 + round % 3;
        for k in 0..kills {
            let mut child = xsect(&input, &out, k > 0).spawn().unwrap();
            std::thread::sleep(rnd(full.mul_f64(1.1)));
            let finished_before_kill = child.try_wait().unwrap().is_some();
            let _ = child.kill(); // SIGKILL
            let st = child.wait().unwrap();
            if !finished_before_kill && !st.success() {
                killed_midway += 1;
            }
        }
        let o = xsect(&input, &out, true).output().unwrap();
        assert!(
            o.status.success(),
            "round {round}: resume failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let got = outputs(&out);
        assert!(
            got == want,
            "round {round} (seed {seed}): resumed output differs ({} vs {} bytes)",
            got.len(),
            want.len()
        );
    }
    println!("{killed_midway} kills landed while the run was going");
    assert!(
        killed_midway > 0,
        "no kill interrupted a run; the test proved nothing"
    );
}
