//! `curves.igs`: IGES 5.3, fixed 80-column ASCII.
//!
//! * One rational B-spline curve (entity 126, form 0) per loop, world
//!   coordinates, exactly converted to the clamped form (see
//!   [`super::cad`]), all weights 1 (`PROP3 = 1`, polynomial), `PROP1 = 1`
//!   (planar, with the slice normal), `PROP2 = 1` for closed loops.
//! * Directory entry: level = slice index; colour 2 (red) for outer loops,
//!   4 (blue) for holes; entity label `OUTER`/`HOLE`, subscript = slice index.
//! * Global section: the input length unit (`--units`), a fixed date (no
//!   wall-clock time, so resumed runs are byte-identical).
//!
//! Streaming: the directory entries (D) and the parameter data (P) are
//! spooled to `curves.igs.d.part` and `curves.igs.p.part` as slices arrive;
//! `finish` writes the Start and Global sections, copies D then P, and the
//! Terminate section. The parameter lines carry their back-pointer to the
//! directory entry (columns 66–72), as the standard requires.

use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};

use super::cad::{ascii_name, cad_form, real, Curve3};
use super::spool::{
    decode_state, discard_files, encode_state, rename_into_place, with_suffix, Spool,
};
use super::units::LengthUnit;
use super::{invalid_loop, CurveSink, SinkState};
use crate::record::SliceRecord;
use crate::{Error, Result};

/// Colour number of outer loops (red).
pub const OUTER_COLOUR: u32 = 2;
/// Colour number of holes (blue).
pub const HOLE_COLOUR: u32 = 4;

#[derive(Debug, Clone, PartialEq, bincode::Encode, bincode::Decode)]
struct IgesState {
    /// Entities written (each has two directory lines).
    entities: u64,
    /// Parameter-data lines written.
    p_lines: u64,
    /// Bytes of the P spool at the checkpoint.
    p_bytes: u64,
    /// Largest absolute coordinate written (Global parameter 20).
    max_coord: f64,
}

/// The IGES writer (see the module doc).
pub struct IgesSink {
    path: PathBuf,
    unit: LengthUnit,
    d: Spool,
    p: Spool,
    st: IgesState,
    finished: bool,
}

impl IgesSink {
    /// Starts the spools beside `path`, or resumes them at a checkpoint.
    pub fn open(path: &Path, unit: LengthUnit, resume: Option<&SinkState>) -> Result<Self> {
        let st: IgesState = match resume {
            Some(s) => decode_state(&s.state, path)?,
            None => IgesState {
                entities: 0,
                p_lines: 0,
                p_bytes: 0,
                max_coord: 0.0,
            },
        };
        let (d_path, p_path) = (with_suffix(path, ".d.part"), with_suffix(path, ".p.part"));
        if resume.is_some() && !d_path.exists() && !p_path.exists() && path.exists() {
            // a crash after `finish` removed the spools but before the run
            // recorded that it was done: take D and P back from the file
            let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
            let section = |letter: u8| -> String {
                text.lines()
                    .filter(|l| l.len() == 80 && l.as_bytes()[72] == letter)
                    .flat_map(|l| [l, "\n"])
                    .collect()
            };
            std::fs::write(&d_path, section(b'D')).map_err(|e| Error::io(&d_path, e))?;
            std::fs::write(&p_path, section(b'P')).map_err(|e| Error::io(&p_path, e))?;
        }
        let d = Spool::open(&d_path, resume.map(|s| s.bytes))?;
        let p = Spool::open(&p_path, resume.map(|_| st.p_bytes))?;
        Ok(IgesSink {
            path: path.to_path_buf(),
            unit,
            d,
            p,
            st,
            finished: false,
        })
    }

    fn entity_126(
        &mut self,
        c: &Curve3,
        closed: bool,
        normal: DVec3,
        slice: u64,
        hole: bool,
    ) -> Result<()> {
        let k = c.control_points.len() - 1;
        let (v0, v1) = c.domain();
        let mut params: Vec<String> = Vec::with_capacity(10 + c.knots.len() + 4 * (k + 1));
        params.push("126".into());
        params.push(k.to_string());
        params.push(c.degree.to_string());
        params.push("1".into());
        params.push(if closed { "1" } else { "0" }.into());
        params.push("1".into());
        params.push("0".into());
        params.extend(c.knots.iter().map(|x| real(*x)));
        params.extend((0..=k).map(|_| "1.0".to_string()));
        for p in &c.control_points {
            params.extend([real(p.x), real(p.y), real(p.z)]);
            self.st.max_coord = self.st.max_coord.max(p.abs().max_element());
        }
        params.extend([
            real(v0),
            real(v1),
            real(normal.x),
            real(normal.y),
            real(normal.z),
        ]);

        let de = 2 * self.st.entities + 1;
        let first_p = self.st.p_lines + 1;
        let lines = pack(&params, 64);
        let mut text = String::new();
        for line in &lines {
            self.st.p_lines += 1;
            text.push_str(&format!("{line:<64} {de:>7}P{:>7}\n", self.st.p_lines));
        }
        self.p.write(&text)?;

        let colour = if hole { HOLE_COLOUR } else { OUTER_COLOUR };
        let label = if hole { "HOLE" } else { "OUTER" };
        let level = slice.min(99_999_999);
        let d1 = format!(
            "{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}D{:>7}\n",
            126, first_p, 0, 0, level, 0, 0, 0, "00000000", de
        );
        let d2 = format!(
            "{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}D{:>7}\n",
            126,
            0,
            colour,
            lines.len(),
            0,
            "",
            "",
            label,
            level,
            de + 1
        );
        self.d.write(&d1)?;
        self.d.write(&d2)?;
        self.st.entities += 1;
        Ok(())
    }

    fn global(&self) -> Vec<String> {
        // a Hollerith string must fit one 72-column line: short ASCII
        let name = self
            .path
            .file_name()
            .map(|n| ascii_name(&n.to_string_lossy(), 48))
            .unwrap_or_default();
        let version = format!("xsect {}", env!("CARGO_PKG_VERSION"));
        let (flag, unit_name) = self.unit.iges_flag();
        let date = "19700101.000000";
        vec![
            holl(","),
            holl(";"),
            holl("xsect"),
            holl(&name),
            holl(&version),
            holl(&version),
            "32".into(),
            "38".into(),
            "6".into(),
            "308".into(),
            "15".into(),
            holl("xsect"),
            "1.0".into(),
            flag.to_string(),
            holl(unit_name),
            "1".into(),
            "1.0".into(),
            holl(date),
            "1.0E-7".into(),
            real(self.st.max_coord),
            holl("xsect"),
            holl(""),
            "11".into(),
            "0".into(),
            holl(date),
        ]
    }
}

/// A Hollerith string constant (`5Hxsect`).
fn holl(s: &str) -> String {
    format!("{}H{s}", s.len())
}

/// Packs parameters into lines of at most `width` characters, never
/// splitting one: `,` between parameters and `;` after the last.
fn pack(params: &[String], width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut cur = String::new();
    for (i, p) in params.iter().enumerate() {
        let sep = if i + 1 == params.len() { ';' } else { ',' };
        if !cur.is_empty() && cur.len() + p.len() + 1 > width {
            lines.push(std::mem::take(&mut cur));
        }
        cur.push_str(p);
        cur.push(sep);
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

/// Lays out `lines` of section `letter` in columns 1–72 with the sequence number.
fn section(lines: &[String], letter: char) -> String {
    let mut s = String::new();
    for (i, l) in lines.iter().enumerate() {
        s.push_str(&format!("{l:<72}{letter}{:>7}\n", i + 1));
    }
    s
}

impl CurveSink for IgesSink {
    /// The directory-entry spool (`curves.igs.d.part`) while the run goes
    /// on, `curves.igs` once finished.
    fn path(&self) -> &Path {
        if self.finished {
            &self.path
        } else {
            self.d.path()
        }
    }

    fn write_slice(&mut self, record: &SliceRecord, _preview_points: &[DVec2]) -> Result<()> {
        let normal = DVec3::from_array(record.plane.normal);
        for (li, l) in record.loops.iter().enumerate() {
            let curve = Curve3::from_loop(l).map_err(|e| invalid_loop(record, li, &e))?;
            let (c, closed) = cad_form(&curve);
            self.entity_126(&c, closed, normal, record.slice, l.hole)?;
        }
        Ok(())
    }

    fn checkpoint(&mut self) -> Result<SinkState> {
        self.d.sync_data()?;
        self.p.sync_data()?;
        self.st.p_bytes = self.p.len();
        Ok(SinkState {
            bytes: self.d.len(),
            state: encode_state(&self.st),
        })
    }

    fn finish(&mut self) -> Result<()> {
        let tmp = with_suffix(&self.path, ".tmp");
        let mut out = Spool::open(&tmp, None)?;
        let start = vec![
            "xsect cross-section curves: one rational B-spline curve (entity 126)".to_string(),
            "per loop; level = slice index; colour 2 outer loops, 4 holes.".to_string(),
        ];
        let global = pack(&self.global(), 72);
        out.write(&section(&start, 'S'))?;
        out.write(&section(&global, 'G'))?;
        self.d.copy_into(&mut out)?;
        self.p.copy_into(&mut out)?;
        let t = format!(
            "S{:>7}G{:>7}D{:>7}P{:>7}",
            start.len(),
            global.len(),
            2 * self.st.entities,
            self.st.p_lines
        );
        out.write(&section(&[t], 'T'))?;
        out.sync()?;
        drop(out);
        rename_into_place(&tmp, &self.path)?;
        let _ = std::fs::remove_file(self.d.path());
        let _ = std::fs::remove_file(self.p.path());
        self.finished = true;
        Ok(())
    }

    /// Removes the D and P spools and the assembly temporary (unless finished).
    fn discard(&mut self) {
        if !self.finished {
            let tmp = with_suffix(&self.path, ".tmp");
            discard_files(&[self.d.path(), self.p.path(), &tmp]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_never_splits_a_parameter_and_ends_with_a_semicolon() {
        let params: Vec<String> = (0..40).map(|i| format!("{}.125", i * 1000)).collect();
        let lines = pack(&params, 64);
        assert!(lines.iter().all(|l| l.len() <= 64));
        let joined: String = lines.concat();
        assert!(joined.ends_with(';'));
        let back: Vec<&str> = joined.trim_end_matches(';').split(',').collect();
        assert_eq!(back.len(), 40);
        assert_eq!(back[39], "39000.125");
    }

    #[test]
    fn hollerith_counts_bytes() {
        assert_eq!(holl("xsect"), "5Hxsect");
        assert_eq!(holl(""), "0H");
    }
}
