//! Length units of the input coordinates, as the CAD formats declare them.

use crate::{Error, Result};

/// A length unit xsect can declare in STEP and IGES files (and print in SVG/HTML).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthUnit {
    /// Micrometre.
    Micrometre,
    /// Millimetre (the default).
    Millimetre,
    /// Centimetre.
    Centimetre,
    /// Metre.
    Metre,
    /// Kilometre.
    Kilometre,
    /// Inch (25.4 mm).
    Inch,
    /// Foot (304.8 mm).
    Foot,
}

impl LengthUnit {
    /// The names accepted by `--units`.
    pub const NAMES: &'static str = "um, mm, cm, m, km, in, ft";

    /// Parses a unit name (`mm`, `m`, `in`, … or spelled out, case-insensitive).
    pub fn parse(name: &str) -> Result<Self> {
        let n = name.trim().to_ascii_lowercase();
        Ok(match n.as_str() {
            "um" | "µm" | "micron" | "microns" | "micrometre" | "micrometer" => {
                LengthUnit::Micrometre
            }
            "mm" | "millimetre" | "millimeter" | "millimetres" | "millimeters" => {
                LengthUnit::Millimetre
            }
            "cm" | "centimetre" | "centimeter" => LengthUnit::Centimetre,
            "m" | "metre" | "meter" | "metres" | "meters" => LengthUnit::Metre,
            "km" | "kilometre" | "kilometer" => LengthUnit::Kilometre,
            "in" | "inch" | "inches" => LengthUnit::Inch,
            "ft" | "foot" | "feet" => LengthUnit::Foot,
            _ => {
                return Err(Error::usage(
                    format!("unknown length unit {name:?}"),
                    format!("use one of: {}", Self::NAMES),
                ))
            }
        })
    }

    /// The short name (`mm`, `in`, …).
    pub fn short(self) -> &'static str {
        match self {
            LengthUnit::Micrometre => "um",
            LengthUnit::Millimetre => "mm",
            LengthUnit::Centimetre => "cm",
            LengthUnit::Metre => "m",
            LengthUnit::Kilometre => "km",
            LengthUnit::Inch => "in",
            LengthUnit::Foot => "ft",
        }
    }

    /// The length of one unit in millimetres.
    pub fn in_mm(self) -> f64 {
        match self {
            LengthUnit::Micrometre => 1e-3,
            LengthUnit::Millimetre => 1.0,
            LengthUnit::Centimetre => 10.0,
            LengthUnit::Metre => 1e3,
            LengthUnit::Kilometre => 1e6,
            LengthUnit::Inch => 25.4,
            LengthUnit::Foot => 304.8,
        }
    }

    /// The STEP SI prefix (`Some(".MILLI.")`, `Some("$")` for plain metres), or
    /// None for the imperial units, which STEP declares as conversion-based units.
    pub fn step_si_prefix(self) -> Option<&'static str> {
        match self {
            LengthUnit::Micrometre => Some(".MICRO."),
            LengthUnit::Millimetre => Some(".MILLI."),
            LengthUnit::Centimetre => Some(".CENTI."),
            LengthUnit::Metre => Some("$"),
            LengthUnit::Kilometre => Some(".KILO."),
            LengthUnit::Inch | LengthUnit::Foot => None,
        }
    }

    /// The IGES global-section unit flag (parameter 14) and name (parameter 15).
    pub fn iges_flag(self) -> (u32, &'static str) {
        match self {
            LengthUnit::Inch => (1, "INCH"),
            LengthUnit::Millimetre => (2, "MM"),
            LengthUnit::Foot => (4, "FT"),
            LengthUnit::Metre => (6, "M"),
            LengthUnit::Kilometre => (7, "KM"),
            LengthUnit::Micrometre => (9, "UM"),
            LengthUnit::Centimetre => (10, "CM"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_names_and_rejects_unknown_ones() {
        assert_eq!(LengthUnit::parse("MM").unwrap(), LengthUnit::Millimetre);
        assert_eq!(LengthUnit::parse("meters").unwrap(), LengthUnit::Metre);
        assert_eq!(LengthUnit::parse("in").unwrap().in_mm(), 25.4);
        let e = LengthUnit::parse("furlong").unwrap_err().to_string();
        assert!(e.contains("furlong") && e.contains("mm, cm"), "{e}");
    }
}
