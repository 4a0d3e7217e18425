//! The cells of a reproduction, one per (case, profile, actions, seed), and how `--shard I/N`
//! divides them: greedily by cost (rollouts per seed), so that every shard gets about the same
//! work, deterministically from the flags alone.

use super::seeds::rollouts_per_seed;
use crate::scenario::{ErrorKind, Factor, OverrideError, Overrides, Profile, RunConfig, case_file};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The flags that decide a reproduction's rows and seeds (what shards must agree on).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Flags {
    /// `--seeds`.
    pub seeds: u64,
    /// `--cases`.
    pub cases: Vec<Factor>,
    /// `--profiles`.
    pub profiles: Vec<Profile>,
    /// `--actions`.
    pub actions: Vec<usize>,
    /// `--iterations`.
    pub iterations: Option<usize>,
    /// `--rescore`.
    pub rescore: Option<usize>,
    /// `--no-face-pushes` (absent from shard files written before it: false).
    #[serde(default)]
    pub no_face_pushes: bool,
}

impl Flags {
    /// The first flag that differs from `other`'s, as `--flag mine vs theirs`.
    pub fn difference(&self, other: &Self) -> Option<String> {
        let pairs = [
            ("--seeds", format!("{:?}", self.seeds), format!("{:?}", other.seeds)),
            ("--cases", format!("{:?}", self.cases), format!("{:?}", other.cases)),
            ("--profiles", format!("{:?}", self.profiles), format!("{:?}", other.profiles)),
            ("--actions", format!("{:?}", self.actions), format!("{:?}", other.actions)),
            ("--iterations", format!("{:?}", self.iterations), format!("{:?}", other.iterations)),
            ("--rescore", format!("{:?}", self.rescore), format!("{:?}", other.rescore)),
            (
                "--no-face-pushes",
                format!("{:?}", self.no_face_pushes),
                format!("{:?}", other.no_face_pushes),
            ),
        ];
        pairs
            .into_iter()
            .find(|(_, a, b)| a != b)
            .map(|(f, a, b)| format!("{f} {a} vs {b}"))
    }
}

/// The label of a reproduction's rows and figures: `paper`; for the default profile `default`,
/// `no-face` without face pushes, `rescore` with a rescore and `no-face-rescore` with both, so
/// that rows of different settings never share a label.
pub fn profile_label(profile: Profile, rescore: Option<usize>, no_face_pushes: bool) -> &'static str {
    let rescored = rescore.is_some_and(|k| k > 0);
    match (profile, rescored, no_face_pushes) {
        (Profile::Paper, _, _) => "paper",
        (Profile::Default, false, false) => "default",
        (Profile::Default, false, true) => "no-face",
        (Profile::Default, true, false) => "rescore",
        (Profile::Default, true, true) => "no-face-rescore",
    }
}

/// The scenario of one reproduction row: the case's shipped file with the row's settings (the
/// paper-faithful profile takes neither `--rescore` nor `--no-face-pushes`: it has both off).
///
/// # Errors
/// The refused file or value (the field is named).
pub fn row_scenario(case: Factor, profile: Profile, actions: usize, flags: &Flags) -> Result<RunConfig, OverrideError> {
    let default = profile == Profile::Default;
    let o = Overrides {
        actions: Some(actions),
        iterations: flags.iterations,
        rescore: flags.rescore.filter(|_| default),
        face_pushes: (default && flags.no_face_pushes).then_some(false),
        profile,
        ..Overrides::default()
    };
    o.load(&case_file(case))
}

/// Why a reproduction's flags give no plan.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// `--seeds 0`.
    #[error("--seeds must be at least 1")]
    NoSeeds,
    /// A flag of the reproduction set a refused value (`--actions 61: ...`).
    #[error("{flag} {value}: {kind}")]
    Flag {
        /// The flag.
        flag: &'static str,
        /// Its value.
        value: String,
        /// Why it is refused.
        kind: ErrorKind,
    },
    /// A row's scenario is refused for another reason (the field is named).
    #[error(transparent)]
    Row(OverrideError),
}

/// A refused row as the reproduction's flag that set the field, where one did.
fn flag_error(e: OverrideError) -> PlanError {
    let flag = |field: &str| match field {
        "learning.actions" => Some("--actions"),
        "learning.iterations" => Some("--iterations"),
        "learning.rescore" => Some("--rescore"),
        _ => None,
    };
    match &e {
        OverrideError::Scenario(s) => match flag(&s.field) {
            Some(flag) => PlanError::Flag {
                flag,
                value: s.value.clone(),
                kind: s.kind.clone(),
            },
            None => PlanError::Row(e),
        },
        OverrideError::File(_) | OverrideError::Fault(_) => PlanError::Row(e),
    }
}

/// One row of the tables: a case, a profile and a number of actions, run for every seed.
pub struct Row {
    /// Its index in [`Plan::rows`].
    pub index: usize,
    /// The case.
    pub case: Factor,
    /// The profile.
    pub profile: Profile,
    /// Its label ([`profile_label`]).
    pub tag: &'static str,
    /// Its scenario.
    pub scenario: RunConfig,
    /// Its folder under `--out`, e.g. `mass-default-20`.
    pub name: String,
    /// Its label in progress lines and figures, e.g. `mass default 20`.
    pub label: String,
}

/// A cell: one seed of one row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Cell {
    /// Index of the row in [`Plan::rows`].
    pub row: usize,
    /// The seed.
    pub seed: u64,
}

/// Every row of a reproduction, in table order: cases, then profiles, then actions.
pub struct Plan {
    /// The flags it came from.
    pub flags: Flags,
    /// The rows.
    pub rows: Vec<Row>,
}

impl Plan {
    /// The rows of `flags`.
    ///
    /// # Errors
    /// [`PlanError`]: `--seeds 0`, or a row whose scenario is refused (naming the flag or
    /// field).
    pub fn new(flags: Flags) -> Result<Self, PlanError> {
        if flags.seeds == 0 {
            return Err(PlanError::NoSeeds);
        }
        let mut rows = Vec::new();
        for &case in &flags.cases {
            for &profile in &flags.profiles {
                for &m in &flags.actions {
                    let scenario = row_scenario(case, profile, m, &flags).map_err(flag_error)?;
                    let tag = profile_label(profile, flags.rescore, flags.no_face_pushes);
                    let (name, label) = (format!("{}-{tag}-{m}", case.name()), format!("{} {tag} {m}", case.name()));
                    rows.push(Row {
                        index: rows.len(),
                        case,
                        profile,
                        tag,
                        scenario,
                        name,
                        label,
                    });
                }
            }
        }
        Ok(Self { flags, rows })
    }

    /// The rows of one table (one case and profile), in order.
    pub fn tables(&self) -> impl Iterator<Item = &[Row]> {
        self.rows.chunks(self.flags.actions.len().max(1))
    }

    /// Every cell, rows in order, seeds ascending.
    pub fn cells(&self) -> Vec<Cell> {
        (0..self.rows.len())
            .flat_map(|row| (0..self.flags.seeds).map(move |seed| Cell { row, seed }))
            .collect()
    }

    /// The estimated cost of a cell: the rollouts of one seed of its row.
    pub fn cost(&self, c: Cell) -> u64 {
        self.rows.get(c.row).map_or(0, |r| rollouts_per_seed(&r.scenario))
    }

    /// The cells of each of `count` shards: the costliest cell first (ties in table order)
    /// to the shard with the least work so far (ties to the lowest index); each shard's cells
    /// sorted. Every cell is in exactly one shard.
    pub fn assign(&self, count: usize) -> Vec<Vec<Cell>> {
        let mut cells = self.cells();
        cells.sort_by_key(|c| std::cmp::Reverse(self.cost(*c))); // stable: ties keep table order
        let mut shards = vec![(0u64, Vec::new()); count.max(1)];
        for c in cells {
            if let Some((load, mine)) = shards.iter_mut().min_by_key(|(load, _)| *load) {
                *load += self.cost(c);
                mine.push(c);
            }
        }
        shards
            .into_iter()
            .map(|(_, mut mine)| {
                mine.sort();
                mine
            })
            .collect()
    }
}

/// `--shard I/N`: shard I (from 0) of N.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardSpec {
    /// I, from 0 to N - 1.
    pub index: usize,
    /// N, at least 1.
    pub count: usize,
}

impl fmt::Display for ShardSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for ShardSpec {
    type Err = ShardSpecError;

    fn from_str(s: &str) -> Result<Self, ShardSpecError> {
        let (i, n) = s.split_once('/').ok_or(ShardSpecError::NoSlash)?;
        let number = |t: &str| t.trim().parse::<usize>().map_err(|_| ShardSpecError::NotANumber(t.into()));
        let (index, count) = (number(i)?, number(n)?);
        if count == 0 {
            return Err(ShardSpecError::NoShards);
        }
        if index >= count {
            return Err(ShardSpecError::IndexTooHigh { index, count });
        }
        Ok(Self { index, count })
    }
}

/// A refused `--shard I/N` (each message ends with the form expected).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ShardSpecError {
    /// It has no `/`.
    #[error("no '/': {SHARD_FORM}")]
    NoSlash,
    /// I or N is not a whole number.
    #[error("'{0}' is not a whole number: {SHARD_FORM}")]
    NotANumber(String),
    /// N is 0.
    #[error("N must be at least 1: {SHARD_FORM}")]
    NoShards,
    /// I is N or more.
    #[error("I = {index} is not below N = {count}: {SHARD_FORM}")]
    IndexTooHigh {
        /// I.
        index: usize,
        /// N.
        count: usize,
    },
}

/// The form of `--shard`, in its errors.
const SHARD_FORM: &str = "expected I/N: shard I of N, I from 0 to N-1 (for example 0/4)";

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(seeds: u64) -> Plan {
        Plan::new(Flags {
            seeds,
            cases: vec![Factor::Mass, Factor::Gravity],
            profiles: vec![Profile::Default, Profile::Paper],
            actions: vec![10, 20, 40, 60],
            iterations: None,
            rescore: None,
            no_face_pushes: false,
        })
        .unwrap()
    }

    /// Regression: `--rescore` rows of the default profile with face pushes were labelled
    /// `rescore`, as the rows without them are, so the two landed in one table. Each setting now
    /// has its own label and folder, and `--no-face-pushes` reaches the scenario.
    #[test]
    fn regression_rows_with_and_without_face_pushes_never_share_a_label() {
        let mut seen = std::collections::HashMap::new();
        for (rescore, no_face) in [(None, false), (Some(0), false), (Some(2), false), (None, true), (Some(2), true)] {
            let mut flags = plan(1).flags;
            (flags.rescore, flags.no_face_pushes, flags.profiles) = (rescore, no_face, vec![Profile::Default]);
            let p = Plan::new(flags).unwrap();
            let row = &p.rows[0];
            let learning = &row.scenario.scenario().learning;
            assert_eq!(learning.face_pushes, !no_face, "{}", row.name);
            let setting = (learning.face_pushes, learning.rescore);
            assert_eq!(*seen.entry(row.tag).or_insert(setting), setting, "{} holds two settings", row.tag);
        }
        assert_eq!(seen.len(), 4, "{:?}", seen.keys());
        // The paper-faithful profile has both off whatever the flags: one label.
        let mut flags = plan(1).flags;
        (flags.rescore, flags.no_face_pushes, flags.profiles) = (Some(2), true, vec![Profile::Paper]);
        let p = Plan::new(flags).unwrap();
        assert_eq!(p.rows[0].tag, "paper");
        assert!(!p.rows[0].scenario.scenario().learning.face_pushes);
        assert_eq!(p.rows[0].scenario.scenario().learning.rescore, 0);
    }

    /// every cell in exactly one shard, the same for the same flags, loads within one
    /// cell's cost of each other.
    #[test]
    fn every_cell_is_in_exactly_one_shard_and_loads_are_balanced() {
        let p = plan(16);
        for n in [1, 2, 3, 7, 16, 200] {
            let shards = p.assign(n);
            assert_eq!(shards.len(), n);
            let mut all: Vec<Cell> = shards.concat();
            all.sort();
            assert_eq!(all, p.cells(), "{n} shards");
            assert_eq!(shards, p.assign(n), "deterministic");
            let loads: Vec<u64> = shards.iter().map(|s| s.iter().map(|c| p.cost(*c)).sum()).collect();
            let (lo, hi) = (loads.iter().min().unwrap(), loads.iter().max().unwrap());
            let biggest = p.cells().iter().map(|c| p.cost(*c)).max().unwrap();
            assert!(hi - lo <= biggest, "{n} shards: loads {loads:?}");
        }
        // Rows are split by seed: some row has seeds in more than one of 4 shards.
        let shards = p.assign(4);
        let holders = |row: usize| shards.iter().filter(|s| s.iter().any(|c| c.row == row)).count();
        assert!((0..p.rows.len()).any(|r| holders(r) > 1));
    }

    #[test]
    fn shard_specs_parse_or_say_why_not() {
        assert_eq!("3/4".parse::<ShardSpec>(), Ok(ShardSpec { index: 3, count: 4 }));
        assert_eq!("0/1".parse::<ShardSpec>().map(|s| s.to_string()), Ok("0/1".into()));
        for (bad, why) in [
            ("4/4", ShardSpecError::IndexTooHigh { index: 4, count: 4 }),
            ("1/0", ShardSpecError::NoShards),
            ("x/2", ShardSpecError::NotANumber("x".into())),
            ("2", ShardSpecError::NoSlash),
            ("-1/2", ShardSpecError::NotANumber("-1".into())),
        ] {
            assert_eq!(bad.parse::<ShardSpec>(), Err(why), "{bad}");
        }
    }
}
