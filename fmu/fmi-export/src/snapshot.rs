//! FMU states: the snapshot of an instance, its versioned, checksummed encoding (the same for
//! both FMI versions, except that a blob names the version that wrote it), and freeing a
//! snapshot's handle. An instance's own FMU states and the FMU-state functions are
//! [`crate::fmu_states`]'s.
//!
//! Layout of a serialized state, little-endian:
//!
//! ```text
//! magic "PRNNFMUS" | envelope version u32 | FMI version u8 | token length u32 | token bytes
//! | life-cycle state u32 | start time f64 | stop defined u8 | stop time f64 | time f64
//! | model length u32 | model bytes | CRC-32 of everything before it
//! ```

use crate::codec::{Reader, Writer};
use crate::handles::REGISTRY;
use crate::lifecycle::State;
use crate::model::{CoSimModel, ModelError};

/// A saved FMU state: everything needed to continue bit-identically.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot<M> {
    /// The model.
    pub model: M,
    /// The life-cycle state.
    pub state: State,
    /// Experiment start time in s.
    pub start_time: f64,
    /// Experiment stop time in s, if defined.
    pub stop_time: Option<f64>,
    /// Current communication point in s.
    pub time: f64,
}

impl<M: CoSimModel> Snapshot<M> {
    /// The snapshot of an instance right after instantiation.
    pub fn fresh() -> Self {
        Self {
            model: M::new(),
            state: State::Instantiated,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
        }
    }
}

/// The magic bytes that open a serialized state.
const MAGIC: &[u8; 8] = b"PRNNFMUS";
/// The version of the envelope around the model's bytes.
const ENVELOPE_VERSION: u32 = 2;

fn err<T>(msg: impl Into<String>) -> Result<T, ModelError> {
    Err(ModelError(msg.into()))
}

/// The serialized form of a snapshot written through FMI version `fmi_version` (2 or 3).
pub fn serialize<M: CoSimModel>(s: &Snapshot<M>, fmi_version: u8) -> Vec<u8> {
    let mut out = Vec::with_capacity(512);
    out.extend_from_slice(MAGIC);
    let token = M::guid();
    let mut w = Writer(&mut out);
    w.u32(ENVELOPE_VERSION);
    w.u8(fmi_version);
    w.u32(token.len() as u32);
    out.extend_from_slice(token.as_bytes());
    let mut payload = Vec::with_capacity(384);
    s.model.serialize(&mut payload);
    let mut w = Writer(&mut out);
    w.u32(s.state.code());
    w.f64(s.start_time);
    w.bool(s.stop_time.is_some());
    w.f64(s.stop_time.unwrap_or(0.0));
    w.f64(s.time);
    w.u32(payload.len() as u32);
    out.extend_from_slice(&payload);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// Parses bytes written by [`serialize`] for FMI version `fmi_version`, checking the magic, the
/// envelope version, the checksum, the FMI version, the token and every size. Parameter rules
/// are not checked here: they apply where the standard applies them.
pub fn deserialize<M: CoSimModel>(
    bytes: &[u8],
    fmi_version: u8,
) -> Result<Snapshot<M>, ModelError> {
    if bytes.len() < MAGIC.len() + 4 || &bytes[..MAGIC.len()] != MAGIC {
        return err("not a serialized state of this FMU (bad magic bytes or too short)");
    }
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    let crc = u32::from_le_bytes(crc.try_into().expect("4 bytes"));
    let mut r = Reader::new(&body[MAGIC.len()..]);
    let version = r.u32()?;
    if version != ENVELOPE_VERSION {
        return err(format!(
            "serialized state has format version {version}, this FMU reads version {ENVELOPE_VERSION}"
        ));
    }
    if crc32fast::hash(body) != crc {
        return err("serialized state is corrupt (checksum mismatch)");
    }
    let written_by = r.u8()?;
    if written_by != fmi_version {
        return err(format!(
            "serialized state was written through FMI {written_by}.0; this instance is FMI {fmi_version}.0"
        ));
    }
    let token_len = r.u32()? as usize;
    let rest = r.rest();
    if token_len > rest.len() || rest[..token_len] != *M::guid().as_bytes() {
        return err(
            "serialized state comes from another FMU or another version of it (token differs)",
        );
    }
    let mut r = Reader::new(&rest[token_len..]);
    let state = State::from_code(r.u32()?)
        .filter(|s| {
            matches!(
                s,
                State::Instantiated
                    | State::InitializationMode
                    | State::StepMode
                    | State::Terminated
                    | State::Error
            )
        })
        .ok_or_else(|| {
            ModelError("serialized state is corrupt: unknown life-cycle state".into())
        })?;
    let start_time = r.f64()?;
    let stop_defined = r.bool()?;
    let stop = r.f64()?;
    let time = r.f64()?;
    if !(start_time.is_finite() && stop.is_finite() && time.is_finite()) {
        return err("serialized state is corrupt: non-finite time");
    }
    let len = r.u32()? as usize;
    let payload = r.rest();
    if payload.len() != len {
        return err("serialized state is truncated or has trailing bytes");
    }
    let model = M::deserialize(payload)?;
    Ok(Snapshot {
        model,
        state,
        start_time,
        stop_time: stop_defined.then_some(stop),
        time,
    })
}

/// Frees the FMU state `state` of the instance with handle `owner`; false if it is not one.
pub fn free_state<M: CoSimModel>(state: usize, kind: u64, owner: usize) -> bool {
    match REGISTRY.lease(state, kind, owner) {
        Ok(lease) => {
            let ptr = REGISTRY.remove(lease).cast::<Snapshot<M>>();
            // SAFETY: the handle is dead now, so this is the only reference to the box.
            drop(unsafe { Box::from_raw(ptr) });
            true
        }
        Err(_) => false,
    }
}
