//! C-14: a compliant action (a contact lead) pushes with a bounded force: in the simulated
//! world, the push that moves a light cube and a heavy one alike with a stiff arm moves the
//! light one and barely the heavy one with a lead of 5 mrad, its commands held back near the
//! cube; the same push staying clear of the cube is the stiff one, bit for bit.
use causal_probe_core::trajectory::Action;
use causal_probe_core::trial::TrialReport;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::scenario::Factor;
use causal_probe_tests::scenario;

const PUSH: [[f32; 3]; 3] = [[0.20, 0.0, -0.175], [0.15, 0.0, 0.0], [0.0; 3]];

/// How far (m, along x) a cube of `mass` kg moved under `action`, and the trial's report.
fn pushed(bench: &SimBench, mass: f64, action: &Action<3>) -> (f32, TrialReport) {
    causal_probe_tests::pushed(bench, mass, 11, action)
}

#[test]
fn a_contact_lead_bounds_the_push() {
    let bench = SimBench::new(&causal_probe_tests::config(&scenario(Factor::Mass)), 1).unwrap();
    let stiff = Action::stiff(PUSH);
    let soft = Action { steps: PUSH, lead: 0.005 };
    let (light_stiff, r) = pushed(&bench, 15.0, &stiff);
    let (heavy_stiff, _) = pushed(&bench, 60.0, &stiff);
    assert_eq!(r.held_back_ticks, 0, "a stiff action holds nothing back");
    let (light, r_light) = pushed(&bench, 15.0, &soft);
    let (heavy, r_heavy) = pushed(&bench, 60.0, &soft);
    assert!(
        heavy_stiff > 0.5 * light_stiff,
        "stiff: light {light_stiff} m, heavy {heavy_stiff} m"
    );
    assert!(light > 0.05 && heavy < 0.2 * light, "lead: light {light} m, heavy {heavy} m");
    assert!(
        r_light.held_back_ticks > 0 && r_heavy.held_back_ticks > 0,
        "{r_light:?} {r_heavy:?}"
    );
    assert!(r_heavy.min_clearance <= 0.3, "{r_heavy:?}");
}

#[test]
fn a_compliant_action_clear_of_the_cube_is_the_stiff_one() {
    let bench = SimBench::new(&causal_probe_tests::config(&scenario(Factor::Mass)), 1).unwrap();
    let lift = [[-0.2, 0.0, 0.3], [0.0, 0.3, 0.1], [0.0; 3]];
    let (moved_stiff, stiff) = pushed(&bench, 40.0, &Action::stiff(lift));
    let (moved_soft, soft) = pushed(&bench, 40.0, &Action { steps: lift, lead: 1e-4 });
    assert!(soft.min_clearance > 0.3 && soft.held_back_ticks == 0, "{soft:?}");
    let soft = TrialReport {
        lead_margin: stiff.lead_margin,
        ..soft
    }; // the one difference
    assert_eq!((moved_stiff.to_bits(), stiff), (moved_soft.to_bits(), soft));
}
