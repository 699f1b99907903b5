//! An instance's FMU states: storing a snapshot under a handle of the instance, finding and
//! freeing it, and the bodies of the FMU-state functions of both FMI versions.

use crate::handles::REGISTRY;
use crate::instance::{Instance, Version};
use crate::model::{CoSimModel, ModelError};
use crate::snapshot::{free_state, Snapshot};

fn err<T>(msg: impl Into<String>) -> Result<T, ModelError> {
    Err(ModelError(msg.into()))
}

/// Creates or overwrites an FMU state of `inst`: a new handle if `existing` is 0, else the
/// snapshot behind the handle `existing` (which must be one of this instance's) is replaced.
/// Returns the handle.
pub fn store<M: CoSimModel, V: Version>(
    inst: &mut Instance<M, V>,
    existing: usize,
    snapshot: Snapshot<M>,
) -> Result<usize, ModelError> {
    if existing == 0 {
        let ptr = Box::into_raw(Box::new(snapshot));
        match REGISTRY.insert(Instance::<M, V>::state_kind(), inst.handle, ptr.cast()) {
            Some(handle) => {
                inst.saved_states.push(handle);
                Ok(handle)
            }
            None => {
                // SAFETY: never registered, so still exclusively ours.
                drop(unsafe { Box::from_raw(ptr) });
                err("too many FMU states: free some first")
            }
        }
    } else {
        with_state(inst, existing, |s| *s = snapshot)?;
        Ok(existing)
    }
}

/// Runs `f` on the snapshot behind the state handle `state`, which must be one of `inst`'s.
pub fn with_state<M: CoSimModel, V: Version, R>(
    inst: &Instance<M, V>,
    state: usize,
    f: impl FnOnce(&mut Snapshot<M>) -> R,
) -> Result<R, ModelError> {
    if state == 0 {
        return err("FMUstate is NULL");
    }
    let lease = REGISTRY
        .lease(state, Instance::<M, V>::state_kind(), inst.handle)
        .map_err(|_| {
            ModelError("FMUstate was not created by this instance or was already freed".into())
        })?;
    // SAFETY: a live snapshot of this kind owned by `inst`, leased exclusively.
    let snapshot = unsafe { &mut *lease.ptr().cast::<Snapshot<M>>() };
    Ok(f(snapshot))
}

/// Frees one of `inst`'s FMU states and forgets it.
pub fn release<M: CoSimModel, V: Version>(
    inst: &mut Instance<M, V>,
    state: usize,
) -> Result<(), ModelError> {
    if !free_state::<M>(state, Instance::<M, V>::state_kind(), inst.handle) {
        return err("FMUstate was not created by this instance or was already freed");
    }
    inst.saved_states.retain(|&s| s != state);
    Ok(())
}

/// The bodies of the FMU-state functions, the same in both FMI versions (whose handles are both
/// `void*`): each version's function converts nothing but the status.
pub mod calls {
    use super::{release, store, with_state};
    use crate::instance::{c_slice, c_slice_mut, Instance, Status, Version};
    use crate::model::{CoSimModel, ModelError};
    use crate::snapshot::{serialize, Snapshot};
    use std::ffi::c_void;

    type R = Result<Status, ModelError>;

    fn err<T>(msg: impl Into<String>) -> Result<T, ModelError> {
        Err(ModelError(msg.into()))
    }

    /// Stores `snapshot` in the importer's `*state`: a new state if it is NULL, else the state
    /// there is overwritten.
    ///
    /// # Safety
    /// A non-null `state` points to the importer's state variable.
    unsafe fn store_into<M: CoSimModel, V: Version>(
        inst: &mut Instance<M, V>,
        state: *mut *mut c_void,
        snapshot: Snapshot<M>,
    ) -> R {
        if state.is_null() {
            return err("the FMU state pointer is NULL");
        }
        // SAFETY: non-null pointer to the importer's state variable.
        let existing = unsafe { *state } as usize;
        let handle = store(inst, existing, snapshot)?;
        // SAFETY: as above.
        unsafe { *state = handle as *mut c_void };
        Ok(Status::Ok)
    }

    /// Get FMU state: saves the instance into `*state`.
    ///
    /// # Safety
    /// A non-null `state` points to the importer's state variable.
    pub unsafe fn get<M: CoSimModel, V: Version>(
        inst: &mut Instance<M, V>,
        state: *mut *mut c_void,
    ) -> R {
        let snapshot = inst.current.clone();
        unsafe { store_into(inst, state, snapshot) }
    }

    /// Set FMU state: restores the instance from one of its states.
    pub fn set<M: CoSimModel, V: Version>(inst: &mut Instance<M, V>, state: *mut c_void) -> R {
        inst.current = with_state(inst, state as usize, |s| s.clone())?;
        Ok(Status::Ok)
    }

    /// Free FMU state: frees `*state` (a NULL one is fine) and sets it to NULL.
    ///
    /// # Safety
    /// A non-null `state` points to the importer's state variable.
    pub unsafe fn free<M: CoSimModel, V: Version>(
        inst: &mut Instance<M, V>,
        state: *mut *mut c_void,
    ) -> R {
        if state.is_null() {
            return err("the FMU state pointer is NULL");
        }
        // SAFETY: non-null pointer to the importer's state variable.
        let existing = unsafe { *state } as usize;
        if existing != 0 {
            release(inst, existing)?;
            // SAFETY: as above.
            unsafe { *state = std::ptr::null_mut() };
        }
        Ok(Status::Ok)
    }

    /// Serialized FMU state size: the size of the blob of `state` into `*size`.
    ///
    /// # Safety
    /// A non-null `size` points to a writable `usize`.
    pub unsafe fn size<M: CoSimModel, V: Version>(
        inst: &Instance<M, V>,
        state: *mut c_void,
        size: *mut usize,
    ) -> R {
        let len = with_state(inst, state as usize, |s| serialize(s, V::CODE).len())?;
        if size.is_null() {
            return err("size is NULL");
        }
        // SAFETY: non-null.
        unsafe { *size = len };
        Ok(Status::Ok)
    }

    /// Serialize FMU state: the blob of `state` into `buffer` of `size` bytes.
    ///
    /// # Safety
    /// A non-null `buffer` points to `size` writable bytes.
    pub unsafe fn serialize_into<M: CoSimModel, V: Version>(
        inst: &Instance<M, V>,
        state: *mut c_void,
        buffer: *mut u8,
        size: usize,
    ) -> R {
        let bytes = with_state(inst, state as usize, |s| serialize(s, V::CODE))?;
        if size < bytes.len() {
            return err(format!(
                "buffer of {size} bytes is too small: the state needs {}",
                bytes.len()
            ));
        }
        let out = unsafe { c_slice_mut(buffer, bytes.len(), "serializedState") }?;
        out.copy_from_slice(&bytes);
        Ok(Status::Ok)
    }

    /// Deserialize FMU state: checks the blob (magic, versions, checksum, token, sizes) and
    /// stores it in `*state`.
    ///
    /// # Safety
    /// A non-null `buffer` points to `size` bytes; a non-null `state` to the importer's state
    /// variable.
    pub unsafe fn deserialize_into<M: CoSimModel, V: Version>(
        inst: &mut Instance<M, V>,
        buffer: *const u8,
        size: usize,
        state: *mut *mut c_void,
    ) -> R {
        let bytes = unsafe { c_slice(buffer, size, "serializedState") }?;
        let snapshot = crate::snapshot::deserialize::<M>(bytes, V::CODE)?;
        unsafe { store_into(inst, state, snapshot) }
    }
}
