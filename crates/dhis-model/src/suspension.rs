//! The three suspensions of the paper.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Which suspension the vehicle carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Suspension {
    /// S-I: springs and dampers only.
    #[serde(rename = "S-I")]
    SpringDamper,
    /// S-II: springs and dampers plus a roll-plane HIS, one accumulator per circuit.
    #[serde(rename = "S-II")]
    His,
    /// S-III: springs and dampers plus a DHIS, two accumulators per circuit.
    #[serde(rename = "S-III")]
    Dhis,
}

impl Suspension {
    /// All three, in the paper's order.
    pub const ALL: [Suspension; 3] = [Suspension::SpringDamper, Suspension::His, Suspension::Dhis];

    /// The paper's label: `S-I`, `S-II`, `S-III`.
    pub fn label(self) -> &'static str {
        match self {
            Suspension::SpringDamper => "S-I",
            Suspension::His => "S-II",
            Suspension::Dhis => "S-III",
        }
    }

    /// A list of names as the command line and the Python package take it: each parsed, in
    /// the paper's order without repeats, and all three when the list is empty.
    pub fn parse_list<S: AsRef<str>>(names: &[S]) -> Result<Vec<Suspension>, UnknownSuspension> {
        let mut out = names.iter().map(|s| s.as_ref().parse()).collect::<Result<Vec<Suspension>, _>>()?;
        if out.is_empty() {
            out = Suspension::ALL.to_vec();
        }
        out.sort();
        out.dedup();
        Ok(out)
    }

    /// Whether the suspension has a hydraulic subsystem.
    pub fn is_hydraulic(self) -> bool {
        self != Suspension::SpringDamper
    }
}

impl fmt::Display for Suspension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

/// A suspension name that is not one of the three.
#[derive(Clone, Debug, Error, PartialEq)]
#[error("unknown suspension `{0}`; valid: S-I (or s1, spring-damper), S-II (s2, his), S-III (s3, dhis)")]
pub struct UnknownSuspension(pub String);

impl FromStr for Suspension {
    type Err = UnknownSuspension;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "s-i" | "s1" | "si" | "spring-damper" => Ok(Suspension::SpringDamper),
            "s-ii" | "s2" | "sii" | "his" => Ok(Suspension::His),
            "s-iii" | "s3" | "siii" | "dhis" => Ok(Suspension::Dhis),
            _ => Err(UnknownSuspension(s.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_list_is_parsed_ordered_and_deduplicated_and_empty_means_all() {
        let both = Suspension::parse_list(&["dhis", "s1", "S-III"]);
        assert_eq!(both, Ok(vec![Suspension::SpringDamper, Suspension::Dhis]));
        assert_eq!(Suspension::parse_list::<&str>(&[]), Ok(Suspension::ALL.to_vec()));
        assert_eq!(Suspension::parse_list(&["s2", "s4"]), Err(UnknownSuspension("s4".into())));
    }
}
