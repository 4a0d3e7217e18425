//! Helpers of the command-line tests (`cli.rs`, `cli_killed.rs`): run the program, write a
//! temporary file, read a results.json without its wall times. Not every file uses every
//! helper, hence `allow(dead_code)` here only.
#![allow(dead_code)]
use std::process::Command;

/// A tiny run: 2 actions x 2 iterations x 4 environments per seed.
pub const TINY: [&str; 10] = [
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

/// Runs the program with `args`: whether it succeeded, its stdout and its stderr.
pub fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_causal-probe")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Writes `text` to a file `name` in this process's temporary folder.
pub fn temp(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("causal-probe-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `results.json` without the wall times, which differ between any two runs.
pub fn without_times(path: &std::path::Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["summary"]["seconds"] = serde_json::Value::Null;
    v["provenance"] = serde_json::Value::Null;
    v["checksum"] = serde_json::Value::Null;
    for r in v["runs"].as_array_mut().unwrap() {
        r["seconds"] = serde_json::Value::Null;
    }
    v
}
