//! Builds the controller's shared library in release and packs `PrnnAbc.fmu`.

use anyhow::{bail, Context, Result};
use prnn_abc::cosim::CoSimModel;
use prnn_abc::prnn_fmu::PrnnAbcModel;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use zip::write::SimpleFileOptions;

/// The workspace's root folder.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tools/ lies inside the workspace")
        .to_path_buf()
}

/// The cargo target folder (honours `CARGO_TARGET_DIR`).
pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("target"))
}

/// The platform folder of `binaries/` for this machine, and the library's file suffix.
pub fn platform() -> Result<(&'static str, &'static str)> {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => Ok(("linux64", "so")),
        ("linux", "x86") => Ok(("linux32", "so")),
        ("macos", _) => Ok(("darwin64", "dylib")),
        ("windows", "x86_64") => Ok(("win64", "dll")),
        (os, arch) => bail!("no FMI 2.0 platform folder for {os}/{arch}"),
    }
}

/// Runs `cargo build --release -p prnn-abc --lib` and packs the FMU; returns its path.
pub fn build_fmu() -> Result<PathBuf> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(cargo)
        .args(["build", "--release", "--quiet", "-p", "prnn-abc", "--lib"])
        .current_dir(workspace_root())
        .status()
        .context("running cargo build")?;
    if !status.success() {
        bail!("cargo build of the controller library failed");
    }
    let (platform, suffix) = platform()?;
    let lib_name = match suffix {
        "dll" => "prnn_abc.dll".to_string(),
        _ => format!("libprnn_abc.{suffix}"),
    };
    let library = target_dir().join("release").join(lib_name);
    let out_dir = target_dir().join("fmu");
    std::fs::create_dir_all(&out_dir)?;
    let id = PrnnAbcModel::INFO.model_identifier;
    let fmu = out_dir.join(format!("{id}.fmu"));
    let files: Vec<(String, Vec<u8>)> = vec![
        (
            "modelDescription.xml".into(),
            prnn_abc_xml::model_description::<PrnnAbcModel>().into_bytes(),
        ),
        (
            format!("binaries/{platform}/{id}.{suffix}"),
            std::fs::read(&library).with_context(|| format!("reading {}", library.display()))?,
        ),
        (
            "documentation/index.html".into(),
            prnn_abc_xml::documentation::index_html::<PrnnAbcModel>().into_bytes(),
        ),
    ];
    write_zip(&fmu, &files)?;
    Ok(fmu)
}

/// Writes a deflated zip archive holding `files` (path inside the archive, contents).
pub fn write_zip(path: &Path, files: &[(String, Vec<u8>)]) -> Result<()> {
    let tmp = path.with_extension("fmu.partial");
    {
        let mut zip = zip::ZipWriter::new(File::create(&tmp)?);
        let options =
            SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        for (name, bytes) in files {
            zip.start_file(name.as_str(), options)?;
            zip.write_all(bytes)?;
        }
        zip.finish()?;
    }
    std::fs::rename(&tmp, path)?;
    Ok(())
}
