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

/// `results.json` without the wall times, which differ between any two runs.
fn without_times(path: &std::path::Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["summary"]["seconds"] = serde_json::Value::Null;
    v["provenance"] = serde_json::Value::Null;
    v["checksum"] = serde_json::Value::Null;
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
    // Which refusal it is: checkpoint::tests::edited_foreign_or_broken_results_are_refused_by_kind.
    assert!(
        !ok && err.contains("results.json") && err.contains("learning.iterations"),
        "the file and the field: {err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A tiny run: 2 actions x 2 iterations x 4 environments per seed.
const TINY: [&str; 10] = [
    "--case",
    "mass",
    "--actions",
    "2",
    "--first-actions",
    "2",
    "--iterations",
    "2",
    "--envs",
    "4",
];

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

/// When an attempt is killed.
#[derive(Clone, Copy, Debug)]
enum KillAt {
    /// As soon as a temporary file shows that a write is in progress.
    MidWrite,
    /// This many milliseconds after a new seed reached results.json.
    AfterCheckpoint(u64),
    /// Never: let it finish.
    Never,
}

/// Seeds held by the results.json files under `dir`, and the temporary files (writes in
/// progress, or left by a killed process).
fn progress_in(dir: &std::path::Path) -> (u64, Vec<std::path::PathBuf>) {
    let mut seeds = 0;
    let mut writing = Vec::new();
    for p in walk(dir) {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if name.contains(".tmp-") {
            writing.push(p.clone());
        }
        if name == "results.json" {
            let text = std::fs::read_to_string(&p).unwrap();
            assert!(!text.is_empty(), "{} is empty", p.display());
            let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is partial: {e}", p.display()));
            seeds += v["summary"]["seeds"].as_u64().unwrap_or(0);
        }
    }
    (seeds, writing)
}

/// Starts the program and kills it with SIGKILL at `when`, checking all the while that every
/// results.json in `dir` is whole. True when the run had finished.
fn run_or_kill(args: &[&str], when: KillAt, dir: &std::path::Path) -> bool {
    let mut child = Command::new(env!("CARGO_BIN_EXE_causal-probe"))
        .args(args)
        .env("CAUSAL_PROBE_WRITE_DELAY_MS", "150")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    let (seeds_before, stale) = progress_in(dir);
    let mut kill_after: Option<std::time::Instant> = None;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "{args:?} failed: {status}");
            return true;
        }
        assert!(started.elapsed().as_secs() < 300, "{args:?} made no progress");
        let (seeds, writing) = progress_in(dir);
        let kill_now = match when {
            KillAt::MidWrite => writing.iter().any(|p| !stale.contains(p)),
            KillAt::AfterCheckpoint(ms) => {
                if seeds > seeds_before && kill_after.is_none() {
                    kill_after = Some(std::time::Instant::now() + std::time::Duration::from_millis(ms));
                }
                kill_after.is_some_and(|t| std::time::Instant::now() >= t)
            }
            KillAt::Never => false,
        };
        if kill_now {
            child.kill().unwrap();
            child.wait().unwrap();
            progress_in(dir);
            return false;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// Kills `args` at `kills` moments, alternately in the middle of a write and at a pseudo-random
/// time after a seed was saved (so every other attempt makes progress), resuming each time,
/// then lets it finish; returns the number of kills.
fn kill_and_resume(args: &[&str], dir: &std::path::Path, seed: u64, kills: usize, spread_ms: u64) -> usize {
    let mut x = seed;
    for (killed, attempt) in (0..4 * kills + 4).enumerate() {
        x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        let when = match killed {
            k if k >= kills => KillAt::Never,
            k if k % 2 == 0 => KillAt::MidWrite,
            _ => KillAt::AfterCheckpoint((x >> 33) % spread_ms),
        };
        let mut a: Vec<&str> = args.to_vec();
        if attempt > 0 {
            a.push("--resume");
        }
        if run_or_kill(&a, when, dir) {
            return killed;
        }
    }
    panic!("{args:?} never finished");
}

/// SIGKILL at random moments (some during a write), resumed each time, ends with the
/// results of one uninterrupted run, and no reader ever sees a partial results.json.
#[test]
fn killed_runs_resume_to_the_results_of_an_uninterrupted_run() {
    let dir = std::env::temp_dir().join(format!("causal-probe-kill-{}", std::process::id()));
    let (killed, fresh) = (dir.join("killed"), dir.join("fresh"));
    let args = |out: &std::path::Path| {
        let mut a = vec![
            "run".to_string(),
            "--seeds".into(),
            "8".into(),
            "--out".into(),
            out.to_str().unwrap().to_string(),
        ];
        a.extend(TINY.iter().map(|s| s.to_string()));
        a
    };
    let (ka, fa) = (args(&killed), args(&fresh));
    let ka: Vec<&str> = ka.iter().map(String::as_str).collect();
    let fa: Vec<&str> = fa.iter().map(String::as_str).collect();
    let kills = kill_and_resume(&ka, &killed, 7, 10, 300);
    assert!(kills >= 10, "only {kills} kills");
    let (ok, _, err) = run(&fa);
    assert!(ok, "{err}");
    assert_eq!(
        without_times(&killed.join("results.json")),
        without_times(&fresh.join("results.json"))
    );
    assert_eq!(
        std::fs::read_to_string(killed.join("history.csv")).unwrap(),
        std::fs::read_to_string(fresh.join("history.csv")).unwrap()
    );
    let left: Vec<_> = walk(&killed)
        .into_iter()
        .filter(|p| p.to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// R-7 for `reproduce`: a row's finished seeds survive a kill.
#[test]
fn killed_reproductions_resume_to_the_results_of_an_uninterrupted_one() {
    let dir = std::env::temp_dir().join(format!("causal-probe-kill-rep-{}", std::process::id()));
    let (killed, fresh) = (dir.join("killed"), dir.join("fresh"));
    let small = [
        "--cases",
        "mass",
        "--actions",
        "2",
        "--iterations",
        "1",
        "--profiles",
        "default",
        "--seeds",
        "8",
    ];
    let args = |out: &std::path::Path| {
        let mut a = vec!["reproduce".to_string(), "--out".into(), out.to_str().unwrap().to_string()];
        a.extend(small.iter().map(|s| s.to_string()));
        a
    };
    let (ka, fa) = (args(&killed), args(&fresh));
    let ka: Vec<&str> = ka.iter().map(String::as_str).collect();
    let fa: Vec<&str> = fa.iter().map(String::as_str).collect();
    let kills = kill_and_resume(&ka, &killed, 11, 10, 1000);
    assert!(kills >= 10, "only {kills} kills");
    let (ok, _, err) = run(&fa);
    assert!(ok, "{err}");
    let row = |d: &std::path::Path| d.join("mass-default-2");
    assert_eq!(
        without_times(&row(&killed).join("results.json")),
        without_times(&row(&fresh).join("results.json"))
    );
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
