//! Units as files declare them, and their one-time conversion to SI.
//!
//! Every reader maps a declared unit string to a [`Unit`] with [`parse_unit`] and
//! multiplies the values by [`Unit::to_si`] while reading; nothing after ingest
//! converts again.

use std::fmt;

/// Physical quantity of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Metres.
    Length,
    /// Volts.
    Voltage,
    /// Radians.
    Angle,
    /// Newtons.
    Force,
    /// Newton metres.
    Moment,
    /// Anything dimensionless or not converted (e.g. `W/kg`): kept as declared.
    Other,
}

/// A unit as declared in a file, with its factor to SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// The quantity measured.
    pub quantity: Quantity,
    /// The spelling in the file (for messages and `inspect`).
    pub declared: String,
    /// Multiply file values by this to get SI.
    pub to_si: f64,
}

impl Unit {
    /// The SI spelling of the quantity (`m`, `V`, `rad`, `N`, `N m`), or the
    /// declared spelling for [`Quantity::Other`].
    pub fn si_name(&self) -> &str {
        match self.quantity {
            Quantity::Length => "m",
            Quantity::Voltage => "V",
            Quantity::Angle => "rad",
            Quantity::Force => "N",
            Quantity::Moment => "N m",
            Quantity::Other => &self.declared,
        }
    }

    /// Metres.
    pub fn metre() -> Unit {
        Unit {
            quantity: Quantity::Length,
            declared: "m".into(),
            to_si: 1.0,
        }
    }

    /// Volts.
    pub fn volt() -> Unit {
        Unit {
            quantity: Quantity::Voltage,
            declared: "V".into(),
            to_si: 1.0,
        }
    }
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.declared)
    }
}

/// The units a file may declare, and what they become.
const TABLE: &[(&str, Quantity, f64)] = &[
    ("m", Quantity::Length, 1.0),
    ("cm", Quantity::Length, 1e-2),
    ("mm", Quantity::Length, 1e-3),
    ("V", Quantity::Voltage, 1.0),
    ("mV", Quantity::Voltage, 1e-3),
    ("uV", Quantity::Voltage, 1e-6),
    ("µV", Quantity::Voltage, 1e-6),
    ("μV", Quantity::Voltage, 1e-6),
    ("rad", Quantity::Angle, 1.0),
    ("deg", Quantity::Angle, std::f64::consts::PI / 180.0),
    ("N", Quantity::Force, 1.0),
    ("Nm", Quantity::Moment, 1.0),
    ("N.m", Quantity::Moment, 1.0),
    ("N m", Quantity::Moment, 1.0),
    ("Nmm", Quantity::Moment, 1e-3),
    ("N.mm", Quantity::Moment, 1e-3),
    ("N mm", Quantity::Moment, 1e-3),
];

/// Units that are read but not converted (model outputs of Plug-in Gait and the
/// like); their values are kept as written.
const KEPT: &[&str] = &[
    "", "W", "W/kg", "Nmm/kg", "Nm/kg", "N/kg", "mm/s", "mm/s^2", "mm/s²", "m/s", "m/s^2", "m/s²",
    "deg/s", "rad/s", "g", "s", "Hz", "%", "ADC",
];

impl serde::Serialize for Unit {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.declared)
    }
}

impl<'de> serde::Deserialize<'de> for Unit {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Unit, D::Error> {
        let s = String::deserialize(d)?;
        parse_unit(&s).ok_or_else(|| serde::de::Error::custom(format!("unknown unit `{s}`")))
    }
}

/// Parse a declared unit. Returns `None` for a unit spinelab does not know, which
/// readers report as an error naming the cell.
pub fn parse_unit(declared: &str) -> Option<Unit> {
    let s = declared.trim();
    if let Some(&(_, quantity, to_si)) = TABLE.iter().find(|(name, _, _)| *name == s) {
        return Some(Unit {
            quantity,
            declared: s.to_string(),
            to_si,
        });
    }
    if KEPT.contains(&s) {
        return Some(Unit {
            quantity: Quantity::Other,
            declared: s.to_string(),
            to_si: 1.0,
        });
    }
    None
}

/// The spellings [`parse_unit`] accepts for a quantity (for error messages).
pub fn known_units(quantity: Quantity) -> Vec<&'static str> {
    TABLE
        .iter()
        .filter(|(_, q, _)| *q == quantity)
        .map(|(n, _, _)| *n)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_and_voltages_convert_to_si() {
        assert_eq!(parse_unit("mm").unwrap().to_si, 1e-3);
        assert_eq!(parse_unit(" cm ").unwrap().to_si, 1e-2);
        assert_eq!(parse_unit("m").unwrap().quantity, Quantity::Length);
        assert_eq!(parse_unit("mV").unwrap().to_si, 1e-3);
        assert_eq!(parse_unit("uV").unwrap().to_si, 1e-6);
        assert_eq!(parse_unit("µV").unwrap().quantity, Quantity::Voltage);
        assert_eq!(parse_unit("Nmm").unwrap().to_si, 1e-3);
    }

    #[test]
    fn unknown_units_are_refused() {
        assert!(parse_unit("furlong").is_none());
        assert!(parse_unit("MM").is_none());
        assert_eq!(known_units(Quantity::Length), vec!["m", "cm", "mm"]);
    }
}
