//! B-3 (docs/requirements.md): `classify` of recorded series. The series of simulated objects
//! written as CSVs read back to the same verdicts, bit for bit; the flight recorder's MCAP of
//! a run gives every trial of its learned action; bad recordings are errors that name the
//! file and what is wrong. (Here rather than in tests/ because it needs the program's binary.)
use std::path::{Path, PathBuf};
use std::process::Command;

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_causal-probe")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A small mass run with a flight recorder, in a fresh folder.
fn small_run(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("causal-probe-classify-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let (out, rec) = (d.join("run"), d.join("trials.mcap"));
    let args = [
        "run",
        "--case",
        "mass",
        "--seeds",
        "1",
        "--actions",
        "6",
        "--iterations",
        "3",
        "--envs",
        "8",
    ];
    let (ok, _, err) = run(&[&args[..], &["--out", out.to_str().unwrap(), "--record", rec.to_str().unwrap()]].concat());
    assert!(ok, "{err}");
    d
}

/// Each line's verdict: what follows the series' name.
fn verdicts(out: &str, marker: &str) -> Vec<String> {
    out.lines()
        .filter_map(|l| l.split_once(marker).map(|(_, v)| v.to_string()))
        .collect()
}

#[test]
fn written_series_read_back_to_the_same_verdicts_and_the_recorder_gives_every_trial() {
    let d = small_run("same");
    let results = d.join("run/results.json");
    let r = results.to_str().unwrap();
    let csv = d.join("csv");
    let (ok, out, err) = run(&[
        "classify",
        "--results",
        r,
        "--objects",
        "5",
        "--write-series",
        csv.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    // "object   0: mass = ..., true class 1: cluster 0 = class 1 (...), confidence ... ok"
    let simulated: Vec<String> = verdicts(&out, ": cluster ")
        .iter()
        .map(|v| v.rsplit_once(' ').unwrap().0.to_string())
        .collect();
    assert_eq!(simulated.len(), 5, "{out}");
    let files: Vec<String> = (0..5)
        .map(|i| csv.join(format!("object_{i:03}.csv")).display().to_string())
        .collect();
    let mut args = vec!["classify", "--results", r];
    for f in &files {
        args.extend(["--series", f.as_str()]);
    }
    let (ok, out, err) = run(&args);
    assert!(ok, "{err}");
    assert_eq!(verdicts(&out, ": cluster "), simulated, "{out}");
    // The recorder holds the learning batch and the held-out trials of the learned action.
    let (ok, out, err) = run(&["classify", "--results", r, "--series", d.join("trials.mcap").to_str().unwrap()]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&results).unwrap()).unwrap();
    let trials = verdicts(&out, "; recorded class ").len();
    assert!(trials >= 8 + v["runs"][0]["heldout_scored"].as_u64().unwrap() as usize, "{out}");
    assert!(
        out.contains(&format!("{trials} recorded series classified")),
        "each against its recorded class: {out}"
    );
    assert!(out.contains("accuracy against the recorded classes: "), "{out}");
}

#[test]
fn a_bad_recording_is_an_error_naming_the_file_and_what_is_wrong() {
    let d = small_run("bad");
    let r = d.join("run/results.json");
    let bad = |name: &str, text: &str| -> String {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        let (ok, _, err) = run(&["classify", "--results", r.to_str().unwrap(), "--series", p.to_str().unwrap()]);
        assert!(!ok && err.contains(name) && !err.contains("panicked"), "{err}");
        err
    };
    assert!(bad("cols.csv", "time,x,y,z\n0,1,2,3\n").contains("no column `t`"));
    assert!(bad("short.csv", "t,x,y,z\n0,1,0,0\n1,1,0,0\n").contains("from 0 s to 1 s"));
    assert!(bad("word.csv", "t,x,y,z\n0,1,0,zero\n").contains("line 2: column `z`: `zero`"));
    assert!(bad("x.mcap", "no").contains("MCAP"));
    let (ok, _, err) = run(&["classify", "--results", r.to_str().unwrap(), "--series", "a.csv", "--objects", "3"]);
    assert!(!ok && err.contains("--objects"), "{err}");
    let _ = std::fs::remove_dir_all(Path::new(&d));
}

/// B-4: `calibrate` fits each seed's response curve and scores it on fresh objects, the same
/// numbers every time; `classify` then reads the factor's value of each series with it.
#[test]
fn calibrate_fits_a_curve_per_seed_and_classify_reads_values_with_it() {
    let d = small_run("value");
    let r = d.join("run/results.json");
    let args = [
        "calibrate",
        "--results",
        r.to_str().unwrap(),
        "--objects",
        "32",
        "--test-objects",
        "24",
    ];
    let (ok, out, err) = run(&args);
    assert!(ok, "{err}");
    assert!(
        out.contains("response curve: Spearman") && out.contains("neighbours: Spearman"),
        "{out}"
    );
    let file = d.join("run/calibration.json");
    let numbers = |p: &Path| {
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("provenance");
        v
    };
    let first = numbers(&file);
    let seed = &first["seeds"][0];
    assert_eq!(
        seed["calibration"]["knots"].as_array().unwrap().len(),
        16,
        "32 objects: 16 knots of 2"
    );
    // The same curve in the core's stored form beside it (what cp_calibration_load reads).
    let parsed: causal_probe_sim::calibration::CalibrationFile = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    for v in &parsed.seeds {
        let bytes = std::fs::read(causal_probe_sim::calibration::stored_path(&file, v.seed)).unwrap();
        let stored = causal_probe_core::calibrate::ResponseCurve::<{ causal_probe_sim::SAMPLES }>::load(&bytes);
        assert_eq!(stored, v.calibration.curve(), "seed {}", v.seed);
    }
    let rho = seed["curve"]["spearman"].as_f64().unwrap();
    assert!((-1.0..=1.0).contains(&rho), "{rho}");
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    assert_eq!(numbers(&file), first, "the same objects, the same numbers");
    let (ok, out, err) = run(&["classify", "--results", r.to_str().unwrap(), "--objects", "3"]);
    assert!(ok, "{err}");
    assert_eq!(out.matches(", mass read as ").count(), 3, "{out}");
    let (ok, _, err) = run(&["calibrate", "--results", r.to_str().unwrap(), "--objects", "3"]);
    assert!(!ok && err.contains("--objects 3"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
