//! The factor's value through the C API: a calibration stored by the core, loaded and read
//! as a C host does, and the stored file the C programs read (core/ffi/tests/data).
use super::*;
use causal_probe_core::calibrate::ResponseCurve;
use causal_probe_core::series::Series;

/// What `calibration.c` reads: the series of an object of factor value `v`, moving
/// `0.001 * v * i / 50` m along x at sample `i` (the same float operations as the C program's).
pub(super) fn series_at(v: f32) -> Series<CP_SAMPLES> {
    let mut s = Series::<CP_SAMPLES>::new();
    for i in 0..CP_SAMPLES {
        s.push([0.3 + 0.001 * v * i as f32 / 50.0, 0.0, 0.025]).unwrap();
    }
    s
}

/// A curve fitted on 40 such objects of values 10 to 49.
pub(super) fn fixture_curve() -> ResponseCurve<CP_SAMPLES> {
    let values: Vec<f32> = (0..40).map(|i| 10.0 + i as f32).collect();
    let fit: Vec<_> = values.iter().map(|v| series_at(*v)).collect();
    ResponseCurve::fit(&fit, &values).unwrap()
}

/// The stored calibration `core/ffi/tests/calibration.c` loads (on x86-64 and on big-endian
/// PowerPC, scripts/c_api.sh) is what this build's core stores; `CAUSAL_PROBE_BLESS=1`
/// rewrites it after a change of the layout.
#[test]
fn the_committed_calibration_file_is_what_the_core_stores() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/calibration.bin");
    let mut stored = std::vec![0u8; CP_CALIBRATION_STORED_SIZE];
    fixture_curve().store(&mut stored).unwrap();
    if std::env::var_os("CAUSAL_PROBE_BLESS").is_some() {
        std::fs::write(path, &stored).unwrap();
    }
    let committed = std::fs::read(path).unwrap_or_default();
    assert!(
        committed == stored,
        "{path} is stale: rewrite it with `CAUSAL_PROBE_BLESS=1 cargo test -p causal-probe-ffi`"
    );
}

#[test]
fn a_calibration_loaded_through_the_c_api_reads_what_the_core_reads() {
    let curve = fixture_curve();
    let mut stored = std::vec![0u8; CP_CALIBRATION_STORED_SIZE];
    assert_eq!(curve.store(&mut stored), Ok(CP_CALIBRATION_STORED_SIZE));
    let probe = series_at(27.5);
    let flat: Vec<f32> = probe.samples().iter().flatten().copied().collect();
    let mut m = mem::<CP_CALIBRATION_SIZE>(0);
    let p: *mut c_void = m.0.as_mut_ptr().cast();
    let c: *const CpCalibration = p.cast_const().cast();
    let mut value = -1.0f32;
    // SAFETY: every pointer is valid for what the call reads or writes, or null where tested.
    unsafe {
        assert_eq!(
            cp_calibration_value(c, flat.as_ptr(), 50, &mut value),
            CpStatus::CpBadMemory,
            "not loaded yet"
        );
        assert_eq!(
            cp_calibration_load(p, CP_CALIBRATION_SIZE, stored.as_ptr(), stored.len()),
            CpStatus::CpOk
        );
        assert_eq!(cp_calibration_value(c, flat.as_ptr(), 50, &mut value), CpStatus::CpOk);
        assert_eq!(value, curve.value(&probe).unwrap(), "the core's reading, bit for bit");
        assert!((value - 27.5).abs() < 0.5, "{value}");
        // Misuse: a series of another length, a non-finite sample, no output; nothing written.
        value = -1.0;
        assert_eq!(cp_calibration_value(c, flat.as_ptr(), 49, &mut value), CpStatus::CpInvalidArgument);
        let mut nan = flat.clone();
        nan[7] = f32::NAN;
        assert_eq!(cp_calibration_value(c, nan.as_ptr(), 50, &mut value), CpStatus::CpInvalidArgument);
        assert_eq!(value, -1.0);
        assert_eq!(
            cp_calibration_value(c, flat.as_ptr(), 50, core::ptr::null_mut()),
            CpStatus::CpNullPointer
        );
        // Bad bytes: truncated, one flipped bit; the memory then holds no live calibration.
        let short = cp_calibration_load(p, CP_CALIBRATION_SIZE, stored.as_ptr(), stored.len() - 1);
        assert_eq!(short, CpStatus::CpBadCalibration);
        assert_eq!(cp_calibration_value(c, flat.as_ptr(), 50, &mut value), CpStatus::CpBadMemory);
        let mut flipped = stored.clone();
        flipped[100] ^= 4;
        assert_eq!(
            cp_calibration_load(p, CP_CALIBRATION_SIZE, flipped.as_ptr(), flipped.len()),
            CpStatus::CpBadCalibration
        );
        assert_eq!(
            cp_calibration_load(p, CP_CALIBRATION_SIZE, core::ptr::null(), 0),
            CpStatus::CpNullPointer
        );
        assert_eq!(
            cp_calibration_load(p, cp_calibration_size() - 1, stored.as_ptr(), stored.len()),
            CpStatus::CpBadMemory
        );
        assert_eq!(
            cp_calibration_load(p.byte_add(4), CP_CALIBRATION_SIZE - 4, stored.as_ptr(), stored.len()),
            CpStatus::CpBadMemory,
            "misaligned"
        );
        assert_eq!(
            cp_calibration_value(core::ptr::null(), flat.as_ptr(), 50, &mut value),
            CpStatus::CpNullPointer
        );
    }
    assert!(cp_calibration_size() <= CP_CALIBRATION_SIZE && cp_calibration_align() <= CP_CALIBRATION_ALIGN);
    #[cfg(target_pointer_width = "64")]
    assert_eq!(cp_calibration_size(), CP_CALIBRATION_SIZE);
}
