//! On-disk LAS layouts: the public header block (1.0–1.4), VLR and EVLR
//! headers, parsed straight from bytes. Nothing here trusts a count: walks
//! stop at the bytes that are really there.

use std::path::Path;

use crate::error::Location;
use crate::{Error, Result};

/// Size of the LAS 1.0–1.2 header.
pub const HEADER_SIZE_12: u16 = 227;
/// Size of the LAS 1.3 header.
pub const HEADER_SIZE_13: u16 = 235;
/// Size of the LAS 1.4 header.
pub const HEADER_SIZE_14: u16 = 375;
/// Size of a VLR header.
pub const VLR_HEADER_SIZE: u64 = 54;
/// Size of an EVLR header.
pub const EVLR_HEADER_SIZE: u64 = 60;

/// Byte offsets of the header fields (the mutation tests truncate at each one).
pub const FIELD_OFFSETS: &[(usize, &str)] = &[
    (0, "file signature"),
    (4, "file source id"),
    (6, "global encoding"),
    (8, "project GUID"),
    (24, "version major"),
    (25, "version minor"),
    (26, "system identifier"),
    (58, "generating software"),
    (90, "creation day"),
    (92, "creation year"),
    (94, "header size"),
    (96, "offset to point data"),
    (100, "number of VLRs"),
    (104, "point data format"),
    (105, "point data record length"),
    (107, "legacy point count"),
    (111, "legacy points by return"),
    (131, "x scale"),
    (139, "y scale"),
    (147, "z scale"),
    (155, "x offset"),
    (163, "y offset"),
    (171, "z offset"),
    (179, "max x"),
    (187, "min x"),
    (195, "max y"),
    (203, "min y"),
    (211, "max z"),
    (219, "min z"),
    (227, "start of waveform data"),
    (235, "start of first EVLR"),
    (243, "number of EVLRs"),
    (247, "point count (64-bit)"),
    (255, "points by return (64-bit)"),
];

/// The public header block, field by field as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct RawHeader {
    /// Global encoding bits.
    pub global_encoding: u16,
    /// Version major (1).
    pub version_major: u8,
    /// Version minor (0–4).
    pub version_minor: u8,
    /// System identifier, trimmed.
    pub system_id: String,
    /// Generating software, trimmed.
    pub generating_software: String,
    /// Header size in bytes.
    pub header_size: u16,
    /// Byte offset of the first point record.
    pub offset_to_point_data: u32,
    /// Number of VLRs the header declares.
    pub number_of_vlrs: u32,
    /// Point data format byte as stored (bits 6–7 mark LAZ compression).
    pub point_format_byte: u8,
    /// Bytes per point record.
    pub record_length: u16,
    /// Legacy 32-bit point count.
    pub legacy_point_count: u32,
    /// x, y, z scale factors.
    pub scale: [f64; 3],
    /// x, y, z offsets.
    pub offset: [f64; 3],
    /// Header minimum x, y, z.
    pub min: [f64; 3],
    /// Header maximum x, y, z.
    pub max: [f64; 3],
    /// LAS 1.3+: start of the waveform data packet record.
    pub start_of_waveform: Option<u64>,
    /// LAS 1.4: start of the first EVLR.
    pub start_of_first_evlr: Option<u64>,
    /// LAS 1.4: number of EVLRs.
    pub number_of_evlrs: Option<u32>,
    /// LAS 1.4: 64-bit point count.
    pub point_count_64: Option<u64>,
}

fn u16_at(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}
fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}
fn u64_at(b: &[u8], o: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[o..o + 8]);
    u64::from_le_bytes(a)
}
fn f64_at(b: &[u8], o: usize) -> f64 {
    f64::from_bits(u64_at(b, o))
}
fn text_at(b: &[u8], o: usize, n: usize) -> String {
    let raw = &b[o..o + n];
    let end = raw.iter().position(|&c| c == 0).unwrap_or(n);
    String::from_utf8_lossy(&raw[..end]).trim().to_string()
}

/// The field whose bytes contain offset `o` (for truncation messages).
pub fn field_at(o: usize) -> &'static str {
    FIELD_OFFSETS
        .iter()
        .rev()
        .find(|(fo, _)| *fo <= o)
        .map_or("header", |(_, n)| n)
}

impl RawHeader {
    /// Parses the header at the start of `bytes` (the whole file).
    pub fn parse(path: &Path, bytes: &[u8]) -> Result<RawHeader> {
        if bytes.len() < 4 || &bytes[..4] != b"LASF" {
            return Err(Error::bad_input(
                path,
                Some(Location::Byte(0)),
                "wrong magic: a LAS file starts with `LASF`",
                "this is not a LAS/LAZ file",
            ));
        }
        let need = |n: usize| -> Result<()> {
            if bytes.len() < n {
                Err(Error::bad_input(
                    path,
                    Some(Location::Byte(bytes.len() as u64)),
                    format!(
                        "truncated LAS header: the file has {} bytes, the header needs {n} (cut inside the {} field)",
                        bytes.len(),
                        field_at(bytes.len())
                    ),
                    "the file is incomplete: copy or export it again",
                ))
            } else {
                Ok(())
            }
        };
        need(HEADER_SIZE_12 as usize)?;
        let b = bytes;
        let version_major = b[24];
        let version_minor = b[25];
        let header_size = u16_at(b, 94);
        let mut h = RawHeader {
            global_encoding: u16_at(b, 6),
            version_major,
            version_minor,
            system_id: text_at(b, 26, 32),
            generating_software: text_at(b, 58, 32),
            header_size,
            offset_to_point_data: u32_at(b, 96),
            number_of_vlrs: u32_at(b, 100),
            point_format_byte: b[104],
            record_length: u16_at(b, 105),
            legacy_point_count: u32_at(b, 107),
            scale: [f64_at(b, 131), f64_at(b, 139), f64_at(b, 147)],
            offset: [f64_at(b, 155), f64_at(b, 163), f64_at(b, 171)],
            max: [f64_at(b, 179), f64_at(b, 195), f64_at(b, 211)],
            min: [f64_at(b, 187), f64_at(b, 203), f64_at(b, 219)],
            start_of_waveform: None,
            start_of_first_evlr: None,
            number_of_evlrs: None,
            point_count_64: None,
        };
        if version_major != 1 || version_minor > 4 {
            return Err(Error::bad_input(
                path,
                Some(Location::Byte(24)),
                format!("unsupported LAS version {version_major}.{version_minor}"),
                "xsect reads LAS 1.0 to 1.4; convert the file with `pdal translate` or las2las",
            ));
        }
        if header_size < HEADER_SIZE_12 {
            return Err(Error::bad_input(
                path,
                Some(Location::Byte(94)),
                format!(
                    "header size {header_size} is smaller than the 227 bytes every LAS header has"
                ),
                "the header is corrupt; re-export the file",
            ));
        }
        if version_minor >= 3 && header_size >= HEADER_SIZE_13 {
            need(HEADER_SIZE_13 as usize)?;
            h.start_of_waveform = Some(u64_at(b, 227));
        }
        if version_minor >= 4 && header_size >= HEADER_SIZE_14 {
            need(HEADER_SIZE_14 as usize)?;
            h.start_of_first_evlr = Some(u64_at(b, 235));
            h.number_of_evlrs = Some(u32_at(b, 243));
            h.point_count_64 = Some(u64_at(b, 247));
        }
        Ok(h)
    }

    /// The point format number (0–10 when valid), without the compression bits.
    pub fn point_format(&self) -> u8 {
        self.point_format_byte & 0x3f
    }

    /// True when bit 7 or 6 of the point format byte marks LAZ compression.
    pub fn compression_bits(&self) -> bool {
        self.point_format_byte & 0xc0 != 0
    }

    /// The point count: the 64-bit count for LAS 1.4 (falling back to the
    /// legacy count when the 64-bit one is 0), else the legacy count.
    pub fn point_count(&self) -> u64 {
        match self.point_count_64 {
            Some(n) if n > 0 => n,
            _ => u64::from(self.legacy_point_count),
        }
    }
}

/// The smallest record length of each point format 0–10.
pub fn min_record_length(point_format: u8) -> Option<u16> {
    Some(match point_format {
        0 => 20,
        1 => 28,
        2 => 26,
        3 => 34,
        4 => 57,
        5 => 63,
        6 => 30,
        7 => 36,
        8 => 38,
        9 => 59,
        10 => 67,
        _ => return None,
    })
}

/// One VLR or EVLR: its identity and where its payload is.
#[derive(Debug, Clone, PartialEq)]
pub struct RawVlr {
    /// User id, trimmed (e.g. `LASF_Projection`).
    pub user_id: String,
    /// Record id.
    pub record_id: u16,
    /// Description, trimmed.
    pub description: String,
    /// Byte offset of the payload.
    pub data_offset: u64,
    /// Payload length.
    pub data_len: u64,
    /// True for an EVLR (after the points).
    pub extended: bool,
}

impl RawVlr {
    /// The payload bytes.
    pub fn data<'a>(&self, bytes: &'a [u8]) -> &'a [u8] {
        &bytes[self.data_offset as usize..(self.data_offset + self.data_len) as usize]
    }
}

/// Walks the VLRs between the header and the point data, handing each to
/// `keep` (which decides what to hold on to: a file may have millions).
/// Stops (with a warning) when the declared count does not fit; never
/// allocates by count. Returns how many VLRs it walked.
pub fn walk_vlrs(
    h: &RawHeader,
    bytes: &[u8],
    warnings: &mut Vec<String>,
    keep: &mut dyn FnMut(RawVlr),
) -> u32 {
    let mut walked = 0;
    let end = u64::from(h.offset_to_point_data).min(bytes.len() as u64);
    let mut pos = u64::from(h.header_size);
    for i in 0..h.number_of_vlrs {
        if pos + VLR_HEADER_SIZE > end {
            warnings.push(format!(
                "header declares {} VLRs but only {i} fit before the point data at byte {}; the rest are ignored",
                h.number_of_vlrs, h.offset_to_point_data
            ));
            break;
        }
        let p = pos as usize;
        let len = u64::from(u16_at(bytes, p + 20));
        if pos + VLR_HEADER_SIZE + len > end {
            warnings.push(format!(
                "VLR {i} at byte {pos} declares {len} payload bytes, which run past the point data at byte {}; it and later VLRs are ignored",
                h.offset_to_point_data
            ));
            break;
        }
        keep(RawVlr {
            user_id: text_at(bytes, p + 2, 16),
            record_id: u16_at(bytes, p + 18),
            description: text_at(bytes, p + 22, 32),
            data_offset: pos + VLR_HEADER_SIZE,
            data_len: len,
            extended: false,
        });
        walked += 1;
        pos += VLR_HEADER_SIZE + len;
    }
    walked
}

/// Walks the EVLRs of a LAS 1.4 file (bounded by the file length), handing
/// each to `keep` like [`walk_vlrs`].
pub fn walk_evlrs(
    h: &RawHeader,
    bytes: &[u8],
    warnings: &mut Vec<String>,
    keep: &mut dyn FnMut(RawVlr),
) {
    let (Some(mut pos), Some(n)) = (h.start_of_first_evlr, h.number_of_evlrs) else {
        return;
    };
    if n == 0 {
        return;
    }
    let len_file = bytes.len() as u64;
    for i in 0..n {
        if pos
            .checked_add(EVLR_HEADER_SIZE)
            .is_none_or(|e| e > len_file)
        {
            warnings.push(format!(
                "header declares {n} EVLRs but only {i} fit in the file (next would start at byte {pos}); the rest are ignored"
            ));
            break;
        }
        let p = pos as usize;
        let len = u64_at(bytes, p + 20);
        let data_offset = pos + EVLR_HEADER_SIZE;
        if data_offset.checked_add(len).is_none_or(|e| e > len_file) {
            warnings.push(format!(
                "EVLR {i} at byte {pos} declares {len} payload bytes, past the end of the file; it and later EVLRs are ignored"
            ));
            break;
        }
        keep(RawVlr {
            user_id: text_at(bytes, p + 2, 16),
            record_id: u16_at(bytes, p + 18),
            description: text_at(bytes, p + 28, 32),
            data_offset,
            data_len: len,
            extended: true,
        });
        pos = data_offset + len;
    }
}
