//! Flags shared by several subcommands (the case, the scenario file, the profile; faults; the
//! learning flags of `run`), and how they are applied over a scenario file.

use causal_probe_sim::scenario::{Factor, OverrideError, Overrides, RunConfig, case_file};
pub use causal_probe_sim::scenario::{Physics, Profile};
use std::path::PathBuf;

#[derive(clap::Args, Clone)]
pub struct ScenarioArgs {
    /// Test case (its scenario file in assets/scenarios).
    #[arg(long, value_enum, default_value = "mass")]
    pub case: Factor,
    /// A scenario file to use instead of the case's shipped one.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Sensor profile.
    #[arg(long, value_enum, default_value = "default")]
    pub profile: Profile,
    /// Physics settings over the scenario file's (default: the file's, fast when shipped).
    #[arg(long, value_enum)]
    pub physics: Option<Physics>,
    /// Turn off the exact speed shortcut (untouched rollouts answered from a cube-only world).
    #[arg(long)]
    pub no_shortcuts: bool,
}

/// Injected hardware faults (of `run` and `bench`: the commands that simulate in process).
#[derive(clap::Args, Clone, Default)]
pub struct FaultArgs {
    /// Inject faults: NAME=VALUE, repeatable, over the scenario's `[faults]` (for example
    /// `--fault sensor_dropout=0.02 --fault timeout=0.005`; docs/faults.md lists the names).
    #[arg(long = "fault", value_name = "NAME=VALUE")]
    pub faults: Vec<String>,
}

/// Learning flags (of `run`), over the scenario file's `[learning]`.
#[derive(clap::Args, Clone, Default)]
pub struct LearningArgs {
    /// Actions per iteration.
    #[arg(long)]
    pub actions: Option<usize>,
    /// CEM iterations.
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Environments per action (even).
    #[arg(long)]
    pub envs: Option<usize>,
    /// Carry the best action so far into every iteration (default profile: on).
    #[arg(long, overrides_with = "no_keep_best")]
    pub keep_best: bool,
    /// Do not carry the best action so far into later iterations.
    #[arg(long)]
    pub no_keep_best: bool,
    /// No CEM update after an iteration where every action tied (default profile: on).
    #[arg(long, overrides_with = "no_hold_uninformative")]
    pub hold_uninformative: bool,
    /// Update the CEM after every iteration, even when every action tied.
    #[arg(long)]
    pub no_hold_uninformative: bool,
    /// Search each action's contact lead: a compliant arm near the object (default profile: on).
    #[arg(long, overrides_with = "stiff")]
    pub search_lead: bool,
    /// Stiff actions only (the paper's arm).
    #[arg(long)]
    pub stiff: bool,
    /// Propose face pushes for the first iteration (docs/results.md, "Face pushes").
    #[arg(long, overrides_with = "no_face_pushes")]
    pub face_pushes: bool,
    /// No face pushes: the first iteration drawn uniformly.
    #[arg(long)]
    pub no_face_pushes: bool,
    /// Actions in the first iteration (the larger of this and --actions; 0 = --actions).
    #[arg(long)]
    pub first_actions: Option<usize>,
    /// Score the best K actions of each iteration again on fresh environments (0 = off).
    #[arg(long)]
    pub rescore: Option<usize>,
    /// Held-out environments the final action is scored on (even, 2-64).
    #[arg(long)]
    pub heldout: Option<usize>,
}

/// `n thing` or `n things`.
pub fn plural(n: u64, thing: &str) -> String {
    if n == 1 { format!("1 {thing}") } else { format!("{n} {thing}s") }
}

/// A `--flag` / `--no-flag` pair: `Some(true)`, `Some(false)`, or `None` (the file decides).
pub fn switch(yes: bool, no: bool) -> Option<bool> {
    match (yes, no) {
        (true, _) => Some(true),
        (_, true) => Some(false),
        _ => None,
    }
}

/// The scenario the flags select: the case's file or `--scenario`, with the flags over it.
///
/// # Errors
/// The refused file or value, naming the flag that set it where one did.
pub fn load_scenario(a: &ScenarioArgs, l: &LearningArgs, faults: &FaultArgs) -> Result<RunConfig, String> {
    let path = a.scenario.clone().unwrap_or_else(|| case_file(a.case));
    let o = Overrides {
        actions: l.actions,
        iterations: l.iterations,
        environments: l.envs,
        keep_best: switch(l.keep_best, l.no_keep_best),
        hold_when_uninformative: switch(l.hold_uninformative, l.no_hold_uninformative),
        search_lead: switch(l.search_lead, l.stiff),
        face_pushes: switch(l.face_pushes, l.no_face_pushes),
        first_actions: l.first_actions,
        rescore: l.rescore,
        heldout_environments: l.heldout,
        no_shortcuts: a.no_shortcuts,
        physics: a.physics,
        profile: a.profile,
        faults: faults.faults.clone(),
    };
    o.load(&path).map_err(|e| match e {
        OverrideError::Scenario(e) => match flag_of(&e.field, l) {
            Some(flag) => format!("{flag} {}: {}", e.value, e.kind),
            None => format!("{e} (after command-line flags)"),
        },
        e => e.to_string(),
    })
}

/// The command-line flag that set scenario field `field`, if one did.
fn flag_of(field: &str, l: &LearningArgs) -> Option<&'static str> {
    let set = |flag: &'static str, given: bool| given.then_some(flag);
    match field {
        "learning.actions" => set("--actions", l.actions.is_some()),
        "learning.iterations" => set("--iterations", l.iterations.is_some()),
        "learning.environments" => set("--envs", l.envs.is_some()),
        "learning.first_actions" => set("--first-actions", l.first_actions.is_some()),
        "learning.rescore" => set("--rescore", l.rescore.is_some()),
        "learning.heldout_environments" => set("--heldout", l.heldout.is_some()),
        _ => None,
    }
}

/// Refuses, for a command whose link carries one factor per trial to a flight side built for
/// two kinds, a two-factor case and a case of more than two kinds.
///
/// # Errors
/// The case's name and what runs it instead.
pub fn one_factor(s: &RunConfig, command: &str) -> Result<(), String> {
    let case = &s.scenario().case;
    match &case.second {
        None if case.kinds() == 2 => Ok(()),
        None => Err(format!(
            "case {}: `{command}` links to a flight side built for 2 kinds, and this case has {} peaks; run it in process with `run`",
            case.name,
            case.kinds()
        )),
        Some(f) => Err(format!(
            "case {}: `{command}` carries one factor per trial over its link, and this case has a second ([case.second] factor {}); run it in process with `run` or `factors`",
            case.name,
            f.factor.name()
        )),
    }
}
