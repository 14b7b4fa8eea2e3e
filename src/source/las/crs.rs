//! The coordinate reference system from LAS VLRs: the OGC WKT record
//! (`LASF_Projection`/2112) or the GeoTIFF keys (34735, with citations in 34737).

use super::raw::RawVlr;
use crate::source::CrsInfo;

const PROJECTED_CS_KEY: u16 = 3072;
const GEOGRAPHIC_TYPE_KEY: u16 = 2048;
const GT_CITATION_KEY: u16 = 1026;
const PCS_CITATION_KEY: u16 = 3073;
const GEOG_CITATION_KEY: u16 = 2049;

/// Finds the CRS among `vlrs` (WKT preferred over GeoTIFF keys).
pub fn find_crs(vlrs: &[RawVlr], bytes: &[u8]) -> Option<CrsInfo> {
    let proj = |id: u16| {
        vlrs.iter()
            .find(|v| v.user_id == "LASF_Projection" && v.record_id == id)
    };
    if let Some(v) = proj(2112) {
        let data = v.data(bytes);
        let end = data.iter().position(|&c| c == 0).unwrap_or(data.len());
        let wkt = String::from_utf8_lossy(&data[..end]).trim().to_string();
        if !wkt.is_empty() {
            return Some(CrsInfo {
                name: wkt_name(&wkt),
                epsg: wkt_epsg(&wkt),
                wkt: Some(wkt),
                source: "wkt_vlr".into(),
            });
        }
    }
    let keys = proj(34735)?;
    let kd = keys.data(bytes);
    let words: Vec<u16> = kd
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    if words.len() < 4 {
        return None;
    }
    let ascii = proj(34737).map(|v| v.data(bytes)).unwrap_or(&[]);
    let n = usize::from(words[3]).min((words.len() - 4) / 4);
    let mut epsg = None;
    let mut geog = None;
    // Citation priority: projected, then general, then geographic.
    let mut name: Option<(u8, String)> = None;
    for k in 0..n {
        let e = &words[4 + 4 * k..8 + 4 * k];
        let (id, loc, count, val) = (e[0], e[1], usize::from(e[2]), usize::from(e[3]));
        match id {
            PROJECTED_CS_KEY if loc == 0 && (1..32767).contains(&val) => epsg = Some(val as u32),
            GEOGRAPHIC_TYPE_KEY if loc == 0 && (1..32767).contains(&val) => geog = Some(val as u32),
            GT_CITATION_KEY | PCS_CITATION_KEY | GEOG_CITATION_KEY
                if loc == 34737 && val < ascii.len() =>
            {
                let s = &ascii[val..(val + count).min(ascii.len())];
                let t = String::from_utf8_lossy(s)
                    .trim_end_matches(['|', '\0'])
                    .trim()
                    .to_string();
                let rank = match id {
                    PCS_CITATION_KEY => 0,
                    GT_CITATION_KEY => 1,
                    _ => 2,
                };
                if !t.is_empty()
                    && !t.eq_ignore_ascii_case("unknown")
                    && name.as_ref().is_none_or(|(r, _)| rank < *r)
                {
                    name = Some((rank, t));
                }
            }
            _ => {}
        }
    }
    let epsg = epsg.or(geog);
    let name = name.map(|(_, n)| n);
    if epsg.is_none() && name.is_none() {
        return None;
    }
    Some(CrsInfo {
        name,
        epsg,
        wkt: None,
        source: "geotiff_vlr".into(),
    })
}

/// The name in `PROJCS["name", …` (or PROJCRS, GEOGCS, COMPD_CS, …).
pub fn wkt_name(wkt: &str) -> Option<String> {
    let open = wkt.find('[')?;
    let rest = &wkt[open + 1..];
    let rest = rest.trim_start().strip_prefix('"')?;
    let close = rest.find('"')?;
    Some(rest[..close].to_string())
}

/// The EPSG code of the WKT's outermost object: its own `AUTHORITY["EPSG","n"]`
/// (WKT1) or `ID["EPSG",n]` (WKT2), not one of a nested datum or unit.
pub fn wkt_epsg(wkt: &str) -> Option<u32> {
    let b = wkt.as_bytes();
    let mut depth = 0i32;
    let mut in_str = false;
    for i in 0..b.len() {
        match b[i] {
            b'"' => in_str = !in_str,
            b'[' | b'(' if !in_str => {
                depth += 1;
                if depth == 2 {
                    // The keyword before this bracket (ASCII letters, so the
                    // byte slice is valid UTF-8 whatever precedes it).
                    let kw_start = b[..i]
                        .iter()
                        .rposition(|c| !c.is_ascii_alphabetic())
                        .map_or(0, |p| p + 1);
                    let kw = std::str::from_utf8(&b[kw_start..i]).unwrap_or("");
                    if kw.eq_ignore_ascii_case("AUTHORITY") || kw.eq_ignore_ascii_case("ID") {
                        let rest = &wkt[i + 1..];
                        let rest = rest.trim_start();
                        if let Some(code) = rest.strip_prefix("\"EPSG\"") {
                            let digits: String = code
                                .chars()
                                .skip_while(|c| !c.is_ascii_digit())
                                .take_while(|c| c.is_ascii_digit())
                                .collect();
                            return digits.parse().ok();
                        }
                    }
                }
            }
            b']' | b')' if !in_str => depth -= 1,
            _ => {}
        }
    }
    None
}

/// One line summary: `name (EPSG:n)`.
pub fn summary(c: &CrsInfo) -> String {
    match (&c.name, c.epsg) {
        (Some(n), Some(e)) => format!("{n} (EPSG:{e})"),
        (Some(n), None) => n.clone(),
        (None, Some(e)) => format!("EPSG:{e}"),
        (None, None) => "unnamed CRS".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn wkt_name_and_code() {
        let w = r#"PROJCS["NAD83 / UTM zone 10N",GEOGCS["NAD83",AUTHORITY["EPSG","4269"]],AUTHORITY["EPSG","26910"]]"#;
        assert_eq!(wkt_name(w).as_deref(), Some("NAD83 / UTM zone 10N"));
        assert_eq!(wkt_epsg(w), Some(26910));
        // ESRI-style WKT without a top-level authority: the unit's is not the CRS's.
        let e = r#"PROJCS["NAD_1983_HARN",GEOGCS["GCS",DATUM["D",SPHEROID["S",6378137,298.25]]],UNIT["Foot",0.3048,AUTHORITY["EPSG","9002"]]]"#;
        assert_eq!(wkt_epsg(e), None);
    }
}
