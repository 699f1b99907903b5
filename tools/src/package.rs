//! Builds the FMUs' shared libraries in release, once per FMI version (on x86-64 Linux with
//! cargo-zigbuild against glibc 2.17), and packs `target/fmu/<Model>.fmu` (FMI 2.0) and
//! `target/fmu/fmi3/<Model>.fmu` (FMI 3.0) for the controller PrnnAbc and the plants CartPole
//! and CartPoleRapier, each with its FMI-LS-REF reference results.

use anyhow::{bail, Context, Result};
use cart_pole_fmu::CartPoleModel;
use cart_pole_rapier_fmu::CartPoleRapierModel;
use fmi_export::CoSimModel;
use prnn_abc_fmu::PrnnAbcModel;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::reference;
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

/// An FMI version the packager builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0.
    V2,
    /// FMI 3.0.
    V3,
}

impl FmiVersion {
    /// "2.0" or "3.0".
    pub fn name(self) -> &'static str {
        match self {
            Self::V2 => "2.0",
            Self::V3 => "3.0",
        }
    }

    /// The cargo feature of the FMU crate that exports this version.
    fn feature(self) -> &'static str {
        match self {
            Self::V2 => "fmi2",
            Self::V3 => "fmi3",
        }
    }

    /// The folder below `target/` that holds the FMU of this version.
    pub fn out_dir(self) -> PathBuf {
        match self {
            Self::V2 => target_dir().join("fmu"),
            Self::V3 => target_dir().join("fmu").join("fmi3"),
        }
    }
}

/// The platform folder of `binaries/` for this machine in FMI `version`, and the library's
/// file suffix.
pub fn platform_of(version: FmiVersion) -> Result<(&'static str, &'static str)> {
    let v2 = version == FmiVersion::V2;
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => Ok((if v2 { "linux64" } else { "x86_64-linux" }, "so")),
        ("linux", "x86") => Ok((if v2 { "linux32" } else { "x86-linux" }, "so")),
        ("macos", "aarch64") if !v2 => Ok(("aarch64-darwin", "dylib")),
        ("macos", _) => Ok((if v2 { "darwin64" } else { "x86_64-darwin" }, "dylib")),
        ("windows", "x86_64") => Ok((if v2 { "win64" } else { "x86_64-windows" }, "dll")),
        (os, arch) => bail!("no FMI platform folder for {os}/{arch}"),
    }
}

/// The FMI 2.0 platform folder of `binaries/` for this machine, and the library's file suffix.
pub fn platform() -> Result<(&'static str, &'static str)> {
    platform_of(FmiVersion::V2)
}

/// The rustc target of the FMU libraries on x86-64 Linux.
pub const PORTABLE_TARGET: &str = "x86_64-unknown-linux-gnu";
/// The oldest glibc the FMU libraries load with on Linux (manylinux2014), as cargo-zigbuild's
/// target suffix.
pub const PORTABLE_GLIBC: &str = "2.17";

/// A file of an FMU archive: (path inside the archive, contents).
pub type ArchiveFile = (String, Vec<u8>);

/// The FMU crates: (package, library stem).
const FMU_CRATES: [(&str, &str); 3] = [
    ("prnn-abc-fmu", "prnn_abc_fmu"),
    ("cart-pole-fmu", "cart_pole_fmu"),
    ("cart-pole-rapier-fmu", "cart_pole_rapier_fmu"),
];

/// Builds and packs every FMU in both versions (PrnnAbc, CartPole, CartPoleRapier), each with
/// its FMI-LS-REF reference results (see `reference`); returns the path of the FMI 2.0
/// PrnnAbc.fmu.
pub fn build_fmu() -> Result<PathBuf> {
    let mut packed = Vec::new();
    for version in [FmiVersion::V2, FmiVersion::V3] {
        let libs = build_libraries(version)?;
        packed.push(pack::<PrnnAbcModel>(&libs, "prnn_abc_fmu", version)?);
        packed.push(pack::<CartPoleModel>(&libs, "cart_pole_fmu", version)?);
        packed.push(pack::<CartPoleRapierModel>(
            &libs,
            "cart_pole_rapier_fmu",
            version,
        )?);
    }
    let controller = FmiVersion::V2.out_dir().join("PrnnAbc.fmu");
    let record = reference::record_closed_loop(&crate::fmi_import::Fmu::load(&controller)?)?;
    for (fmu, id, files) in &packed {
        let mut all = files.clone();
        let imported = crate::fmi_import::Fmu::load(fmu)?;
        all.extend(reference::reference_files(&imported, id, &record)?);
        drop(imported);
        write_zip(fmu, &all)?;
    }
    Ok(controller)
}

/// Builds and packs the PrnnAbc FMU of `version` (without reference results); returns its path.
pub fn build_fmu_version(version: FmiVersion) -> Result<PathBuf> {
    let libs = build_libraries(version)?;
    Ok(pack::<PrnnAbcModel>(&libs, "prnn_abc_fmu", version)?.0)
}

/// The cargo profile of the packaged libraries (the workspace's `Cargo.toml`: release with one
/// codegen unit and fat LTO).
pub const FMU_PROFILE: &str = "fmu-release";

/// Builds the FMU libraries of every model with the feature of `version` only, in one cargo
/// run (the dependencies are the same for both versions and built once); returns the folder
/// that holds them. On x86-64 Linux this is `cargo zigbuild` for `x86_64-unknown-linux-gnu.2.17`
/// (Zig links against glibc 2.17's symbols, so the libraries load on glibc 2.17 or newer) into
/// `target/x86_64-unknown-linux-gnu/fmu-release`; elsewhere a plain `cargo build` into
/// `target/fmu-release`.
pub fn build_libraries(version: FmiVersion) -> Result<PathBuf> {
    let portable = std::env::consts::OS == "linux" && std::env::consts::ARCH == "x86_64";
    let mut command = if portable {
        let mut c = Command::new(zigbuild_program());
        c.arg("zigbuild")
            .arg("--target")
            .arg(format!("{PORTABLE_TARGET}.{PORTABLE_GLIBC}"));
        // cargo-zigbuild runs Zig as `python3 -m ziglang` when no `zig` is on the PATH: the
        // workspace venv (tools/scripts/setup.sh) comes first.
        let venv_bin = workspace_root().join(".venv").join("bin");
        let path = std::env::var_os("PATH").unwrap_or_default();
        let mut dirs = vec![venv_bin];
        dirs.extend(std::env::split_paths(&path));
        c.env("PATH", std::env::join_paths(dirs)?);
        c
    } else {
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let mut c = Command::new(cargo);
        c.arg("build");
        c
    };
    command.args([
        "--profile",
        FMU_PROFILE,
        "--quiet",
        "--lib",
        "--no-default-features",
    ]);
    let mut features = Vec::new();
    for (package, _) in FMU_CRATES {
        command.args(["-p", package]);
        features.push(format!("{package}/{}", version.feature()));
    }
    command.args(["--features", &features.join(",")]);
    let status = command
        .current_dir(workspace_root())
        .status()
        .with_context(|| {
            if portable {
                "running cargo-zigbuild (install it and Zig with tools/scripts/setup.sh)"
            } else {
                "running cargo build"
            }
        })?;
    if !status.success() {
        bail!("building the FMU libraries (FMI {}) failed", version.name());
    }
    Ok(if portable {
        target_dir().join(PORTABLE_TARGET).join(FMU_PROFILE)
    } else {
        target_dir().join(FMU_PROFILE)
    })
}

/// The cargo-zigbuild program: the workspace venv's, else the one on the PATH.
fn zigbuild_program() -> PathBuf {
    let venv = workspace_root().join(".venv/bin/cargo-zigbuild");
    if venv.exists() {
        venv
    } else {
        PathBuf::from("cargo-zigbuild")
    }
}

/// Packs the FMU of model `M` from the library `lib<lib_stem>` in `libs`; returns its path,
/// its model identifier and the files written (path inside the archive, contents).
fn pack<M: CoSimModel>(
    libs: &Path,
    lib_stem: &str,
    version: FmiVersion,
) -> Result<(PathBuf, &'static str, Vec<ArchiveFile>)> {
    let (platform, suffix) = platform_of(version)?;
    let lib_name = match suffix {
        "dll" => format!("{lib_stem}.dll"),
        _ => format!("lib{lib_stem}.{suffix}"),
    };
    let library = libs.join(lib_name);
    let out_dir = version.out_dir();
    std::fs::create_dir_all(&out_dir)?;
    let id = M::INFO.model_identifier;
    let fmu = out_dir.join(format!("{id}.fmu"));
    let description = match version {
        FmiVersion::V2 => prnn_abc_xml::fmi2::model_description::<M>(),
        FmiVersion::V3 => prnn_abc_xml::fmi3::model_description::<M>(),
    };
    let files: Vec<ArchiveFile> = vec![
        ("modelDescription.xml".into(), description.into_bytes()),
        (
            format!("binaries/{platform}/{id}.{suffix}"),
            std::fs::read(&library).with_context(|| format!("reading {}", library.display()))?,
        ),
        (
            "documentation/index.html".into(),
            prnn_abc_xml::documentation::index_html::<M>().into_bytes(),
        ),
    ];
    write_zip(&fmu, &files)?;
    Ok((fmu, id, files))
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
