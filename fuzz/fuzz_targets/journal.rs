//! Fuzz target: the run journal (`OUTDIR/.xsect/journal.bin`) as
//! `xsect run --resume` reads it: `Journal::from_bytes` (what
//! `Journal::load` does with the file's bytes), then what the resume path
//! derives from a journal it accepted before it touches any output (the
//! slab tiling of the plan, the hole continuation's state, the comparison
//! with the current job). Any input must give a journal or an error, never
//! a panic, hang or huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;
use xsect::carry::{CarryParams, HoleCarry};
use xsect::run::journal::Journal;
use xsect::slicing::tiling::Tiling;

fuzz_target!(|data: &[u8]| {
    // what the journal refers to beside it (the plan's arrays, from
    // journal version 4) is looked for in `$XSECT_FUZZ_JOURNAL_DIR` (`ci.sh`
    // points it at the `.xsect` of a fresh run) or the scratch directory,
    // never in the working directory; the journal file itself is not read
    let path = xsect_fuzz::journal_dir().join("journal.bin");
    let Ok(j) = Journal::from_bytes(data, &path) else {
        return;
    };
    let _ = j.fingerprint.changes(&j.fingerprint);
    let _ = j.params.changes(&j.params);
    if let Some(plan) = &j.plan {
        if let Ok(t) = Tiling::from_parts(plan.edges.clone(), plan.uniform) {
            let _ = t.span();
            let _ = t.range(t.len() - 1);
        }
    }
    let _ = HoleCarry::restore(CarryParams::default(), &j.carry_state);
});
