//! A bad scenario as data: the file, the field, the value and a typed kind (tests and callers
//! match on these, never on the message), and where in a file's text a parse error lies.

use std::fmt;
use std::path::PathBuf;
use toml::de::{DeTable, DeValue};

/// A closed range `[lo, hi]` of a quantity, in `unit` (docs/scenario.md, "Ranges").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Smallest value allowed.
    pub lo: f64,
    /// Largest value allowed.
    pub hi: f64,
    /// Unit, as printed after the range ("" for a pure number).
    pub unit: &'static str,
}

impl Range {
    /// True when `v` is finite and in the range.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && (self.lo..=self.hi).contains(&v)
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{}, {}]", self.lo, self.hi)?;
        if !self.unit.is_empty() {
            write!(f, " {}", self.unit)?;
        }
        Ok(())
    }
}

/// Why a scenario is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ErrorKind {
    /// The file cannot be read.
    #[error(
        "cannot read: {message} (the shipped scenarios are looked for in $CAUSAL_PROBE_ASSETS, an assets/ folder beside the program or above it, then {})",
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("assets").display()
    )]
    Read {
        /// The operating system's message.
        message: String,
    },
    /// Not TOML, an unknown field, a wrong type or an unknown name (the parser's message).
    #[error("{message}")]
    Parse {
        /// The parser's message.
        message: String,
    },
    /// An array with the wrong number of entries.
    #[error("has {found} entries; it must have exactly {expected}")]
    Length {
        /// Entries the field holds.
        expected: usize,
        /// Entries the file gives.
        found: usize,
    },
    /// A quantity outside its physically sensible range (or not finite).
    #[error("must be in {range}")]
    OutOfRange {
        /// The range allowed.
        range: Range,
    },
    /// The cube's bottom face is below the ground (z = 0).
    #[error(
        "the cube's bottom face is at z = {bottom} m, below the ground (z = 0): its centre's z must be at least cube_side / 2 = {min_z} m"
    )]
    BelowGround {
        /// z of the bottom face (m).
        bottom: f64,
        /// The smallest centre z allowed (m).
        min_z: f64,
    },
    /// The cube overlaps the rover body.
    #[error("the cube overlaps the rover body (world.rover_min {:?} to world.rover_max {:?})", rover[0], rover[1])]
    InsideRover {
        /// The body's lower and upper corners (m).
        rover: Box<[[f64; 3]; 2]>,
    },
    /// No point of the cube is within the arm's reach.
    #[error(
        "the cube's nearest point is {distance:.3} m from the shoulder axis; the arm reaches at most {reach:.3} m (upper arm + forearm + end-effector radius, from world.urdf)"
    )]
    OutOfReach {
        /// Distance of the cube's nearest point from the shoulder's circle (m).
        distance: f64,
        /// The arm's reach (m).
        reach: f64,
    },
    /// More samples per series than this build holds.
    #[error(
        "the trial (trial.waypoints x trial.segment_seconds + trial.hold_seconds = {seconds} s) sampled at trial.sample_hz = {sample_hz} Hz gives {samples} samples per series; this build holds {capacity}"
    )]
    Samples {
        /// Samples the trial gives.
        samples: usize,
        /// Samples a series holds.
        capacity: usize,
        /// The trial's length (s).
        seconds: f64,
        /// The sampling rate (Hz).
        sample_hz: f64,
    },
    /// The arm model file exists nowhere it was looked for.
    #[error("no such file; looked for {}", tried.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", then "))]
    UrdfNotFound {
        /// Every path tried, in order.
        tried: Vec<PathBuf>,
    },
    /// The arm model file is not a usable arm.
    #[error("{message}")]
    Asset {
        /// What is wrong with it.
        message: String,
    },
    /// The core refused the option (its typed error, named by the file's field).
    #[error("{message}")]
    Core {
        /// The core's message.
        message: String,
    },
    /// Any other rule between fields or against a capacity of this build.
    #[error("{rule}")]
    Rule {
        /// The rule broken.
        rule: String,
    },
}

/// A bad scenario: which file, which field, what value, why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct ScenarioError {
    /// The file (or `<built-in>`).
    pub file: String,
    /// The field, as `section.name` (empty when no field is to blame).
    pub field: String,
    /// The offending value, as text.
    pub value: String,
    /// Why it is refused.
    #[source]
    pub kind: ErrorKind,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.file, self.kind)
        } else {
            write!(f, "{}: field `{}` = {}: {}", self.file, self.field, self.value, self.kind)
        }
    }
}

/// The field (`section.name`) and the value as written of the entry of `text` at byte
/// `offset`: the entry whose key or value holds it, at any depth (a table header's span does
/// not hold its entries).
pub(super) fn locate(text: &str, offset: usize) -> Option<(String, String)> {
    fn find(text: &str, table: &DeTable<'_>, offset: usize, prefix: &str) -> Option<(String, String)> {
        for (key, value) in table.iter() {
            let field = if prefix.is_empty() {
                key.get_ref().to_string()
            } else {
                format!("{prefix}.{}", key.get_ref())
            };
            if let DeValue::Table(inner) = value.get_ref()
                && let Some(found) = find(text, inner, offset, &field)
            {
                return Some(found);
            }
            if key.span().contains(&offset) || value.span().contains(&offset) {
                return Some((field, text.get(value.span()).unwrap_or("").trim().to_string()));
            }
        }
        None
    }
    let doc = DeTable::parse(text).ok()?;
    find(text, doc.get_ref(), offset, "")
}

/// The first array of the file whose length differs from the same field's in `shape` (the
/// built-in scenario as JSON: every array of a scenario has a fixed length), as
/// (field, value as written, expected, found).
/// The lists whose length a file chooses (checked by `Scenario::validate`).
const VARIABLE_LENGTH: [&str; 1] = ["case.peaks"];

pub(super) fn wrong_length(text: &str, shape: &serde_json::Value) -> Option<(String, String, usize, usize)> {
    fn walk(text: &str, table: &DeTable<'_>, shape: &serde_json::Value, prefix: &str) -> Option<(String, String, usize, usize)> {
        for (key, value) in table.iter() {
            let name = key.get_ref().to_string();
            let Some(expected) = shape.get(&name) else { continue };
            let field = if prefix.is_empty() { name } else { format!("{prefix}.{name}") };
            match (value.get_ref(), expected) {
                (DeValue::Table(inner), serde_json::Value::Object(_)) => {
                    if let Some(bad) = walk(text, inner, expected, &field) {
                        return Some(bad);
                    }
                }
                (DeValue::Array(a), serde_json::Value::Array(b)) if a.len() != b.len() && !VARIABLE_LENGTH.contains(&field.as_str()) => {
                    let written = text.get(value.span()).unwrap_or("").trim().to_string();
                    return Some((field, written, b.len(), a.len()));
                }
                _ => {}
            }
        }
        None
    }
    let doc = DeTable::parse(text).ok()?;
    walk(text, doc.get_ref(), shape, "")
}
