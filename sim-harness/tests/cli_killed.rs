//! Checks that a run or a reproduction killed with SIGKILL at any moment (mid-write, after a
//! checkpoint) leaves only whole results files and resumes to the results of an uninterrupted
//! one.
use std::process::Command;

mod common;
use common::{TINY, run, without_times};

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

/// A closed stdout (`causal-probe ... | head`) ends the program as SIGPIPE ends any Unix tool
/// (files already written are complete: every output is written atomically), never in a panic.
#[cfg(unix)]
#[test]
fn regression_output_into_a_closed_pipe_ends_quietly_not_in_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_causal-probe"))
        .args(["workload", "score", "--reps", "2000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.signal(), Some(13), "ended by SIGPIPE: {:?}", out.status);
}
