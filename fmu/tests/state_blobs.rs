//! Serialized FMU states: a round trip restores everything; a truncated, corrupted, foreign or
//! other-version blob is rejected with a message saying why, at every byte.

use prnn_abc::controller::Inputs;
use prnn_abc::cosim::CoSimModel;
use prnn_abc::fmi2::api::{deserialize_snapshot, serialize_snapshot};
use prnn_abc::fmi2::instance::Snapshot;
use prnn_abc::fmi2::machine::State;
use prnn_abc::prnn_fmu::PrnnAbcModel as M;

fn stepped_snapshot() -> Snapshot<M> {
    let mut model = M::new();
    model.inputs = Inputs {
        x1: 0.3,
        ..Inputs::default()
    };
    model.exit_initialization().unwrap();
    for k in 0..20 {
        model.inputs.x1 = 0.3 - 0.001 * k as f64;
        model.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    Snapshot {
        model,
        state: State::StepComplete,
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
    match deserialize_snapshot::<M>(blob) {
        Ok(_) => panic!("accepted a bad blob"),
        Err(e) => e.0,
    }
}

#[test]
fn round_trip_restores_every_field() {
    let s = stepped_snapshot();
    let back = deserialize_snapshot::<M>(&serialize_snapshot(&s)).unwrap();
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
        deserialize_snapshot::<M>(&blob[..len]).expect_err("truncated");
    }
    for i in 0..blob.len() {
        let mut bad = blob.clone();
        bad[i] ^= 0x5a;
        deserialize_snapshot::<M>(&bad).expect_err("flipped");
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
    // The GUID (a digit inside it).
    let mut g = blob.clone();
    g[20] = if g[20] == b'0' { b'1' } else { b'0' };
    reseal(&mut g);
    assert!(error_of(&g).contains("GUID"), "{}", error_of(&g));
    // The model's own layout version, the first payload word after the time fields.
    let guid_len = M::guid().len();
    let payload = 8 + 4 + 4 + guid_len + 4 + 8 + 1 + 8 + 8 + 4;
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
