//! Serialized FMU states: a round trip restores everything; a truncated, corrupted, foreign,
//! other-version or other-FMI-version blob is rejected with a message saying why, at every byte;
//! and a state saved with parameters that only initialization judges comes back.

use fmi_export::snapshot::{self, Snapshot};
use fmi_export::{CoSimModel, State};
use prnn_abc::controller::Inputs;
use prnn_abc_fmu::PrnnAbcModel as M;

fn serialize_snapshot(s: &Snapshot<M>) -> Vec<u8> {
    snapshot::serialize(s, 2)
}

fn deserialize_snapshot(blob: &[u8]) -> Result<Snapshot<M>, fmi_export::ModelError> {
    snapshot::deserialize::<M>(blob, 2)
}

fn stepped_snapshot() -> Snapshot<M> {
    let mut model = M::new();
    model.set_inputs(&Inputs {
        x1: 0.3,
        ..Inputs::default()
    });
    model.exit_initialization(&|_| false).unwrap();
    for k in 0..20 {
        model.set_inputs(&Inputs {
            x1: 0.3 - 0.001 * k as f64,
            ..model.inputs()
        });
        model.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    Snapshot {
        model,
        state: State::StepMode,
        start_time: 0.0,
        stop_time: Some(10.0),
        time: 0.02,
    }
}

/// Replaces the trailing CRC-32 so that only the deeper checks can reject the blob.
fn reseal(blob: &mut [u8]) {
    let n = blob.len() - 4;
    let crc = crc32fast::hash(&blob[..n]);
    blob[n..].copy_from_slice(&crc.to_le_bytes());
}

fn error_of(blob: &[u8]) -> String {
    match deserialize_snapshot(blob) {
        Ok(_) => panic!("accepted a bad blob"),
        Err(e) => e.0,
    }
}

#[test]
fn round_trip_restores_every_field() {
    let s = stepped_snapshot();
    let back = deserialize_snapshot(&serialize_snapshot(&s)).unwrap();
    assert_eq!(back.model, s.model);
    assert_eq!(back.state, s.state);
    assert_eq!(
        (back.start_time, back.stop_time, back.time),
        (0.0, Some(10.0), 0.02)
    );
}

#[test]
fn every_truncation_and_every_flipped_byte_is_rejected() {
    let blob = serialize_snapshot(&stepped_snapshot());
    for len in 0..blob.len() {
        deserialize_snapshot(&blob[..len]).expect_err("truncated");
    }
    for i in 0..blob.len() {
        let mut bad = blob.clone();
        bad[i] ^= 0x5a;
        deserialize_snapshot(&bad).expect_err("flipped");
    }
}

#[test]
fn deeper_checks_hold_even_with_a_valid_checksum() {
    let blob = serialize_snapshot(&stepped_snapshot());
    // The envelope version (bytes 8..12).
    let mut v = blob.clone();
    v[8] = 9;
    reseal(&mut v);
    assert!(
        error_of(&v).contains("format version 9"),
        "{}",
        error_of(&v)
    );
    // The FMI version that wrote it (byte 12): a blob of the FMI 2.0 FMU given to FMI 3.0.
    let mut f = blob.clone();
    f[12] = 3;
    reseal(&mut f);
    assert!(
        error_of(&f).contains("written through FMI 3.0"),
        "{}",
        error_of(&f)
    );
    assert!(snapshot::deserialize::<M>(&blob, 3)
        .unwrap_err()
        .0
        .contains("this instance is FMI 3.0"));
    // The token (a character inside it).
    let mut g = blob.clone();
    g[21] = if g[21] == b'0' { b'1' } else { b'0' };
    reseal(&mut g);
    assert!(error_of(&g).contains("token differs"), "{}", error_of(&g));
    // The model's own layout version, the first payload word after the time fields.
    let guid_len = M::guid().len();
    let payload = 8 + 4 + 1 + 4 + guid_len + 4 + 8 + 1 + 8 + 8 + 4;
    let mut l = blob.clone();
    l[payload] = 7;
    reseal(&mut l);
    assert!(
        error_of(&l).contains("layout version 7"),
        "{}",
        error_of(&l)
    );
    // A non-finite value inside the payload (phi is somewhere in it: NaN everywhere fails).
    let mut nan = blob.clone();
    let end = nan.len() - 4;
    for chunk in nan[payload + 4..end].chunks_mut(8).take(3) {
        if chunk.len() == 8 {
            chunk.copy_from_slice(&f64::NAN.to_le_bytes());
        }
    }
    reseal(&mut nan);
    error_of(&nan);
}

#[test]
fn a_state_with_parameters_only_initialization_judges_comes_back() {
    // u_max = -20 is legal before initialization (fmi2ExitInitializationMode rejects it).
    let mut model = M::new();
    model.params.u_max = -20.0;
    let s = Snapshot {
        model,
        state: State::Instantiated,
        start_time: 0.0,
        stop_time: None,
        time: 0.0,
    };
    let back = deserialize_snapshot(&serialize_snapshot(&s)).expect("its own state comes back");
    assert_eq!(back.model.params.u_max, -20.0);
    assert_eq!(back, s);
}
