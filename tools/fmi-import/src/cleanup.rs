//! What an interrupted command leaves behind: nothing of its own. Every temporary folder the
//! master makes (an unpacked FMU or SSP file, an output folder under construction) is
//! registered here while it lives; on SIGINT or SIGTERM ([`on_interrupt`]) the program says
//! "interrupted", removes every registered folder and exits with status 130. A sweep's
//! `runs.partial.csv` is not a temporary folder: it stays, for `--resume`. [`TempFolder`] is a
//! temporary folder registered for as long as it lives. The bottom floor of the importer and
//! the master, with no dependency on the rest of either.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// The registered folders, by registration number.
static FOLDERS: Mutex<BTreeMap<u64, PathBuf>> = Mutex::new(BTreeMap::new());
static NEXT: AtomicU64 = AtomicU64::new(0);

/// A folder registered for removal on an interrupt; dropping it takes it off the list (the
/// owner removes the folder itself, e.g. a `tempfile::TempDir`).
#[derive(Debug)]
pub struct Registered(u64);

/// Registers `path` for removal if the program is interrupted while the guard lives.
pub fn register(path: &Path) -> Registered {
    let id = NEXT.fetch_add(1, Ordering::Relaxed);
    FOLDERS
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(id, path.to_path_buf());
    Registered(id)
}

impl Drop for Registered {
    fn drop(&mut self) {
        FOLDERS
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&self.0);
    }
}

/// A temporary folder, removed when dropped and, while it lives, on an interrupt.
#[derive(Debug)]
pub struct TempFolder {
    // Declared first, dropped first: off the list before the folder goes.
    _registered: Registered,
    dir: tempfile::TempDir,
}

impl TempFolder {
    /// A new folder named `<prefix>...` in the system's temporary folder.
    pub fn new(prefix: &str) -> std::io::Result<Self> {
        Ok(Self::registered(
            tempfile::Builder::new().prefix(prefix).tempdir()?,
        ))
    }

    /// A new folder named `<prefix>...` inside `parent`.
    pub fn new_in(prefix: &str, parent: &Path) -> std::io::Result<Self> {
        Ok(Self::registered(
            tempfile::Builder::new().prefix(prefix).tempdir_in(parent)?,
        ))
    }

    fn registered(dir: tempfile::TempDir) -> Self {
        Self {
            _registered: register(dir.path()),
            dir,
        }
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Keeps the folder: it is neither removed when dropped nor on an interrupt; its path.
    pub fn keep(self) -> PathBuf {
        let Self { _registered, dir } = self;
        drop(_registered);
        dir.keep()
    }
}

/// Removes every registered folder; the number removed. A folder that a worker thread is
/// still writing into can fail to go at the first try (a file created during the removal), so
/// each is tried a few times.
fn remove_all() -> usize {
    let folders = std::mem::take(&mut *FOLDERS.lock().unwrap_or_else(|e| e.into_inner()));
    folders
        .values()
        .filter(|p| {
            (0..5).any(|_| {
                let gone = std::fs::remove_dir_all(p).is_ok() || !p.exists();
                if !gone {
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
                gone
            })
        })
        .count()
}

/// Installs the handler of SIGINT and SIGTERM (Ctrl-C and the console's close on Windows):
/// it prints `interrupted` with what was removed and what was kept, and exits with status 130.
/// Called once, by the program's `main`.
pub fn on_interrupt() {
    let installed = ctrlc::set_handler(|| {
        let removed = remove_all();
        eprintln!(
            "\ninterrupted: {removed} temporary folder(s) removed, earlier output left as it was; \
             a sweep's finished runs are kept in runs.partial.csv (the same command with \
             --resume finishes it)"
        );
        std::process::exit(130);
    });
    if let Err(e) = installed {
        eprintln!("warning: no interrupt handler ({e}): an interrupt may leave temporary folders");
    }
}
