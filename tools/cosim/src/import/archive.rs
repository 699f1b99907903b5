//! Zip archives, the container of FMU and SSP files: writing one, and the plain-words error for
//! one that cannot be unpacked. The bottom floor of the master, with no dependency above it.

use anyhow::Result;
use std::path::Path;

/// The one-line error for an archive `path` (an FMU or SSP file) that cannot be unpacked: "not a
/// zip archive" for a file that is none, else what went wrong, without the zip library's terms.
pub fn unzip_error(path: &Path, e: zip::result::ZipError) -> anyhow::Error {
    match e {
        zip::result::ZipError::InvalidArchive(_) | zip::result::ZipError::UnsupportedArchive(_) => {
            anyhow::anyhow!(
                "{}: not a zip archive (FMU and SSP files are zip archives)",
                path.display()
            )
        }
        zip::result::ZipError::Io(io) => anyhow::anyhow!("unpacking {}: {io}", path.display()),
        other => anyhow::anyhow!("unpacking {}: {other}", path.display()),
    }
}

/// Writes a deflated zip archive holding `files` (path inside the archive, contents).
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
