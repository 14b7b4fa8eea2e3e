//! Debugging aid: one slab through `extract_outline_slab`, loops dumped for
//! plotting.
//!
//! ```text
//! cargo run --release --example slab_slice -- IN.txt OUT.loops
//! ```
//!
//! `IN.txt` holds one point per line, `u v h` (in-plane coordinates and the
//! height above the mid-plane). Writes one loop per line (`hole closed u v
//! u v ...`, the spline sampled) and prints the notes.

use std::io::{BufRead, Write};

use glam::DVec2;
use xsect::geometry::{extract_outline_slab, ExtractParams};

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: slab_slice IN.txt OUT.loops");
        std::process::exit(2);
    }
    let mut pts = Vec::new();
    let mut hs = Vec::new();
    for line in std::io::BufReader::new(std::fs::File::open(&args[1])?).lines() {
        let v: Vec<f64> = line?
            .split_whitespace()
            .filter_map(|t| t.parse().ok())
            .collect();
        if v.len() >= 3 {
            pts.push(DVec2::new(v[0], v[1]));
            hs.push(v[2]);
        }
    }
    let out = extract_outline_slab(&pts, &hs, &ExtractParams::default());
    let mut f = std::io::BufWriter::new(std::fs::File::create(&args[2])?);
    for l in &out.loops {
        write!(f, "{} {}", l.hole, l.closed)?;
        for p in l.spline.sample(400) {
            write!(f, " {} {}", p.x, p.y)?;
        }
        writeln!(f)?;
    }
    eprintln!(
        "{} loops, epsilon {}, notes {:?}",
        out.loops.len(),
        out.epsilon,
        out.notes
    );
    Ok(())
}
