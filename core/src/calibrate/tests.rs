use super::*;

/// A response that moves along x up to 30 and along y beyond: a bend in series space.
fn bent(value: f32) -> Series<10> {
    let mut s = Series::new();
    for i in 0..10 {
        let t = i as f32 / 10.0;
        s.push([1.0 + t * 0.01 * value.min(30.0), t * 0.01 * (value - 30.0).max(0.0), 0.025])
            .unwrap();
    }
    s
}

#[test]
fn the_response_curve_follows_a_bending_response() {
    let (mut ss, mut vs) = ([Series::new(); 64], [0.0f32; 64]);
    for i in 0..64 {
        vs[i] = 10.0 + 40.0 * ((i * 37) % 64) as f32 / 64.0;
        ss[i] = bent(vs[i]);
    }
    let c = ResponseCurve::fit(&ss, &vs).unwrap();
    assert_eq!(c.knots().count(), KNOTS);
    assert!(c.knots().zip(c.knots().skip(1)).all(|(a, b)| a.1 < b.1), "knots in order of value");
    for v in [11.0f32, 24.0, 30.0, 37.5, 49.0] {
        let got = c.value(&bent(v)).unwrap();
        assert!((got - v).abs() < 0.5, "{v} read as {got}");
    }
    // A stored curve reads the same.
    let again = ResponseCurve::from_knots(c.knots()).unwrap();
    assert_eq!(again, c);
    // Five objects: two knots.
    let few = ResponseCurve::fit(&ss[..5], &vs[..5]).unwrap();
    assert_eq!(few.knots().count(), 2);
}

#[test]
fn a_stored_curve_is_checked_knot_by_knot() {
    let s = bent(20.0);
    let mut short = Series::<10>::new();
    short.push([1.0, 0.0, 0.0]).unwrap();
    assert_eq!(
        ResponseCurve::<10>::from_knots(core::iter::empty()),
        Err(CalibrationError::Count { series: 0, values: 0 })
    );
    let too_many = core::iter::repeat_n((&s, 1.0), KNOTS + 1);
    assert!(matches!(ResponseCurve::from_knots(too_many), Err(CalibrationError::Count { .. })));
    let mixed = [(&s, 1.0), (&short, 2.0)];
    assert_eq!(
        ResponseCurve::from_knots(mixed.into_iter()),
        Err(CalibrationError::Length { index: 1, len: 1 })
    );
    assert_eq!(
        ResponseCurve::from_knots([(&s, f32::NAN)].into_iter()),
        Err(CalibrationError::NonFinite { index: 0 })
    );
    let one = ResponseCurve::from_knots([(&s, 7.0)].into_iter()).unwrap();
    assert_eq!(one.value(&bent(45.0)), Ok(7.0), "one knot: its value");
    assert_eq!(one.value(&short), Err(CalibrationError::Length { index: usize::MAX, len: 1 }));
}

#[test]
fn bad_input_to_a_fit_is_an_error_naming_what_is_wrong() {
    let (mut ss, mut vs) = ([Series::<10>::new(); 8], [0.0f32; 8]);
    for i in 0..8 {
        vs[i] = 10.0 + i as f32;
        ss[i] = bent(vs[i]);
    }
    assert_eq!(
        ResponseCurve::fit(&ss[..3], &vs[..3]),
        Err(CalibrationError::Count { series: 3, values: 3 })
    );
    assert_eq!(
        ResponseCurve::fit(&ss, &vs[..7]),
        Err(CalibrationError::Count { series: 8, values: 7 })
    );
    vs[2] = f32::NAN;
    assert_eq!(ResponseCurve::fit(&ss, &vs), Err(CalibrationError::NonFinite { index: 2 }));
    vs[2] = 12.0;
    ss[5] = Series::new();
    assert_eq!(ResponseCurve::fit(&ss, &vs), Err(CalibrationError::Length { index: 5, len: 0 }));
    let mut order = [[3.0, 0.0], [1.0, 1.0], [2.0, 2.0], [0.0, 3.0]];
    sort_by_first(&mut order);
    assert_eq!(order.map(|q| q[0]), [0.0, 1.0, 2.0, 3.0]);
}

/// `buf` with its CRC recomputed (to reach the checks behind it).
fn resealed<const N: usize>(mut buf: [u8; N]) -> [u8; N] {
    let crc = crate::wire::CRC.checksum(&buf[..N - 4]);
    buf[N - 4..].copy_from_slice(&crc.to_le_bytes());
    buf
}

#[test]
fn a_stored_curve_loads_back_the_same_and_bad_bytes_are_refused() {
    let (mut ss, mut vs) = ([Series::<10>::new(); 12], [0.0f32; 12]);
    for i in 0..12 {
        vs[i] = 10.0 + 3.0 * i as f32;
        ss[i] = bent(vs[i]);
    }
    let c = ResponseCurve::fit(&ss, &vs).unwrap();
    const SIZE: usize = ResponseCurve::<10>::STORED_SIZE;
    let mut buf = [0u8; SIZE];
    assert_eq!(c.store(&mut buf), Ok(SIZE));
    assert_eq!(ResponseCurve::<10>::load(&buf), Ok(c));
    assert_eq!(c.store(&mut buf[..100]), Err(CalibrationError::Buffer { needed: SIZE, given: 100 }));
    let stored = |what| Err(CalibrationError::Stored { what });
    assert_eq!(ResponseCurve::<10>::load(&buf[..100]), stored("the bytes end early"));
    // One flipped bit anywhere is a CRC mismatch.
    for at in [0, 12, SIZE / 2, SIZE - 13, SIZE - 1] {
        let mut bad = buf;
        bad[at] ^= 0x10;
        assert!(ResponseCurve::<10>::load(&bad).is_err(), "bit flipped at {at}");
    }
    let mut bad = buf;
    bad[SIZE / 2] ^= 1;
    assert_eq!(ResponseCurve::<10>::load(&bad), stored("CRC mismatch (corrupted)"));
    // Behind a right CRC: another magic, version, capacity, knot count.
    let mut bad = buf;
    bad[0] = b'X';
    assert_eq!(
        ResponseCurve::<10>::load(&resealed(bad)),
        stored("not a stored calibration (magic)")
    );
    let mut bad = buf;
    bad[4] = 2;
    assert_eq!(ResponseCurve::<10>::load(&resealed(bad)), stored("layout version"));
    let mut bad = buf;
    bad[8] = 11;
    assert_eq!(ResponseCurve::<10>::load(&resealed(bad)), stored("samples capacity"));
    // The knot count is the last word before the CRC: 17 knots, or none, are refused.
    let at = SIZE - 4 - core::mem::size_of::<u64>();
    let mut bad = buf;
    bad[at] = 17;
    assert_eq!(ResponseCurve::<10>::load(&resealed(bad)), stored("knot count"));
    bad[at] = 0;
    assert_eq!(
        ResponseCurve::<10>::load(&resealed(bad)),
        Err(CalibrationError::Count { series: 0, values: 0 })
    );
    // A non-finite knot value behind a right CRC; the curve it was loaded into reads nothing.
    let mut bad = buf;
    let value_at = 12 + <[Series<10>; KNOTS]>::SIZE;
    bad[value_at..value_at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let mut into = c;
    assert_eq!(into.load_into(&resealed(bad)), Err(CalibrationError::NonFinite { index: 0 }));
    assert_eq!(into.value(&ss[0]), Err(CalibrationError::Empty));
    assert_eq!(into.load_into(&buf), Ok(()));
    assert_eq!(into.value(&ss[3]), c.value(&ss[3]));
}
