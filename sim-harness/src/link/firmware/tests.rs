//! The firmware runner's checks that need no emulator.

use super::*;
use crate::scenario::{Factor, Scenario};

#[test]
fn regression_more_heldout_environments_than_the_board_holds_are_refused_before_the_emulator_starts() {
    let mut s = Scenario::reference(Factor::Mass);
    assert!(
        s.learning.heldout_environments > reference::HELDOUT,
        "the bench scores more than the board"
    );
    let e = fits_the_board(&s.clone().resolve().unwrap()).unwrap_err();
    assert_eq!(
        (e.field, e.value, e.limit),
        ("learning.heldout_environments", 256, reference::HELDOUT)
    );
    s.learning.heldout_environments = reference::HELDOUT;
    assert_eq!(fits_the_board(&s.resolve().unwrap()), Ok(()));
}

#[test]
fn regression_a_board_reset_by_checkpoint_waits_for_one_kept_in_this_session() {
    let dir = std::env::temp_dir().join(format!("causal-probe-reset-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let nvm = dir.join("nvm.bin");
    let _ = std::fs::remove_file(&nvm);
    let started = SystemTime::now();
    let due = || reset_due(ResetAt::FirstCheckpoint, &dir, Duration::ZERO, started);
    assert!(!due(), "no checkpoint yet");
    let f = std::fs::File::create(&nvm).unwrap();
    f.set_modified(started - Duration::from_secs(60)).unwrap();
    assert!(!due(), "a checkpoint of an earlier session");
    f.set_modified(started + Duration::from_millis(1)).unwrap();
    assert!(due(), "a checkpoint kept in this session");
    assert!(!reset_due(
        ResetAt::Elapsed(Duration::from_secs(2)),
        &dir,
        Duration::from_secs(1),
        started
    ));
    assert!(reset_due(
        ResetAt::Elapsed(Duration::from_secs(2)),
        &dir,
        Duration::from_secs(2),
        started
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}
