//! Regression tests of scenario input handling (requirement S-8): each names the defect an
//! outside review reproduced, and matches on the error's typed data (field, kind), never on
//! its message.

use super::limits::{FRICTION, MASS, MAX_SPEED, SERVO_STIFFNESS};
use super::*;
use std::path::PathBuf;

/// A fresh folder for one test's files.
fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cp-scn-reg-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The shipped mass scenario with `edit` applied to its text, written in `dir`.
fn shipped_with(dir: &Path, edit: impl FnOnce(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(case_file(Factor::Mass)).unwrap();
    let p = dir.join("mass.toml");
    std::fs::write(&p, edit(text)).unwrap();
    p
}

/// The error of a file made of `text` (its `urdf` found in the shipped assets).
fn error_of(dir: &Path, text: &str) -> ScenarioError {
    let p = dir.join("bad.toml");
    std::fs::write(&p, text).unwrap();
    Scenario::load(&p).unwrap_err()
}

#[test]
fn regression_case_peaks_beyond_the_kinds_this_build_learns_are_refused_not_cut() {
    let dir = folder("peaks");
    let e = error_of(&dir, "[case]\npeaks = [25, 50, 75, 100, 125]\n");
    assert_eq!(e.field, "case.peaks", "{e}");
    assert_eq!(e.value, "[25.0, 50.0, 75.0, 100.0, 125.0]", "{e}");
    assert!(matches!(e.kind, ErrorKind::Rule { .. }), "{e}");
    assert!(matches!(error_of(&dir, "[case]\npeaks = [25]\n").kind, ErrorKind::Rule { .. }));
    assert!(matches!(
        error_of(&dir, "[case]\npeaks = [25, 50, 25]\n").kind,
        ErrorKind::Rule { .. }
    ));
    let p = dir.join("three.toml");
    std::fs::write(&p, "[case]\npeaks = [25, 50, 75]\n").unwrap();
    assert_eq!(Scenario::load(&p).unwrap().case.kinds(), 3);
    // Every fixed-size array, the core's monitor section too.
    for (text, field, expected, found) in [
        ("[world]\ncube_start = [1.4, 0.0, 0.125, 9.0]\n", "world.cube_start", 3, 4),
        ("[trial]\nstart = [1.0, 0.0]\n", "trial.start", 3, 2),
        ("[monitor]\nworkspace_min = [-20.0, -20.0]\n", "monitor.workspace_min", 3, 2),
    ] {
        let e = error_of(&dir, text);
        assert_eq!(
            (e.field.as_str(), e.kind.clone()),
            (field, ErrorKind::Length { expected, found }),
            "{text}: {e}"
        );
    }
}

#[test]
fn regression_file_profile_paper_resolves_exactly_as_the_profile_flag() {
    let dir = folder("profile");
    let file = shipped_with(&dir, |t| format!("profile = \"paper\"\n{t}"));
    let from_file = Scenario::load(&file).unwrap().resolve().unwrap();
    let mut flagged = Scenario::load(&case_file(Factor::Mass)).unwrap();
    flagged.paper_faithful();
    flagged.source = Some(file);
    let from_flag = flagged.resolve().unwrap();
    assert_eq!(from_file, from_flag);
    assert_eq!(from_file.scenario().profile, Profile::Paper);
    assert_eq!(from_file.exec().sensor, causal_probe_core::series::SensorModel::EXACT);
    assert!(!from_file.learner().keep_best && from_file.learner().first_actions == 0);
    // A scenario built in code with the paper profile resolves alike too.
    let mut built = Scenario::reference(Factor::Mass);
    built.profile = Profile::Paper;
    built.source = from_flag.scenario().source.clone();
    assert_eq!(built.resolve().unwrap(), from_flag);
    // A bad profile is a parse error naming the field.
    let e = error_of(&dir, "profile = \"papr\"\n");
    assert_eq!(e.field, "profile", "{e}");
    assert_eq!(e.value, "\"papr\"", "{e}");
    assert!(matches!(e.kind, ErrorKind::Parse { .. }), "{e}");
}

#[test]
fn regression_cube_below_the_ground_is_refused() {
    let e = error_of(&folder("ground"), "[world]\ncube_start = [1.4, 0.0, 0.05]\n");
    assert_eq!(e.field, "world.cube_start", "{e}");
    assert_eq!(e.value, "[1.4, 0.0, 0.05]");
    let ErrorKind::BelowGround { bottom, min_z } = e.kind else {
        panic!("{e}")
    };
    assert!((bottom - -0.075).abs() < 1e-12 && min_z == 0.125, "{e}");
}

#[test]
fn regression_cube_out_of_the_arms_reach_is_refused() {
    let dir = folder("reach");
    // The URDF's arm: shoulder 0.20 m forward of the azimuth axis at 0.80 m, upper arm 1.00 m,
    // forearm 0.80 m, end-effector radius 0.05 m: 1.85 m of reach.
    for start in ["[3.2, 0.0, 0.125]", "[0.0, 3.0, 0.125]", "[1.4, 0.0, 3.0]"] {
        let e = error_of(&dir, &format!("[world]\ncube_start = {start}\n"));
        assert_eq!(e.field, "world.cube_start", "{e}");
        let ErrorKind::OutOfReach { distance, reach } = e.kind else {
            panic!("{e}")
        };
        assert!((reach - 1.85).abs() < 1e-6 && distance > reach, "{e}");
    }
    // Just within reach: the cube's near face 1.80 m ahead of the shoulder, at its height.
    let p = dir.join("near.toml");
    std::fs::write(&p, "[world]\ncube_start = [2.125, 0.0, 0.675]\n").unwrap();
    Scenario::load(&p).unwrap();
}

#[test]
fn regression_cube_inside_the_rover_body_is_refused() {
    let e = error_of(&folder("rover"), "[world]\ncube_start = [-0.5, 0.0, 0.5]\n");
    assert_eq!(e.field, "world.cube_start", "{e}");
    assert_eq!(
        e.kind,
        ErrorKind::InsideRover {
            rover: Box::new([[-1.3, -0.5, 0.4], [-0.1, 0.5, 0.8]])
        },
        "{e}"
    );
}

#[test]
fn regression_extreme_physical_values_are_refused_naming_their_range() {
    let dir = folder("extreme");
    for (text, field, range) in [
        ("[trial]\nmax_speed = 3e38\n", "trial.max_speed", MAX_SPEED),
        ("[trial]\nmax_speed = 1e-30\n", "trial.max_speed", MAX_SPEED),
        ("[world]\nmass = 1e-30\n", "world.mass", MASS),
        ("[world]\nfriction = 1e30\n", "world.friction", FRICTION),
        (
            "[world]\nservo_stiffness = [1e30, 30000.0, 12000.0]\n",
            "world.servo_stiffness[0]",
            SERVO_STIFFNESS,
        ),
        ("[case]\npeaks = [25.0, 1e30]\n", "case.peaks[1]", MASS),
    ] {
        let e = error_of(&dir, text);
        assert_eq!(
            (e.field.as_str(), e.kind.clone()),
            (field, ErrorKind::OutOfRange { range }),
            "{text}: {e}"
        );
    }
    // The CEM's floor is the core's option: at most the box's width, high - low.
    let e = error_of(&dir, "[learning]\nsigma_floor = 1e30\n");
    assert_eq!(e.field, "learning.sigma_floor", "{e}");
    assert!(matches!(e.kind, ErrorKind::Core { .. }), "{e}");
}

#[test]
fn regression_ranges_keep_the_shipped_scenarios_valid_and_unchanged() {
    for f in [Factor::Mass, Factor::Friction, Factor::Gravity] {
        let shipped = Scenario::load(&case_file(f)).unwrap().resolve().unwrap();
        let reference = Scenario::reference(f).resolve().unwrap();
        assert_eq!(shipped.plan(), reference.plan(), "{}", f.name());
        assert_eq!(shipped.exec(), reference.exec(), "{}", f.name());
        assert_eq!(shipped.learner(), reference.learner(), "{}", f.name());
        let mut paper = Scenario::reference(f);
        paper.paper_faithful();
        paper.resolve().unwrap();
    }
}

#[test]
fn regression_core_errors_name_the_files_field_by_type_not_by_text() {
    let dir = folder("core");
    for (text, field) in [
        ("[learning]\nmin_elites = 0\n", "learning.min_elites"),
        ("[learning]\nmin_elites = 0\nactions = 2\n", "learning.min_elites"),
        ("[learning]\naction_high = 11.0\n", "learning.action_high"),
        ("[learning]\naction_low = -11.0\n", "learning.action_low"),
        ("[learning]\naction_high = -0.6\n", "learning.action_high"),
        ("[learning]\nkmeans_max_iterations = 0\n", "learning.kmeans_max_iterations"),
        ("[response]\nbridge_samples = 100\n", "response.bridge_samples"),
        ("[response]\ntrial_retries = 100\n", "response.trial_retries"),
        ("[sensor]\nnoise_sigma = 2.0\n", "sensor.noise_sigma"),
    ] {
        let e = error_of(&dir, text);
        assert_eq!(e.field, field, "{text}: {e}");
        assert!(matches!(e.kind, ErrorKind::Core { .. }), "{text}: {e}");
    }
    // A series too long for this build: the field that overflows it.
    for (text, field) in [
        ("[trial]\nsegment_seconds = 5.0\n", "trial.segment_seconds"),
        ("[trial]\nhold_seconds = 5.0\n", "trial.hold_seconds"),
    ] {
        let e = error_of(&dir, text);
        assert_eq!(e.field, field, "{text}: {e}");
        assert!(matches!(e.kind, ErrorKind::Samples { capacity: 50, .. }), "{text}: {e}");
    }
}

#[test]
fn regression_a_shipped_scenario_copied_elsewhere_finds_its_urdf() {
    let dir = folder("copy");
    let copy = dir.join("mass.toml");
    std::fs::copy(case_file(Factor::Mass), &copy).unwrap();
    let s = Scenario::load(&copy).unwrap();
    let shipped = assets_dir().join("scenarios").join("../arm.urdf");
    assert_eq!(s.urdf_path(), shipped);
    // An arm beside the copy wins over the shipped one.
    std::fs::create_dir_all(dir.join("arm")).unwrap();
    let p = shipped_with(&dir, |t| t.replace("\"../arm.urdf\"", "\"arm/mine.urdf\""));
    std::fs::copy(&shipped, dir.join("arm").join("mine.urdf")).unwrap();
    assert_eq!(Scenario::load(&p).unwrap().urdf_path(), dir.join("arm/mine.urdf"));
    // Found nowhere: the field and every path tried.
    let p = shipped_with(&dir, |t| t.replace("\"../arm.urdf\"", "\"nowhere.urdf\""));
    let e = Scenario::load(&p).unwrap_err();
    assert_eq!(e.field, "world.urdf", "{e}");
    let tried = vec![dir.join("nowhere.urdf"), assets_dir().join("scenarios").join("nowhere.urdf")];
    assert_eq!(e.kind, ErrorKind::UrdfNotFound { tried }, "{e}");
}

#[test]
fn a_second_factor_is_checked_as_the_first_is_and_must_be_another_factor() {
    let dir = folder("second");
    let second = |body: &str| format!("[case]\nfactor = \"mass\"\n[case.second]\n{body}\n");
    let e = error_of(&dir, &second("factor = \"mass\"\npeaks = [25.0, 50.0]\nsigma = 8.0\nminimum = 1.0"));
    assert_eq!((e.field.as_str(), e.value.as_str()), ("case.second.factor", "\"mass\""), "{e}");
    let e = error_of(
        &dir,
        &second("factor = \"friction\"\npeaks = [0.4, 0.4]\nsigma = 0.1\nminimum = 0.05"),
    );
    assert_eq!(e.field, "case.second.peaks", "{e}");
    let e = error_of(
        &dir,
        &second("factor = \"friction\"\npeaks = [0.4, 60.0]\nsigma = 0.1\nminimum = 0.05"),
    );
    assert_eq!(
        (e.field.as_str(), e.kind.clone()),
        ("case.second.peaks[1]", ErrorKind::OutOfRange { range: FRICTION }),
        "{e}"
    );
    let e = error_of(&dir, &second("factor = \"friction\"\npeaks = [0.4, 0.6]"));
    assert!(matches!(e.kind, ErrorKind::Parse { .. }), "a second factor without its sigma: {e}");
}

#[test]
fn the_shipped_two_factor_case_is_the_mass_case_with_the_friction_case_as_its_second() {
    let s = Scenario::load(&assets_dir().join("scenarios").join("mass-friction.toml")).unwrap();
    let (mass, friction) = (Scenario::reference(Factor::Mass), Scenario::reference(Factor::Friction));
    let second = s.case.second_case().unwrap();
    assert_eq!(
        (second.factor, second.peaks, second.sigma, second.minimum),
        (
            friction.case.factor,
            friction.case.peaks,
            friction.case.sigma,
            friction.case.minimum
        )
    );
    let mut one = s.clone();
    one.case.second = None;
    one.case.name = "mass".into();
    one.source = mass.source.clone();
    assert!(!one.learning.face_pushes, "face pushes are not measured on objects of two factors");
    assert!(!one.learning.search_lead, "a stiff push reads friction apart from mass");
    one.learning.face_pushes = mass.learning.face_pushes;
    one.learning.search_lead = mass.learning.search_lead;
    assert_eq!(one, mass);
}
