//! Checks the command-line program: bad flags and bad scenario files exit non-zero with a
//! message naming the file, the field and the value, never a panic; `budget` prints sizes.
use std::process::Command;

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_causal-probe")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn temp(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("causal-probe-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_scenario_names_file_field_value() {
    let p = temp("bad_mu.toml", "[world]\nfriction = -0.2\n");
    let (ok, _, err) = run(&["run", "--scenario", p.to_str().unwrap(), "--seeds", "1"]);
    assert!(!ok);
    assert!(
        err.contains("bad_mu.toml") && err.contains("world.friction") && err.contains("-0.2"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let p = temp("typo.toml", "[learning]\nactoins = 20\n");
    let (ok, _, err) = run(&["run", "--scenario", p.to_str().unwrap()]);
    assert!(!ok && err.contains("typo.toml") && err.contains("actoins"), "{err}");
    let (ok, _, err) = run(&["run", "--scenario", "/nonexistent/x.toml"]);
    assert!(!ok && err.contains("/nonexistent/x.toml") && err.contains("cannot read"), "{err}");
}

#[test]
fn bad_flags_are_errors_not_panics() {
    let (ok, _, err) = run(&["run", "--actions", "500", "--seeds", "1"]);
    assert!(!ok && err.contains("learning.actions") && err.contains("500"), "{err}");
    let (ok, _, err) = run(&["run", "--envs", "7"]);
    assert!(!ok && err.contains("learning.environments") && err.contains('7'), "{err}");
    let (ok, _, err) = run(&["run", "--case", "density"]);
    assert!(!ok && err.contains("density"), "{err}");
    let (ok, _, err) = run(&["classify", "--results", "/nonexistent/results.json"]);
    assert!(!ok && err.contains("/nonexistent/results.json"), "{err}");
    let p = temp("garbage.json", "{\"not\": 1}");
    let (ok, _, err) = run(&["classify", "--results", p.to_str().unwrap()]);
    assert!(!ok && err.contains("garbage.json") && err.contains("not a results.json"), "{err}");
    assert!(!err.contains("panicked"));
    let (ok, _, err) = run(&["bench", "--learned", p.to_str().unwrap()]);
    assert!(!ok && err.contains("garbage.json") && err.contains("not a results.json"), "{err}");
}

#[test]
fn budget_prints_structure_sizes_and_stack() {
    let (ok, out, err) = run(&["budget"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("Learner<W3,T50,N16,M60,I20>") && out.contains("stack high-water"),
        "{out}"
    );
}

#[test]
fn small_run_writes_every_output_and_classify_reads_it() {
    let dir = std::env::temp_dir().join(format!("causal-probe-cli-run-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let (ok, out, err) = run(&[
        "run",
        "--case",
        "friction",
        "--seeds",
        "1",
        "--actions",
        "4",
        "--iterations",
        "2",
        "--envs",
        "4",
        "--out",
        d,
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("mean |") && out.contains("held-out"), "{out}");
    for f in [
        "results.json",
        "history.csv",
        "reward_curve.png",
        "reward_curve.svg",
        "clustered_series.png",
        "clustered_series.svg",
    ] {
        let meta = std::fs::metadata(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(meta.len() > 100, "{f} is empty");
    }
    let csv = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    let (ok, out, err) = run(&[
        "classify",
        "--results",
        dir.join("results.json").to_str().unwrap(),
        "--objects",
        "4",
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("accuracy: "), "{out}");
}

/// `results.json` without the wall times, which differ between any two runs.
fn without_times(path: &std::path::Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["summary"]["seconds"] = serde_json::Value::Null;
    for r in v["runs"].as_array_mut().unwrap() {
        r["seconds"] = serde_json::Value::Null;
    }
    v
}

#[test]
fn reproduce_resume_equals_one_uninterrupted_run() {
    let dir = std::env::temp_dir().join(format!("causal-probe-resume-{}", std::process::id()));
    let (resumed, fresh) = (dir.join("resumed"), dir.join("fresh"));
    let small = ["--cases", "mass", "--actions", "4", "--iterations", "2", "--profiles", "default"];
    let go = |out: &std::path::Path, seeds: &str, extra: &[&str]| {
        let mut args = vec!["reproduce", "--seeds", seeds, "--out", out.to_str().unwrap()];
        args.extend_from_slice(&small);
        args.extend_from_slice(extra);
        let (ok, _, err) = run(&args);
        assert!(ok, "{err}");
    };
    go(&resumed, "1", &[]);
    go(&resumed, "2", &["--resume"]);
    go(&fresh, "2", &[]);
    let row = |d: &std::path::Path| d.join("mass-default-4");
    assert_eq!(
        without_times(&row(&resumed).join("results.json")),
        without_times(&row(&fresh).join("results.json"))
    );
    assert_eq!(
        std::fs::read_to_string(row(&resumed).join("history.csv")).unwrap(),
        std::fs::read_to_string(row(&fresh).join("history.csv")).unwrap()
    );
    // A file from another scenario is refused, naming the file.
    let (ok, _, err) = run(&[
        "reproduce",
        "--seeds",
        "2",
        "--out",
        resumed.to_str().unwrap(),
        "--cases",
        "mass",
        "--actions",
        "4",
        "--iterations",
        "3",
        "--profiles",
        "default",
        "--resume",
    ]);
    assert!(!ok && err.contains("results.json") && err.contains("different scenario"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
