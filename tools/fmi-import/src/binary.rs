//! The check a shared library of an FMU passes before it is loaded: a file (not a folder, not
//! empty), of this machine's format and processor (ELF, PE or Mach-O; x86-64 or AArch64), and
//! whole: every header, segment and section it declares lies inside the file. A truncated
//! library would otherwise be mapped and crash the process on first touch (a bus error), and a
//! library for another platform would fail with the loader's words about a temporary path.

use super::archive::{Archive, EntryKind, ImportLimits, Le};
use anyhow::{bail, Result};

/// A binary format and processor, as read from a file's header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Kind {
    format: &'static str,
    machine: &'static str,
}

/// The kind of binary this machine loads.
fn native() -> Kind {
    let format = match std::env::consts::OS {
        "windows" => "PE (Windows)",
        "macos" => "Mach-O (macOS)",
        _ => "ELF (Linux)",
    };
    let machine = match std::env::consts::ARCH {
        "x86_64" => "x86-64",
        "aarch64" => "AArch64",
        other => other,
    };
    Kind { format, machine }
}

/// Checks the library `name` (a path inside the FMU) of `archive` before it is unpacked and
/// loaded: see the module's documentation. The error is a phrase naming `name`.
pub fn check(archive: &mut Archive<'_>, name: &str, limits: &ImportLimits) -> Result<()> {
    match archive.kind(name) {
        None => bail!("has no binary {name} for this platform"),
        Some(EntryKind::Folder) => bail!("{name} is a folder, not a shared library"),
        Some(EntryKind::File) => {}
    }
    let bytes = archive.read(name, limits.max_unpacked_bytes)?;
    check_bytes(&bytes, name)
}

/// Checks the library `bytes` (shown as `shown`): not empty, whole, and of this machine's
/// format and processor. The error is a phrase naming `shown`.
pub fn check_bytes(bytes: &[u8], shown: &str) -> Result<()> {
    if bytes.is_empty() {
        bail!("{shown} is an empty file, not a shared library");
    }
    let kind = inspect(bytes).map_err(|why| anyhow::anyhow!("{shown} {why}"))?;
    let native = native();
    if kind != native {
        bail!(
            "{shown} is a {} {} library; this machine loads {} {} ones",
            kind.format,
            kind.machine,
            native.format,
            native.machine
        );
    }
    Ok(())
}

/// The kind of the library `bytes`, or why it is refused (a phrase following its name).
fn inspect(bytes: &[u8]) -> std::result::Result<Kind, String> {
    let truncated = || "is truncated: it declares contents beyond its end".to_string();
    if bytes.starts_with(b"\x7fELF") {
        let r = Le(bytes);
        if bytes.get(4) != Some(&2) || bytes.get(5) != Some(&1) {
            return Err("is a 32-bit or big-endian ELF file, not a 64-bit library".into());
        }
        let machine = match r.u16(18).ok_or_else(truncated)? {
            62 => "x86-64",
            183 => "AArch64",
            _ => "foreign-processor",
        };
        let (phoff, shoff) = (
            r.u64(0x20).ok_or_else(truncated)?,
            r.u64(0x28).ok_or_else(truncated)?,
        );
        let (phsize, phnum) = (
            r.u16(0x36).ok_or_else(truncated)?,
            r.u16(0x38).ok_or_else(truncated)?,
        );
        let (shsize, shnum) = (
            r.u16(0x3a).ok_or_else(truncated)?,
            r.u16(0x3c).ok_or_else(truncated)?,
        );
        let len = bytes.len() as u64;
        let table_end = |off: u64, size: u64, n: u64| {
            size.checked_mul(n)
                .and_then(|s| off.checked_add(s))
                .is_some_and(|e| e <= len)
        };
        if !table_end(phoff, phsize, phnum) || !table_end(shoff, shsize, shnum) {
            return Err(truncated());
        }
        for i in 0..phnum {
            let at = usize::try_from(phoff + i * phsize).map_err(|_| truncated())?;
            // A loadable segment's file range must lie in the file.
            if r.u32(at) == Some(1) {
                let off = r.u64(at + 8).ok_or_else(truncated)?;
                let size = r.u64(at + 32).ok_or_else(truncated)?;
                if off.checked_add(size).is_none_or(|e| e > len) {
                    return Err(truncated());
                }
            }
        }
        return Ok(Kind {
            format: "ELF (Linux)",
            machine,
        });
    }
    if bytes.starts_with(b"MZ") {
        let r = Le(bytes);
        let pe = r.u32(0x3c).ok_or_else(truncated)? as usize;
        if bytes.get(pe..pe + 4) != Some(b"PE\0\0") {
            return Err(truncated());
        }
        let machine = match r.u16(pe + 4).ok_or_else(truncated)? {
            0x8664 => "x86-64",
            0xaa64 => "AArch64",
            _ => "foreign-processor",
        };
        let sections = r.u16(pe + 6).ok_or_else(truncated)? as usize;
        let optional = r.u16(pe + 20).ok_or_else(truncated)? as usize;
        let table = pe + 24 + optional;
        for i in 0..sections {
            let at = table + 40 * i;
            let size = r.u32(at + 16).ok_or_else(truncated)?;
            let off = r.u32(at + 20).ok_or_else(truncated)?;
            if off + size > bytes.len() as u64 {
                return Err(truncated());
            }
        }
        return Ok(Kind {
            format: "PE (Windows)",
            machine,
        });
    }
    if bytes.starts_with(&[0xcf, 0xfa, 0xed, 0xfe]) || bytes.starts_with(&[0xca, 0xfe, 0xba, 0xbe])
    {
        if bytes[0] == 0xca {
            return Ok(Kind {
                format: "Mach-O (macOS)",
                machine: "universal",
            });
        }
        let r = Le(bytes);
        let machine = match r.u32(4).ok_or_else(truncated)? {
            0x0100_0007 => "x86-64",
            0x0100_000c => "AArch64",
            _ => "foreign-processor",
        };
        let commands = r.u32(20).ok_or_else(truncated)?;
        if 32 + commands > bytes.len() as u64 {
            return Err(truncated());
        }
        return Ok(Kind {
            format: "Mach-O (macOS)",
            machine,
        });
    }
    Err("is not a shared library (no ELF, PE or Mach-O header)".into())
}
