use super::*;
use crate::replay::mcap::FileOut;
use std::time::Instant;

fn folder(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("causal-probe-recorded-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A series that moves along x and rounds to no grid: every bit matters.
fn moving(plan: &TrialPlan) -> SimSeries {
    let mut s = SimSeries::new();
    for i in 0..plan.samples {
        let t = i as f32 / 7.0;
        s.push([1.0 + 0.013 * t, -0.1 * t.sin(), 0.025 + 1e-4 * t]).unwrap();
    }
    s
}

#[test]
fn a_written_csv_reads_back_to_the_same_bits() {
    let (d, plan) = (folder("round"), TrialPlan::default());
    let s = moving(&plan);
    write_csv(&d.join("a.csv"), &s, &plan).unwrap();
    let r = read_csv(&d.join("a.csv"), &plan).unwrap();
    assert_eq!(r.series, s);
    assert_eq!((r.class, r.factor), (None, None));
}

#[test]
fn a_faster_recording_is_resampled_onto_the_sample_times() {
    let (d, plan) = (folder("resample"), TrialPlan::default());
    // 100 Hz from 0 s to 2.6 s, x = t, y = 2 t, z = 1 (columns in another order, one extra).
    let mut text = String::from("z,t,note,y,x\n");
    for i in 0..=260 {
        let t = f64::from(i) / 100.0;
        text.push_str(&format!("1,{t},-,{},{t}\n", 2.0 * t));
    }
    std::fs::write(d.join("fast.csv"), text).unwrap();
    let r = read_csv(&d.join("fast.csv"), &plan).unwrap();
    assert_eq!(r.series.len(), plan.samples);
    for (t, p) in sample_times(&plan).iter().zip(r.series.samples()) {
        assert!(
            (f64::from(p[0]) - t).abs() < 1e-6 && (f64::from(p[1]) - 2.0 * t).abs() < 1e-6 && p[2] == 1.0,
            "{t}: {p:?}"
        );
    }
    let first = sample_times(&plan)[0];
    assert!((first - 0.05).abs() < 1e-8, "20 Hz: {first}");
}

#[test]
fn regression_bad_csv_input_is_named_by_line_and_column() {
    let (d, plan) = (folder("bad"), TrialPlan::default());
    let case = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        read_csv(&p, &plan).unwrap_err()
    };
    let grid: String = (1..=50).map(|i| format!("{},1,0,0\n", f64::from(i) * 0.05)).collect();
    assert!(matches!(case("noz.csv", "t,x,y\n0,1,2\n"), RecordedError::Line { line: 1, why, .. } if why.contains("`z`")));
    let nan = format!("t,x,y,z\n{}", grid.replacen("0.1,1,0,0", "0.1,1,NaN,0", 1));
    assert!(matches!(case("nan.csv", &nan), RecordedError::Line { line: 3, why, .. } if why.contains("`y`") && why.contains("NaN")));
    let back = format!("t,x,y,z\n{}", grid.replacen("0.15000000000000002,", "0.01,", 1));
    assert!(matches!(case("back.csv", &back), RecordedError::Line { line: 4, why, .. } if why.contains("`t`")));
    let short: String = grid.lines().take(49).map(|l| format!("{l}\n")).collect();
    assert!(matches!(
        case("short.csv", &format!("t,x,y,z\n{short}")),
        RecordedError::Coverage { .. }
    ));
    assert!(matches!(case("empty.csv", "t,x,y,z\n"), RecordedError::Coverage { .. }));
    assert!(matches!(
        case("ragged.csv", "t,x,y,z\n0,1,2\n"),
        RecordedError::Line { line: 2, .. }
    ));
    assert!(matches!(read_csv(&d.join("absent.csv"), &plan), Err(RecordedError::Read { .. })));
    std::fs::write(d.join("grid.csv"), format!("t,x,y,z\n{grid}")).unwrap();
    assert!(read_csv(&d.join("grid.csv"), &plan).is_ok(), "the same grid, well formed");
}

/// A flight recorder's file with the given trial messages.
fn recording(path: &Path, trials: &[serde_json::Value]) {
    let mut f = FileOut::create(path, mcap::WriteOptions::default(), Instant::now()).unwrap();
    let ch = f.json_channel(TRIALS_TOPIC, "causal_probe.Trial", "{}").unwrap();
    for t in trials {
        f.json(ch, t);
    }
    f.finish().unwrap();
}

#[test]
fn an_mcap_gives_the_trials_of_the_learned_action_that_did_not_fail() {
    let (d, plan) = (folder("mcap"), TrialPlan::default());
    let s = moving(&plan);
    let ours = SimAction {
        steps: [[0.01, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, -0.01]],
        lead: 0.5,
    };
    let trial = |steps: &[[f32; 3]; 3], lead: Option<f32>, status: &str, env: u32| {
        serde_json::json!({"seed": 2, "batch": 7, "environment": env, "class": 1, "factor": 41.5, "status": status,
            "action": steps, "lead": lead, "series": s.samples()})
    };
    let other = [[0.02, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, -0.01]];
    let path = d.join("trials.mcap");
    recording(
        &path,
        &[
            trial(&ours.steps, Some(0.5), "ok", 0),
            trial(&other, Some(0.5), "ok", 1),
            trial(&ours.steps, None, "ok", 2),
            trial(&ours.steps, Some(0.5), "timeout", 3),
            trial(&ours.steps, Some(0.5), "ok", 4),
        ],
    );
    let got = read(&path, &plan, &ours).unwrap();
    assert_eq!(got.len(), 2, "environments 0 and 4");
    assert_eq!((got[0].series, got[0].class, got[0].factor), (s, Some(1), Some(41.5)));
    assert!(got[1].name.ends_with("seed 2 batch 7 environment 4"), "{}", got[1].name);
    let none = SimAction { steps: other, lead: 0.1 };
    assert!(matches!(read(&path, &plan, &none), Err(RecordedError::Trials { why, .. }) if why.contains("none of its 5 trials")));
    let empty = d.join("empty.mcap");
    recording(&empty, &[]);
    assert!(matches!(read(&empty, &plan, &ours), Err(RecordedError::Trials { why, .. }) if why.contains("no `/trials`")));
    std::fs::write(d.join("junk.mcap"), b"not an mcap").unwrap();
    assert!(matches!(
        read(&d.join("junk.mcap"), &plan, &ours),
        Err(RecordedError::Trials { .. })
    ));
}
