use super::*;

const GEOMETRY: FaceGeometry = FaceGeometry {
    start: [1.0, 0.0, 0.3],
    object: [1.4, 0.0, 0.125],
    half_extent: 0.125,
};

fn searched() -> CemOptions {
    CemOptions {
        search_lead: true,
        ..CemOptions::DEFAULT
    }
}

#[test]
fn pushes_come_down_behind_the_near_face_and_push_along_the_line() {
    let mut out = [Action::<3>::default(); MAX_FACE_PUSHES];
    let n = face_pushes(&GEOMETRY, &searched(), &mut out).unwrap();
    assert_eq!(n, MAX_FACE_PUSHES);
    // The first: 0.05 m behind the face (x = 1.4 - 0.125 - 0.05), at the centre's height,
    // then half the gap, then the other half and 0.02 m past the face.
    let a = out[0];
    assert!((a.steps[0][0] - 0.225).abs() < 1e-6 && a.steps[0][1] == 0.0, "{a:?}");
    assert!((a.steps[0][2] + 0.175).abs() < 1e-6, "{a:?}");
    assert!((a.steps[1][0] - 0.025).abs() < 1e-6 && a.steps[1][1] == 0.0, "{a:?}");
    assert!((a.steps[2][0] - 0.045).abs() < 1e-6 && a.steps[2][1] == 0.0, "{a:?}");
    // The pushes end at the face plus each depth, whatever the gap.
    for (g, gap) in GAPS.iter().enumerate() {
        for (d, depth) in DEPTHS.iter().enumerate() {
            let a = out[(g * DEPTHS.len() + d) * LEADS];
            let end = 1.0 + a.steps.iter().map(|s| s[0]).sum::<f32>();
            assert!((end - (1.275 + depth)).abs() < 1e-6, "gap {gap} depth {depth}: {a:?}");
        }
    }
    // Every lead in the box, five distinct ones per push.
    let o = searched();
    assert!(out.iter().all(|a| a.lead > o.lead_low && a.lead < o.lead_high));
    assert!(out[..LEADS].windows(2).all(|w| w[0].lead < w[1].lead));
}

#[test]
fn an_object_off_the_axis_is_pushed_along_its_own_direction() {
    let g = FaceGeometry {
        object: [1.3, 0.3, 0.1],
        half_extent: 0.1,
        ..GEOMETRY
    };
    let mut out = [Action::<3>::default(); 4];
    face_pushes(&g, &CemOptions::DEFAULT, &mut out).unwrap();
    for a in out {
        let p = a.steps[1];
        // Parallel to (0.3, 0.3): the push points at the object.
        assert!((p[0] - p[1]).abs() < 1e-6 && p[0] > 0.0, "{a:?}");
        assert_eq!(a.lead, NO_LEAD, "the lead is not searched: stiff");
    }
}

#[test]
fn the_count_follows_the_buffer_and_the_lead_search() {
    let mut small = [Action::<3>::default(); 3];
    assert_eq!(face_pushes(&GEOMETRY, &searched(), &mut small), Ok(3));
    let mut big = [Action::<3>::default(); 2 * MAX_FACE_PUSHES];
    let stiff = GAPS.len() * DEPTHS.len();
    assert_eq!(face_pushes(&GEOMETRY, &CemOptions::DEFAULT, &mut big), Ok(stiff));
    assert!(
        big[stiff..].iter().all(|a| *a == Action::default()),
        "nothing written past the count"
    );
}

#[test]
fn entries_are_clipped_to_the_action_box() {
    let far = FaceGeometry {
        object: [3.0, 0.0, 0.125],
        ..GEOMETRY
    };
    let mut out = [Action::<3>::default(); MAX_FACE_PUSHES];
    face_pushes(&far, &searched(), &mut out).unwrap();
    let o = searched();
    assert!(
        out.iter()
            .flat_map(|a| a.steps.iter().flatten())
            .all(|v| *v >= o.low && *v <= o.high)
    );
    assert_eq!(out[0].steps[0][0], o.high);
}

#[test]
fn bad_geometry_and_short_actions_are_typed_errors() {
    let mut out = [Action::<3>::default(); 4];
    let nan = FaceGeometry {
        object: [f32::NAN, 0.0, 0.1],
        ..GEOMETRY
    };
    assert!(matches!(
        face_pushes(&nan, &searched(), &mut out),
        Err(FaceError::Geometry { field: "object", .. })
    ));
    let flat = FaceGeometry {
        half_extent: 0.0,
        ..GEOMETRY
    };
    assert!(matches!(
        face_pushes(&flat, &searched(), &mut out),
        Err(FaceError::Geometry { field: "half_extent", .. })
    ));
    let under = FaceGeometry {
        object: [1.0, 0.0, 0.1],
        ..GEOMETRY
    };
    assert_eq!(face_pushes(&under, &searched(), &mut out), Err(FaceError::NoDirection));
    let mut two = [Action::<2>::default(); 1];
    face_pushes(&GEOMETRY, &searched(), &mut two).unwrap();
    assert!((two[0].steps[1][0] - 0.07).abs() < 1e-6, "one stage with 2 vectors: {:?}", two[0]);
    let mut one = [Action::<1>::default(); 4];
    assert_eq!(
        face_pushes(&GEOMETRY, &searched(), &mut one),
        Err(FaceError::TooFewSteps { steps: 1 })
    );
    assert_eq!(out, [Action::<3>::default(); 4], "nothing written on an error");
}
