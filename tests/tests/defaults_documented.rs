//! S-13: one default per layer, both written down. The shipped scenario files (the default
//! profile) and the core's `Default`s (the paper's method) must equal the two tables of
//! docs/scenario.md, "Every default, machine-checked", field by field and in both directions.
use causal_probe_core::arm::ArmModel;
use causal_probe_core::cem::CemOptions;
use causal_probe_core::fault::FaultPolicy;
use causal_probe_core::kmeans::KMeansOptions;
use causal_probe_core::learner::LearnerOptions;
use causal_probe_core::series::SensorModel;
use causal_probe_core::trajectory::TrialPlan;
use std::collections::BTreeMap;
use std::path::Path;
use toml::Value;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The rows of a marked table of docs/scenario.md: first cell, then the other cells (code
/// spans unwrapped).
fn table(name: &str) -> Vec<(String, Vec<String>)> {
    let text = std::fs::read_to_string(root().join("docs/scenario.md")).unwrap();
    let (start, end) = (format!("<!-- {name} -->"), format!("<!-- /{name} -->"));
    let body = &text[text.find(&start).expect("start marker")..text.find(&end).expect("end marker")];
    body.lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<String> = l
                .trim_matches('|')
                .split(" | ")
                .map(|c| c.trim().trim_matches('`').to_string())
                .collect();
            let key = cells[0].split('`').next().unwrap().to_string();
            (key, cells[1..].to_vec())
        })
        .collect()
}

fn literal(cell: &str) -> Value {
    toml::from_str::<toml::Table>(&format!("v = {cell}"))
        .unwrap_or_else(|e| panic!("docs/scenario.md: `{cell}` is not a TOML value: {e}"))
        .remove("v")
        .unwrap()
}

fn flatten(prefix: &str, t: &toml::Table, out: &mut BTreeMap<String, Value>) {
    for (k, v) in t {
        match v {
            Value::Table(inner) => flatten(&format!("{prefix}{k}."), inner, out),
            _ => {
                out.insert(format!("{prefix}{k}"), v.clone());
            }
        }
    }
}

#[test]
fn shipped_scenario_files_equal_docs_scenario_md() {
    let rows = table("shipped-defaults");
    assert!(rows.len() > 40, "only {} rows", rows.len());
    for (col, case) in ["mass", "friction", "gravity"].iter().enumerate() {
        let path = root().join(format!("assets/scenarios/{case}.toml"));
        let file: toml::Table = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let mut fields = BTreeMap::new();
        flatten("", &file, &mut fields);
        for (key, cells) in &rows {
            let cell = if cells[col].is_empty() { &cells[0] } else { &cells[col] };
            let documented = literal(cell);
            let shipped = fields.remove(key).unwrap_or_else(|| panic!("{case}.toml has no `{key}`"));
            assert_eq!(
                shipped, documented,
                "{case}.toml `{key}`: file {shipped}, docs/scenario.md {documented}"
            );
        }
        assert!(
            fields.is_empty(),
            "{case}.toml fields missing from docs/scenario.md: {:?}",
            fields.keys()
        );
    }
}

/// Every core default the table lists, as (name, value).
fn core_defaults() -> Vec<(&'static str, Value)> {
    let f = |x: f32| Value::Float(f64::from(x));
    let i = |x: usize| Value::Integer(x as i64);
    let (arm, plan, sensor) = (ArmModel::default(), TrialPlan::default(), SensorModel::default());
    let (l, k, c, p) = (
        LearnerOptions::default(),
        KMeansOptions::default(),
        CemOptions::default(),
        FaultPolicy::default(),
    );
    let joints = arm
        .joints
        .iter()
        .map(|j| Value::Array(vec![f(j.lower.to_degrees()), f(j.upper.to_degrees()), f(j.max_torque)]))
        .collect();
    vec![
        ("ArmModel::default().base_height", f(arm.base_height)),
        ("ArmModel::default().shoulder_offset", f(arm.shoulder_offset)),
        ("ArmModel::default().upper_arm", f(arm.upper_arm)),
        ("ArmModel::default().forearm", f(arm.forearm)),
        ("ArmModel::default().effector_radius", f(arm.effector_radius)),
        ("ArmModel::default().ground_height", f(arm.ground_height)),
        ("ArmModel::default().joints", Value::Array(joints)),
        ("ArmModel::default().max_effector_speed", f(arm.max_effector_speed)),
        (
            "TrialPlan::default().start",
            Value::Array(plan.start.iter().map(|v| f(*v)).collect()),
        ),
        ("TrialPlan::default().dt", f(plan.dt)),
        ("TrialPlan::default().segment_ticks", i(plan.segment_ticks as usize)),
        ("TrialPlan::default().hold_ticks", i(plan.hold_ticks as usize)),
        ("TrialPlan::default().sample_every", i(plan.sample_every as usize)),
        ("TrialPlan::default().samples", i(plan.samples)),
        ("SensorModel::default().resolution", f(sensor.resolution)),
        ("SensorModel::default().noise_sigma", f(sensor.noise_sigma)),
        ("LearnerOptions::default().iterations", i(l.iterations)),
        ("LearnerOptions::default().actions", i(l.actions)),
        ("LearnerOptions::default().environments", i(l.environments)),
        ("LearnerOptions::default().alpha", f(l.alpha)),
        ("LearnerOptions::default().first_actions", i(l.first_actions)),
        ("LearnerOptions::default().keep_best", Value::Boolean(l.keep_best)),
        ("LearnerOptions::default().rescore", i(l.rescore)),
        (
            "LearnerOptions::default().max_consecutive_failures",
            i(l.max_consecutive_failures as usize),
        ),
        ("LearnerOptions::default().draw_retries", i(l.draw_retries as usize)),
        (
            "LearnerOptions::default().reward_within_groups",
            Value::Boolean(l.reward_within_groups),
        ),
        ("KMeansOptions::default().restarts", i(k.restarts as usize)),
        ("KMeansOptions::default().max_iterations", i(k.max_iterations as usize)),
        ("KMeansOptions::default().tolerance", f(k.tolerance)),
        ("CemOptions::default().low", f(c.low)),
        ("CemOptions::default().high", f(c.high)),
        ("CemOptions::default().elite_fraction", f(c.elite_fraction)),
        ("CemOptions::default().min_elites", i(c.min_elites)),
        ("CemOptions::default().smoothing", f(c.smoothing)),
        ("CemOptions::default().sigma_floor", f(c.sigma_floor)),
        (
            "CemOptions::default().hold_when_uninformative",
            Value::Boolean(c.hold_when_uninformative),
        ),
        ("CemOptions::default().search_lead", Value::Boolean(c.search_lead)),
        ("CemOptions::default().lead_low", f(c.lead_low)),
        ("CemOptions::default().lead_high", f(c.lead_high)),
        ("FaultPolicy::default().bridge", i(usize::from(p.bridge))),
        ("FaultPolicy::default().retries", i(usize::from(p.retries))),
    ]
}

/// Equal as the core stores them: documented floats rounded to f32 (1e-6 relative for values
/// the core derives, such as degrees to radians and back).
fn same(core: &Value, documented: &Value) -> bool {
    match (core, documented) {
        (Value::Float(a), Value::Float(b)) => (a - f64::from(*b as f32)).abs() <= 1e-6 * b.abs().max(1.0),
        (Value::Array(a), Value::Array(b)) => a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same(x, y)),
        _ => core == documented,
    }
}

#[test]
fn core_defaults_equal_docs_scenario_md() {
    let rows = table("core-defaults");
    let core = core_defaults();
    assert_eq!(
        rows.len(),
        core.len(),
        "docs/scenario.md lists {} core defaults, the test {}",
        rows.len(),
        core.len()
    );
    for (name, value) in &core {
        let (_, cells) = rows
            .iter()
            .find(|(k, _)| k == name)
            .unwrap_or_else(|| panic!("docs/scenario.md does not list `{name}`"));
        let documented = literal(&cells[0]);
        assert!(same(value, &documented), "`{name}`: core {value}, docs/scenario.md {documented}");
    }
}
