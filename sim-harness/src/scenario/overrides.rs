//! Settings given over a scenario file (the command line's flags, a reproduction's rows): the
//! profile, the physics, learning numbers and injected faults, applied in one fixed order and
//! then validated again.

use super::{FaultFlagError, FaultsConfig, Profile, RunConfig, Scenario, ScenarioError, WorldConfig};
use std::fmt;
use std::path::Path;

/// Physics settings over the scenario file's `[world]` (docs/performance.md, S-14).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Physics {
    /// One solver iteration per tick with speculative joint limits (the shipped files').
    Fast,
    /// Rapier's 4 solver iterations per tick and its released joint limits (about x2 slower).
    Accurate,
}

impl Physics {
    /// Sets `world`'s physics to this one.
    pub fn apply(self, world: &mut WorldConfig) {
        match self {
            Self::Fast => world.fast_physics(),
            Self::Accurate => world.accurate_physics(),
        }
    }
}

/// What is set over the file; `None` keeps the file's value.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// `learning.actions`.
    pub actions: Option<usize>,
    /// `learning.iterations`.
    pub iterations: Option<usize>,
    /// `learning.environments`.
    pub environments: Option<usize>,
    /// `learning.keep_best`.
    pub keep_best: Option<bool>,
    /// `learning.hold_when_uninformative`.
    pub hold_when_uninformative: Option<bool>,
    /// `learning.search_lead`.
    pub search_lead: Option<bool>,
    /// `learning.face_pushes`.
    pub face_pushes: Option<bool>,
    /// `learning.first_actions`.
    pub first_actions: Option<usize>,
    /// `learning.rescore`.
    pub rescore: Option<usize>,
    /// `learning.heldout_environments`.
    pub heldout_environments: Option<usize>,
    /// Turn off `world.share_untouched` (the exact speed shortcuts).
    pub no_shortcuts: bool,
    /// The physics settings of `[world]`.
    pub physics: Option<Physics>,
    /// The profile ([`Scenario::paper_faithful`] for [`Profile::Paper`]).
    pub profile: Profile,
    /// `NAME=VALUE` assignments over `[faults]` ([`FaultsConfig::set`]).
    pub faults: Vec<String>,
}

/// Why a scenario with overrides was refused.
#[derive(Clone, Debug, PartialEq)]
pub enum OverrideError {
    /// The file itself is refused (the field is named).
    File(ScenarioError),
    /// The scenario after the overrides is refused: a value an override set, or one the file
    /// holds that an override made invalid (the field is named).
    Scenario(ScenarioError),
    /// A fault assignment is refused.
    Fault(FaultFlagError),
}

impl fmt::Display for OverrideError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::File(e) => write!(f, "{e}"),
            Self::Scenario(e) => write!(f, "{e} (after the overrides)"),
            Self::Fault(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for OverrideError {}

impl Overrides {
    /// The scenario file at `path` with these overrides, validated.
    ///
    /// # Errors
    /// [`OverrideError`]: the file, a fault assignment, or a value the overrides set.
    pub fn load(&self, path: &Path) -> Result<RunConfig, OverrideError> {
        let mut s = Scenario::load(path).map_err(OverrideError::File)?;
        self.apply(&mut s)?;
        s.resolve().map_err(OverrideError::Scenario)
    }

    /// Sets the overridden fields of `s`.
    fn apply(&self, s: &mut Scenario) -> Result<(), OverrideError> {
        let l = &mut s.learning;
        let set = |slot: &mut usize, v: Option<usize>| {
            if let Some(v) = v {
                *slot = v;
            }
        };
        set(&mut l.actions, self.actions);
        set(&mut l.iterations, self.iterations);
        set(&mut l.environments, self.environments);
        set(&mut l.first_actions, self.first_actions);
        set(&mut l.rescore, self.rescore);
        set(&mut l.heldout_environments, self.heldout_environments);
        if let Some(v) = self.keep_best {
            l.keep_best = v;
        }
        if let Some(v) = self.hold_when_uninformative {
            l.hold_when_uninformative = v;
        }
        if let Some(v) = self.search_lead {
            l.search_lead = v;
        }
        if let Some(v) = self.face_pushes {
            l.face_pushes = v;
        }
        if self.no_shortcuts {
            s.world.share_untouched = false;
        }
        if let Some(physics) = self.physics {
            physics.apply(&mut s.world);
        }
        if self.profile == Profile::Paper {
            s.paper_faithful();
        }
        let faults: &mut FaultsConfig = &mut s.faults;
        for f in &self.faults {
            faults.set(f).map_err(OverrideError::Fault)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Factor, case_file};

    fn world_physics(physics: Option<Physics>) -> (usize, bool) {
        let o = Overrides {
            physics,
            ..Overrides::default()
        };
        let c = o.load(&case_file(Factor::Mass)).unwrap();
        (c.scenario().world.solver_iterations, c.scenario().world.speculative_joint_limits)
    }

    #[test]
    fn physics_sets_both_world_fields_and_absent_keeps_the_file() {
        assert_eq!(world_physics(None), (1, true), "shipped files: the fast physics");
        assert_eq!(world_physics(Some(Physics::Fast)), (1, true));
        assert_eq!(world_physics(Some(Physics::Accurate)), (4, false));
    }

    #[test]
    fn a_value_an_override_set_is_refused_naming_its_field() {
        let o = Overrides {
            environments: Some(15),
            ..Overrides::default()
        };
        match o.load(&case_file(Factor::Mass)) {
            Err(OverrideError::Scenario(e)) => assert_eq!(e.field, "learning.environments"),
            other => panic!("{other:?}"),
        }
        let o = Overrides {
            faults: vec!["nosuch=1".into()],
            ..Overrides::default()
        };
        assert!(matches!(o.load(&case_file(Factor::Mass)), Err(OverrideError::Fault(_))));
    }
}
