//! Zip archives, the container of FMU and SSP files: reading and unpacking one that nobody here
//! wrote, within stated limits ([`ImportLimits`]), and writing one. The bottom floor of the
//! importer, with no dependency above it.
//!
//! An archive from a supplier is read as hostile: before anything is written, every entry's name
//! is checked (no `..`, no absolute path, no symbolic link, no name twice in the central
//! directory) and the sizes the central directory states are held against the limits; while an
//! entry is inflated, no more than its stated size is accepted, so an entry whose stated size
//! lies is refused rather than written. Nothing is written outside the folder unpacked into.

use anyhow::{bail, Result};
use std::collections::BTreeSet;
use std::io::{Read, Write};
use std::path::Path;

/// The limits an archive (FMU or SSP) and the XML inside it are held to. The defaults are
/// generous for any real FMU (ours unpack to about 2 MB) and small against a machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImportLimits {
    /// The sum of the entries' unpacked sizes, in bytes (default 1 GiB).
    pub max_unpacked_bytes: u64,
    /// The largest ratio of an entry's unpacked to its compressed size, for entries above
    /// 1 MiB unpacked (default 1000; deflate cannot exceed about 1032).
    pub max_ratio: u64,
    /// The number of entries (default 10,000).
    pub max_entries: usize,
    /// The size of a model description or system structure, in bytes (default 64 MiB).
    pub max_description_bytes: u64,
    /// How deep XML elements may nest (default 256; FMI model descriptions nest about 6 deep).
    pub max_depth: usize,
    /// The number of variables of a model description (default 100,000).
    pub max_variables: usize,
}

impl ImportLimits {
    /// The defaults stated on each field.
    pub const DEFAULT: Self = Self {
        max_unpacked_bytes: 1 << 30,
        max_ratio: 1000,
        max_entries: 10_000,
        max_description_bytes: 64 << 20,
        max_depth: 256,
        max_variables: 100_000,
    };
}

/// The limits [`ImportLimits::configured`] gives, once a program has set them.
static CONFIGURED: std::sync::OnceLock<ImportLimits> = std::sync::OnceLock::new();

impl ImportLimits {
    /// The field names, as [`ImportLimits::set`] takes them.
    pub const FIELDS: [&'static str; 6] = [
        "max_unpacked_bytes",
        "max_ratio",
        "max_entries",
        "max_description_bytes",
        "max_depth",
        "max_variables",
    ];

    /// Sets the field `setting` names (`FIELD=VALUE`, e.g. `max_unpacked_bytes=4e9`; a whole
    /// number at least 1, written as an integer or in exponent form) to its value; the error
    /// names the setting and, for an unknown field, lists the fields.
    pub fn set(&mut self, setting: &str) -> Result<()> {
        let Some((field, value)) = setting.split_once('=') else {
            bail!(
                "import limit {setting}: write FIELD=VALUE, a FIELD of {}",
                Self::FIELDS.join(", ")
            );
        };
        let (field, text) = (field.trim(), value.trim());
        let number = text
            .parse::<u64>()
            .ok()
            .or_else(|| {
                let v = text.parse::<f64>().ok()?;
                (v.fract() == 0.0 && v >= 1.0 && v < u64::MAX as f64).then_some(v as u64)
            })
            .filter(|&v| v >= 1)
            .ok_or_else(|| {
                anyhow::anyhow!("import limit {setting}: {text} is not a whole number at least 1")
            })?;
        let size = |v: u64| usize::try_from(v).unwrap_or(usize::MAX);
        match field {
            "max_unpacked_bytes" => self.max_unpacked_bytes = number,
            "max_ratio" => self.max_ratio = number,
            "max_entries" => self.max_entries = size(number),
            "max_description_bytes" => self.max_description_bytes = number,
            "max_depth" => self.max_depth = size(number),
            "max_variables" => self.max_variables = size(number),
            _ => bail!(
                "import limit {setting}: no field {field}; the fields are {}",
                Self::FIELDS.join(", ")
            ),
        }
        Ok(())
    }

    /// The limits of this program: the ones set once by [`ImportLimits::configure`] (the command
    /// line's `--import-limit`), else [`ImportLimits::DEFAULT`]. [`crate::Fmu::load`] and
    /// [`Default`] use them.
    pub fn configured() -> Self {
        CONFIGURED.get().copied().unwrap_or(Self::DEFAULT)
    }

    /// Makes `limits` the program's ([`ImportLimits::configured`]); refused once they are set.
    pub fn configure(limits: Self) -> Result<()> {
        CONFIGURED
            .set(limits)
            .map_err(|_| anyhow::anyhow!("the import limits are set already"))
    }
}

impl Default for ImportLimits {
    /// [`ImportLimits::configured`].
    fn default() -> Self {
        Self::configured()
    }
}

/// Entries at most this large (unpacked, in bytes) are not held to [`ImportLimits::max_ratio`]:
/// a small file of repeated bytes compresses well and is harmless.
const RATIO_FLOOR: u64 = 1 << 20;

/// The bytes of the archive file `path`, refused unread if it is larger than
/// [`ImportLimits::max_unpacked_bytes`].
pub fn read_file(path: &Path, limits: &ImportLimits) -> Result<Vec<u8>> {
    let shown = path.display();
    let size = std::fs::metadata(path)
        .map_err(|e| anyhow::anyhow!("opening {shown}: {e}"))?
        .len();
    if size > limits.max_unpacked_bytes {
        bail!(
            "{shown}: {size} bytes, more than the limit of {} bytes for an archive",
            limits.max_unpacked_bytes
        );
    }
    std::fs::read(path).map_err(|e| anyhow::anyhow!("opening {shown}: {e}"))
}

/// What an entry of an [`Archive`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntryKind {
    /// A file.
    File,
    /// A folder: a folder entry, or the parent of other entries.
    Folder,
}

/// A zip archive in memory whose entries have passed the checks of [`Archive::open`]: entries
/// are read from it one by one ([`Archive::read`]) or all written out ([`Archive::unpack`]),
/// each held to its stated size.
pub struct Archive<'a> {
    shown: String,
    zip: zip::ZipArchive<std::io::Cursor<&'a [u8]>>,
    names: BTreeSet<String>,
}

impl<'a> Archive<'a> {
    /// Checks the archive `bytes` (shown as `shown` in every message, e.g. its path) before
    /// anything of it is inflated, refusing, with a one-line message naming the archive and
    /// what is wrong with it, an archive that breaks `limits` or has an entry that could write
    /// outside the folder it is unpacked into.
    pub fn open(bytes: &'a [u8], shown: &str, limits: &ImportLimits) -> Result<Self> {
        Self::checked(bytes, shown, limits).map_err(one_line)
    }

    fn checked(bytes: &'a [u8], shown: &str, limits: &ImportLimits) -> Result<Self> {
        if let Some(name) = duplicate_name(bytes) {
            bail!("{shown}: the entry {name} is in the archive twice");
        }
        let mut zip =
            zip::ZipArchive::new(std::io::Cursor::new(bytes)).map_err(|e| unzip_error(shown, e))?;
        if zip.len() > limits.max_entries {
            bail!(
                "{shown}: {} entries, more than the limit of {}",
                zip.len(),
                limits.max_entries
            );
        }
        let mut total: u64 = 0;
        let mut seen = BTreeSet::new();
        for i in 0..zip.len() {
            let entry = zip.by_index_raw(i).map_err(|e| unzip_error(shown, e))?;
            let name = entry.name().to_string();
            check_name(&name).map_err(|why| anyhow::anyhow!("{shown}: the entry {name} {why}"))?;
            if entry.is_symlink() {
                bail!("{shown}: the entry {name} is a symbolic link (refused: it could point outside the archive)");
            }
            // A folder entry `a/` and a file `a` are one name twice.
            if !seen.insert(name.trim_end_matches('/').to_string()) {
                bail!("{shown}: the entry {name} is in the archive twice");
            }
            let size = entry.size();
            total = total.saturating_add(size);
            if total > limits.max_unpacked_bytes {
                bail!(
                    "{shown}: unpacks to more than the limit of {} bytes (at the entry {name}, {size} bytes): refused as a zip bomb",
                    limits.max_unpacked_bytes
                );
            }
            let packed = entry.compressed_size().max(1);
            if size > RATIO_FLOOR && size / packed > limits.max_ratio {
                bail!(
                    "{shown}: the entry {name} inflates {} times ({packed} bytes to {size}), more than the limit of {}: refused as a zip bomb",
                    size / packed,
                    limits.max_ratio
                );
            }
        }
        let names = zip.file_names().map(str::to_string).collect();
        Ok(Self {
            shown: shown.to_string(),
            zip,
            names,
        })
    }

    /// How the archive is shown in messages.
    pub fn shown(&self) -> &str {
        &self.shown
    }

    /// What the entry `name` (a path inside the archive, `/` between folders) is, if the
    /// archive has it.
    pub fn kind(&self, name: &str) -> Option<EntryKind> {
        let folder = format!("{}/", name.trim_end_matches('/'));
        if self.names.contains(name) && !name.ends_with('/') {
            Some(EntryKind::File)
        } else if self
            .names
            .range(folder.clone()..)
            .next()
            .is_some_and(|n| n.starts_with(&folder))
        {
            Some(EntryKind::Folder)
        } else {
            None
        }
    }

    /// The contents of the file entry `name`, refused if it is larger than `limit` bytes (as
    /// stated, and as inflated) or inflates to other than its stated size. The error is a
    /// phrase that follows the archive's name.
    pub fn read(&mut self, name: &str, limit: u64) -> Result<Vec<u8>> {
        match self.kind(name) {
            None => bail!("has no {name}"),
            Some(EntryKind::Folder) => bail!("{name} is a folder, not a file"),
            Some(EntryKind::File) => {}
        }
        let mut entry = self
            .zip
            .by_name(name)
            .map_err(|e| anyhow::anyhow!("reading {name}: {}", zip_words(e)))?;
        let stated = entry.size();
        if stated > limit {
            bail!("{name} is {stated} bytes, more than the limit of {limit} bytes");
        }
        let mut bytes = Vec::with_capacity(stated as usize);
        let copied = copy_limited(&mut entry, &mut bytes, stated + 1)
            .map_err(|e| anyhow::anyhow!("reading {name}: {e}"))?;
        held_to_stated(name, stated, copied)?;
        Ok(bytes)
    }

    /// Writes every entry into the folder `into`, each held to its stated size.
    pub fn unpack(&mut self, into: &Path) -> Result<()> {
        self.unpack_checked(into).map_err(one_line)
    }

    fn unpack_checked(&mut self, into: &Path) -> Result<()> {
        let shown = self.shown.clone();
        for i in 0..self.zip.len() {
            let mut entry = self.zip.by_index(i).map_err(|e| unzip_error(&shown, e))?;
            let name = entry.name().to_string();
            let target = into.join(&name);
            let io =
                |e: std::io::Error| anyhow::anyhow!("{shown}: unpacking the entry {name}: {e}");
            if entry.is_dir() {
                std::fs::create_dir_all(&target).map_err(io)?;
                continue;
            }
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent).map_err(io)?;
            }
            let stated = entry.size();
            let mut out = std::fs::File::create(&target).map_err(io)?;
            // One byte more than stated: an entry that inflates past its stated size is caught.
            let copied = copy_limited(&mut entry, &mut out, stated + 1).map_err(io)?;
            held_to_stated(&name, stated, copied)
                .map_err(|why| anyhow::anyhow!("{shown}: {why}"))?;
        }
        Ok(())
    }
}

/// Refuses an entry `name` that inflated to `copied` bytes (at most one more than read) where
/// it states `stated`.
fn held_to_stated(name: &str, stated: u64, copied: u64) -> Result<()> {
    if copied > stated {
        bail!("the entry {name} states {stated} bytes but inflates to more than {stated}");
    }
    if copied < stated {
        bail!("the entry {name} states {stated} bytes but inflates to {copied}");
    }
    Ok(())
}

/// The error `e` (with its causes) as one line: control characters that the archive's own
/// text brought into the message (an entry name, a variable name, the XML a parser quotes)
/// are written as escapes (`\n`, `\u{13}`), so that a refusal is always one line.
pub fn one_line(e: anyhow::Error) -> anyhow::Error {
    let text = format!("{e:#}");
    if !text.chars().any(char::is_control) {
        return e;
    }
    let escaped: String = text
        .chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect();
    anyhow::anyhow!(escaped)
}

/// Copies at most `limit` bytes from `from` to `to`; the number copied.
fn copy_limited(from: &mut impl Read, to: &mut impl Write, limit: u64) -> std::io::Result<u64> {
    std::io::copy(&mut from.take(limit), to)
}

/// Why an entry name is refused, if it is: a name that is absolute, climbs with `..` or is not
/// a plain relative path (the zip format uses `/`; a `\` or a drive letter is a Windows path).
pub fn check_name(name: &str) -> std::result::Result<(), &'static str> {
    if name.is_empty() {
        return Err("has an empty name");
    }
    let drive = name.as_bytes().get(1) == Some(&b':');
    if name.starts_with('/') || name.starts_with('\\') || drive {
        return Err("has an absolute path (refused: it would lie outside the archive's folder)");
    }
    if name.split(['/', '\\']).any(|part| part == "..") {
        return Err("climbs out with .. (refused: it would lie outside the archive's folder)");
    }
    Ok(())
}

/// The first name that the central directory of the zip archive `bytes` lists twice, if one is
/// (the zip library keeps one entry per name and would hide the other). An archive whose end
/// record cannot be found is left to the zip library to refuse.
fn duplicate_name(bytes: &[u8]) -> Option<String> {
    const END: [u8; 4] = [0x50, 0x4b, 0x05, 0x06];
    const ENTRY: [u8; 4] = [0x50, 0x4b, 0x01, 0x02];
    let r = Le(bytes);
    let u16_at = |at: usize| r.u16(at).map(|v| v as usize);
    let u32_at = |at: usize| r.u32(at).map(|v| v as usize);
    // The end record is the last 22 bytes, followed by a comment of at most 65,535 bytes.
    let from = bytes.len().saturating_sub(22 + 65_535);
    let end = (from..bytes.len().saturating_sub(21))
        .rev()
        .find(|&i| bytes[i..i + 4] == END)?;
    let count = u16_at(end + 10)?;
    let mut at = u32_at(end + 16)?;
    let mut seen = BTreeSet::new();
    for _ in 0..count {
        if bytes.get(at..at + 4)? != ENTRY {
            return None;
        }
        let (name_len, extra, comment) = (u16_at(at + 28)?, u16_at(at + 30)?, u16_at(at + 32)?);
        let name = String::from_utf8_lossy(bytes.get(at + 46..at + 46 + name_len)?);
        let name = name.trim_end_matches('/').to_string();
        if !seen.insert(name.clone()) {
            return Some(name);
        }
        at += 46 + name_len + extra + comment;
    }
    None
}

/// Little-endian reads of a file's bytes (zip records, ELF/PE/Mach-O headers) that are `None`
/// past the end.
pub(crate) struct Le<'a>(pub(crate) &'a [u8]);

impl Le<'_> {
    pub(crate) fn u16(&self, at: usize) -> Option<u64> {
        Some(u16::from_le_bytes(self.0.get(at..at + 2)?.try_into().ok()?) as u64)
    }
    pub(crate) fn u32(&self, at: usize) -> Option<u64> {
        Some(u32::from_le_bytes(self.0.get(at..at + 4)?.try_into().ok()?) as u64)
    }
    pub(crate) fn u64(&self, at: usize) -> Option<u64> {
        u64::from_le_bytes(self.0.get(at..at + 8)?.try_into().ok()?).into()
    }
}

/// The one-line error for an archive `shown` (an FMU or SSP file) that cannot be read: "not a
/// zip archive" for a file that is none, else what went wrong, without the zip library's terms.
fn unzip_error(shown: &str, e: zip::result::ZipError) -> anyhow::Error {
    match e {
        zip::result::ZipError::InvalidArchive(_) | zip::result::ZipError::UnsupportedArchive(_) => {
            anyhow::anyhow!(
                "{shown}: not a zip archive, or a damaged one (FMU and SSP files are zip archives)"
            )
        }
        other => anyhow::anyhow!("unpacking {shown}: {}", zip_words(other)),
    }
}

/// What went wrong in the zip library's error `e`, in words.
fn zip_words(e: zip::result::ZipError) -> String {
    match e {
        zip::result::ZipError::Io(io) => io.to_string(),
        zip::result::ZipError::InvalidArchive(_) | zip::result::ZipError::UnsupportedArchive(_) => {
            "the archive is damaged".to_string()
        }
        other => other.to_string(),
    }
}

/// Writes a deflated zip archive holding `files` (path inside the archive, contents), through a
/// temporary name beside it, renamed when whole.
pub fn write_zip(path: &Path, files: &[(String, Vec<u8>)]) -> Result<()> {
    let tmp = path.with_extension("fmu.partial");
    {
        let mut zip = zip::ZipWriter::new(std::fs::File::create(&tmp)?);
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        for (name, bytes) in files {
            zip.start_file(name.as_str(), options)?;
            std::io::Write::write_all(&mut zip, bytes)?;
        }
        zip.finish()?;
    }
    std::fs::rename(&tmp, path)?;
    Ok(())
}
