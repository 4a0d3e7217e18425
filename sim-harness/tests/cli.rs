//! Checks the command-line program: bad flags and bad scenario files exit non-zero with a
//! message naming the file, the field and the value, never a panic; `budget` prints sizes.
use std::process::Command;

mod common;
use common::{TINY, run, temp, without_times};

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
    assert!(!ok && err.contains("--actions 500"), "the flag is named: {err}");
    let (ok, _, err) = run(&["run", "--envs", "7"]);
    assert!(!ok && err.contains("--envs 7"), "the flag is named: {err}");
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
fn factors_needs_a_second_factor_and_the_hil_commands_refuse_one() {
    let (ok, _, err) = run(&["factors", "--case", "mass", "--seeds", "1"]);
    assert!(
        !ok && err.contains("case mass has one factor") && err.contains("[case.second]"),
        "{err}"
    );
    let two = format!("{}/../assets/scenarios/mass-friction.toml", env!("CARGO_MANIFEST_DIR"));
    let (ok, _, err) = run(&["flight", "--link", "unix:/nonexistent/cp.sock", "--scenario", &two]);
    assert!(!ok && err.contains("`flight` carries one factor per trial"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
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
    // Which refusal it is: checkpoint::tests::edited_foreign_or_broken_results_are_refused_by_kind.
    assert!(
        !ok && err.contains("results.json") && err.contains("learning.iterations"),
        "the file and the field: {err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_resume_refuses_an_edited_results_file() {
    let dir = std::env::temp_dir().join(format!("causal-probe-edit-{}", std::process::id()));
    let out = dir.to_str().unwrap();
    let mut args = vec!["run", "--seeds", "2", "--out", out];
    args.extend_from_slice(&TINY);
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    let file = dir.join("results.json");
    let text = std::fs::read_to_string(&file).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["runs"][1]["heldout"]["reward"] = serde_json::json!(0.42);
    std::fs::write(&file, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let mut again = args.clone();
    again[2] = "3";
    again.push("--resume");
    let (ok, _, err) = run(&again);
    assert!(!ok && err.contains("results.json"), "refused, naming the file: {err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn regression_a_results_file_with_its_checksum_emptied_or_removed_is_refused_by_resume() {
    let dir = std::env::temp_dir().join(format!("causal-probe-nosum-{}", std::process::id()));
    let out = dir.to_str().unwrap();
    let mut args = vec!["run", "--seeds", "1", "--out", out];
    args.extend_from_slice(&TINY);
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    let file = dir.join("results.json");
    let text = std::fs::read_to_string(&file).unwrap();
    let mut again = args.clone();
    again[2] = "2";
    again.push("--resume");
    for edit in ["empty", "removed"] {
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["runs"][0]["faults"]["sensor_lost"] = serde_json::json!(7);
        match edit {
            "empty" => v["checksum"] = serde_json::json!(""),
            _ => drop(v.as_object_mut().unwrap().remove("checksum")),
        }
        std::fs::write(&file, serde_json::to_string_pretty(&v).unwrap()).unwrap();
        let (ok, _, err) = run(&again);
        assert!(!ok && err.contains("results.json"), "{edit}: refused, naming the file: {err}");
        let after: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
        assert_eq!(
            after["runs"][0]["faults"]["sensor_lost"], 7,
            "{edit}: the refused file was left as it was"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigint_finishes_the_write_and_exits_130_saying_how_to_resume() {
    let dir = std::env::temp_dir().join(format!("causal-probe-int-{}", std::process::id()));
    let mut args = vec!["run", "--seeds", "50", "--out", dir.to_str().unwrap()];
    args.extend_from_slice(&TINY);
    let child = Command::new(env!("CARGO_BIN_EXE_causal-probe"))
        .args(&args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let sent = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("--resume"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn regression_sigterm_to_plant_does_not_suggest_resume() {
    let sock = std::env::temp_dir().join(format!("causal-probe-term-{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&sock);
    let listen = format!("unix:{}", sock.display());
    let child = Command::new(env!("CARGO_BIN_EXE_causal-probe"))
        .args(["plant", "--listen", &listen])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    for _ in 0..300 {
        if sock.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let sent = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted") && !err.contains("--resume"), "{err}");
    let _ = std::fs::remove_file(&sock);
}

#[test]
fn regression_plant_and_flight_help_do_not_offer_fault_injection() {
    for (command, offers) in [("plant", false), ("flight", false), ("run", true), ("bench", true)] {
        let (ok, out, err) = run(&[command, "--help"]);
        assert!(ok, "{command}: {err}");
        assert_eq!(out.contains("--fault "), offers, "{command} --help:\n{out}");
    }
    let (ok, _, err) = run(&["plant", "--listen", "unix:/nonexistent/x.sock", "--fault", "timeout=0.1"]);
    assert!(!ok && err.contains("--fault"), "an unknown flag is refused by name: {err}");
}

#[test]
fn regression_classify_refuses_a_million_objects_at_once() {
    let (ok, _, err) = run(&["classify", "--results", "/nonexistent/results.json", "--objects", "1000000"]);
    assert!(!ok && err.contains("--objects 1000000") && err.contains("10000"), "{err}");
}

#[test]
fn regression_a_flag_out_of_range_names_the_flag_not_the_shipped_file() {
    let (ok, _, err) = run(&["run", "--envs", "15", "--seeds", "1", "--out", "/nonexistent/out"]);
    assert!(!ok && err.contains("--envs 15") && !err.contains("mass.toml"), "{err}");
}
