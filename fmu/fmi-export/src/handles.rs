//! Opaque, generation-tagged handles for instances and FMU states.
//!
//! An importer gets a handle, never an address: a pointer-sized integer made of a slot index and
//! the slot's generation. Every call looks the handle up in one process-wide registry and is
//! rejected unless the slot is live, of the expected kind and of the same generation. Freeing a
//! slot bumps its generation, so a freed handle can never reach the instance or state that later
//! reuses the slot, and a garbage value is rejected without being dereferenced.
//!
//! Lookups take no lock: a slot is leased with one compare-and-swap of its `busy` flag (which also
//! turns the concurrent use of one instance from two threads into an error instead of a data
//! race), so a lookup costs a few nanoseconds. Only inserting and freeing touch the free list.

use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU32, AtomicU64, Ordering};
use std::sync::{Mutex, PoisonError};

/// Slots per chunk.
const CHUNK: usize = 1024;
/// Chunks at most: the registry holds up to `CHUNK * CHUNKS` live objects (about a million).
const CHUNKS: usize = 1024;

/// One registry slot. `generation` is odd while the slot holds an object, even while free. Each
/// slot has a cache line of its own, so that instances stepped on different threads do not
/// contend for one through their leases (false sharing).
#[derive(Default)]
#[repr(align(64))]
struct Slot {
    generation: AtomicU32,
    busy: AtomicBool,
    kind: AtomicU64,
    owner: AtomicU64,
    ptr: AtomicPtr<()>,
}

type Chunk = [Slot; CHUNK];

/// A process-wide table of live objects behind handles.
pub struct Registry {
    chunks: [AtomicPtr<Chunk>; CHUNKS],
    /// Slots handed out so far (free or not).
    used: AtomicU32,
    /// Indices of freed slots, reused before new ones.
    free: Mutex<Vec<u32>>,
}

/// The one registry of this library.
pub static REGISTRY: Registry = Registry::new();

/// A live object leased from the registry; the lease ends (and the slot may be used or freed
/// again) when it is dropped.
pub struct Lease<'a> {
    slot: &'a Slot,
    index: usize,
    ptr: *mut (),
}

impl Lease<'_> {
    /// The object's address.
    #[inline]
    pub fn ptr(&self) -> *mut () {
        self.ptr
    }
}

impl Drop for Lease<'_> {
    #[inline]
    fn drop(&mut self) {
        self.slot.busy.store(false, Ordering::Release);
    }
}

/// Why a lookup failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LookupError {
    /// No live object of this kind has this handle (freed, foreign or garbage).
    Unknown,
    /// The object is being used by another call right now (another thread, or re-entry).
    Busy,
}

#[inline]
fn split(handle: usize) -> Option<(usize, u32)> {
    let handle = handle as u64;
    let index = (handle & 0xffff_ffff).checked_sub(1)? as usize;
    let generation = (handle >> 32) as u32;
    (index < CHUNK * CHUNKS && generation % 2 == 1).then_some((index, generation))
}

fn join(index: usize, generation: u32) -> usize {
    // Handles need 64 bits; 32-bit targets are not supported by this layer.
    const _: () = assert!(usize::BITS == 64);
    (((generation as u64) << 32) | (index as u64 + 1)) as usize
}

impl Registry {
    /// An empty registry.
    pub const fn new() -> Self {
        Self {
            chunks: [const { AtomicPtr::new(std::ptr::null_mut()) }; CHUNKS],
            used: AtomicU32::new(0),
            free: Mutex::new(Vec::new()),
        }
    }

    #[inline]
    fn slot(&self, index: usize) -> Option<&Slot> {
        let chunk = self.chunks[index / CHUNK].load(Ordering::Acquire);
        // SAFETY: a published chunk is never freed or moved.
        unsafe { chunk.as_ref() }.map(|c| &c[index % CHUNK])
    }

    fn chunk_for(&self, index: usize) -> &Chunk {
        let cell = &self.chunks[index / CHUNK];
        let mut chunk = cell.load(Ordering::Acquire);
        if chunk.is_null() {
            let fresh: Box<Chunk> = Box::new(std::array::from_fn(|_| Slot::default()));
            let fresh = Box::into_raw(fresh);
            match cell.compare_exchange(
                std::ptr::null_mut(),
                fresh,
                Ordering::AcqRel,
                Ordering::Acquire,
            ) {
                Ok(_) => chunk = fresh,
                Err(existing) => {
                    // SAFETY: `fresh` was never published.
                    drop(unsafe { Box::from_raw(fresh) });
                    chunk = existing;
                }
            }
        }
        // SAFETY: published chunks live for the rest of the process.
        unsafe { &*chunk }
    }

    /// Registers `ptr` as an object of `kind` owned by `owner` (0 for none) and returns its
    /// handle, or `None` when the registry is full.
    pub fn insert(&self, kind: u64, owner: usize, ptr: *mut ()) -> Option<usize> {
        let index = {
            let mut free = self.free.lock().unwrap_or_else(PoisonError::into_inner);
            match free.pop() {
                Some(i) => i as usize,
                None => {
                    let i = self.used.load(Ordering::Relaxed) as usize;
                    if i >= CHUNK * CHUNKS {
                        return None;
                    }
                    self.used.store(i as u32 + 1, Ordering::Relaxed);
                    i
                }
            }
        };
        let slot = &self.chunk_for(index)[index % CHUNK];
        while slot
            .busy
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .is_err()
        {
            // A stale lookup holds the free slot for a moment; it will see the even generation.
            std::hint::spin_loop();
        }
        slot.kind.store(kind, Ordering::Relaxed);
        slot.owner.store(owner as u64, Ordering::Relaxed);
        slot.ptr.store(ptr, Ordering::Relaxed);
        let generation = slot.generation.load(Ordering::Relaxed).wrapping_add(1) | 1;
        slot.generation.store(generation, Ordering::Release);
        slot.busy.store(false, Ordering::Release);
        Some(join(index, generation))
    }

    /// Leases the live object of `kind` behind `handle`, owned by `owner` (0 for none).
    #[inline]
    pub fn lease(&self, handle: usize, kind: u64, owner: usize) -> Result<Lease<'_>, LookupError> {
        let (index, generation) = split(handle).ok_or(LookupError::Unknown)?;
        let slot = self.slot(index).ok_or(LookupError::Unknown)?;
        if slot
            .busy
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .is_err()
        {
            // In use by another call, or a stale handle whose slot is being reused right now.
            return Err(if slot.generation.load(Ordering::Acquire) == generation {
                LookupError::Busy
            } else {
                LookupError::Unknown
            });
        }
        let lease = Lease {
            slot,
            index,
            ptr: slot.ptr.load(Ordering::Relaxed),
        };
        // Under the lease the slot cannot be freed or reused, so these checks are final.
        if slot.generation.load(Ordering::Acquire) != generation
            || slot.kind.load(Ordering::Relaxed) != kind
            || slot.owner.load(Ordering::Relaxed) != owner as u64
        {
            return Err(LookupError::Unknown);
        }
        Ok(lease)
    }

    /// Unregisters the object behind a lease and returns its address; the handle is dead from
    /// now on, and the slot is reused under a new generation.
    pub fn remove(&self, lease: Lease<'_>) -> *mut () {
        let slot = lease.slot;
        let ptr = slot.ptr.swap(std::ptr::null_mut(), Ordering::Relaxed);
        let generation = slot.generation.load(Ordering::Relaxed);
        slot.generation
            .store(generation.wrapping_add(1) & !1, Ordering::Release);
        let index = lease.index;
        drop(lease);
        self.free
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .push(index as u32);
        ptr
    }
}

impl Default for Registry {
    fn default() -> Self {
        Self::new()
    }
}

/// The kind tag of objects of one entity (`entity` 0 instance, 1 FMU state) of one model
/// (`model_identifier`) in one FMI version (`version`, e.g. 2 or 3): an FNV-1a hash of the
/// identifier's bytes mixed with the version and the entity, so that it is the same wherever it
/// is computed (string literals have no stable address) and distinct between the models,
/// versions and entities of a library.
pub const fn kind(model_identifier: &str, version: u8, entity: u8) -> u64 {
    let bytes = model_identifier.as_bytes();
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut i = 0;
    while i < bytes.len() {
        hash ^= bytes[i] as u64;
        hash = hash.wrapping_mul(0x0100_0000_01b3);
        i += 1;
    }
    (hash << 8) ^ ((version as u64) << 1) ^ entity as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_freed_handle_never_reaches_the_object_that_reuses_its_slot() {
        let r = Registry::new();
        let (mut first, mut second) = (1u8, 2u8);
        let (p1, p2) = (
            std::ptr::addr_of_mut!(first).cast::<()>(),
            std::ptr::addr_of_mut!(second).cast::<()>(),
        );
        let a = r.insert(7, 0, p1).unwrap();
        let lease = r.lease(a, 7, 0).unwrap();
        assert_eq!(r.remove(lease), p1);
        let b = r.insert(7, 0, p2).unwrap();
        assert_ne!(a, b, "the slot is reused under a new generation");
        assert_eq!(a & 0xffff_ffff, b & 0xffff_ffff, "in the same slot");
        assert_eq!(r.lease(a, 7, 0).err(), Some(LookupError::Unknown));
        assert_eq!(r.lease(b, 7, 0).unwrap().ptr(), p2);
    }

    #[test]
    fn kind_owner_and_garbage_are_checked() {
        let r = Registry::new();
        let a = r.insert(7, 5, std::ptr::dangling_mut::<()>()).unwrap();
        assert_eq!(r.lease(a, 8, 5).err(), Some(LookupError::Unknown));
        assert_eq!(r.lease(a, 7, 6).err(), Some(LookupError::Unknown));
        for garbage in [0usize, 1, a + 1, a ^ (1 << 40), usize::MAX, 0xdead_beef] {
            assert!(r.lease(garbage, 7, 5).is_err(), "{garbage:#x}");
        }
        let held = r.lease(a, 7, 5).unwrap();
        assert_eq!(r.lease(a, 7, 5).err(), Some(LookupError::Busy));
        drop(held);
        assert!(r.lease(a, 7, 5).is_ok());
    }

    #[test]
    fn kinds_differ_by_model_version_and_entity_and_not_by_where_they_are_computed() {
        let id = String::from("PrnnAbc");
        assert_eq!(kind("PrnnAbc", 2, 0), kind(&id, 2, 0));
        let all = [
            kind("PrnnAbc", 2, 0),
            kind("PrnnAbc", 2, 1),
            kind("PrnnAbc", 3, 0),
            kind("PrnnAbc", 3, 1),
            kind("CartPole", 2, 0),
            kind("CartPole", 3, 1),
        ];
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }
}
