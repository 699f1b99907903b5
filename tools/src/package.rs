//! Builds the FMUs' shared libraries in release, once per FMI version and platform (x86-64 Linux
//! against glibc 2.17 with cargo-zigbuild; x86-64 Windows 7 and later with mingw-w64; aarch64 Linux
//! against glibc 2.17), and packs `target/fmu/<Model>.fmu` (FMI 2.0) and `target/fmu/fmi3/<Model>.fmu`
//! (FMI 3.0) for the controller PrnnAbc and the plants CartPole and CartPoleRapier, each with its
//! FMI-LS-REF reference results.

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

/// A file of an FMU archive: (path inside the archive, contents).
pub type ArchiveFile = (String, Vec<u8>);

/// The FMU crates: (package, library stem).
const FMU_CRATES: [(&str, &str); 3] = [
    ("prnn-abc-fmu", "prnn_abc_fmu"),
    ("cart-pole-fmu", "cart_pole_fmu"),
    ("cart-pole-rapier-fmu", "cart_pole_rapier_fmu"),
];

/// Builds and packs every FMU in both versions (PrnnAbc, CartPole, CartPoleRapier), each with
/// a binary for every platform of [`PLATFORMS`] (only this machine's when `host_only`, or when
/// this machine is not x86-64 Linux) and its FMI-LS-REF reference results (see `reference`);
/// returns the path of the FMI 2.0 PrnnAbc.fmu.
pub fn build_fmu(host_only: bool) -> Result<PathBuf> {
    let platforms = platforms_to_build(host_only);
    let mut packed = Vec::new();
    for version in [FmiVersion::V2, FmiVersion::V3] {
        let mut built = Vec::new();
        for platform in &platforms {
            built.push((*platform, build_libraries(platform, version, &[])?));
        }
        packed.push(pack::<PrnnAbcModel>(&built, "prnn_abc_fmu", version)?);
        packed.push(pack::<CartPoleModel>(&built, "cart_pole_fmu", version)?);
        packed.push(pack::<CartPoleRapierModel>(
            &built,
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

/// Builds and packs the PrnnAbc FMU of `version` for this machine only (without reference
/// results); returns its path.
pub fn build_fmu_version(version: FmiVersion) -> Result<PathBuf> {
    let platforms = platforms_to_build(true);
    let mut built = Vec::new();
    for platform in &platforms {
        built.push((*platform, build_libraries(platform, version, &[])?));
    }
    Ok(pack::<PrnnAbcModel>(&built, "prnn_abc_fmu", version)?.0)
}

/// Builds the PrnnAbc FMI 2.0 Windows DLL with `fmi-export`'s `fault-injection` feature (an
/// instance named `panic:<function>` panics inside that function) for the tests of the panic
/// guard, into `target/fault-injection/prnn_abc_fmu.dll`; returns its path. It is never packed.
pub fn build_fault_dll() -> Result<PathBuf> {
    let windows = PLATFORMS
        .iter()
        .find(|p| p.fmi3 == "x86_64-windows")
        .expect("Windows is a platform");
    let libs = build_libraries_of(
        windows,
        FmiVersion::V2,
        &["prnn-abc-fmu/fault-injection"],
        &["prnn-abc-fmu"],
    )?;
    let out = target_dir().join("fault-injection");
    std::fs::create_dir_all(&out)?;
    let dll = out.join("prnn_abc_fmu.dll");
    std::fs::copy(libs.join("prnn_abc_fmu.dll"), &dll)
        .with_context(|| format!("copying the fault-injection DLL to {}", dll.display()))?;
    Ok(dll)
}

/// The cargo profile of the packaged libraries (the workspace's `Cargo.toml`: release with one
/// codegen unit and fat LTO).
pub const FMU_PROFILE: &str = "fmu-release";

/// How the libraries of a platform are linked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Linker {
    /// cargo-zigbuild: Zig links against the symbols of glibc `glibc`, so the libraries load
    /// with that glibc or any newer one.
    Zig {
        /// The oldest glibc, as cargo-zigbuild's target suffix ("2.17").
        glibc: &'static str,
    },
    /// Debian's mingw-w64 gcc, with the C runtime and the unwinder linked in statically.
    Mingw,
}

/// A platform the FMUs carry a binary for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Platform {
    /// The rustc target.
    pub rust_target: &'static str,
    /// The folder below `binaries/` in FMI 2.0.
    pub fmi2: &'static str,
    /// The folder below `binaries/` in FMI 3.0.
    pub fmi3: &'static str,
    /// The suffix of a shared library ("so", "dll").
    pub suffix: &'static str,
    /// The linker.
    pub linker: Linker,
    /// Whether the standard library is built from source (`-Zbuild-std`) with Debian's
    /// `rustc-web` and `rust-web-src`: the machine's own toolchain has the standard library of
    /// its host only.
    pub build_std: bool,
}

impl Platform {
    /// The folder below `binaries/` in FMI `version`.
    pub fn folder(&self, version: FmiVersion) -> &'static str {
        match version {
            FmiVersion::V2 => self.fmi2,
            FmiVersion::V3 => self.fmi3,
        }
    }

    /// The file name of the library `lib<stem>` on this platform.
    pub fn library_file(&self, stem: &str) -> String {
        match self.suffix {
            "dll" => format!("{stem}.dll"),
            suffix => format!("lib{stem}.{suffix}"),
        }
    }
}

/// The platforms of the packaged FMUs, built on x86-64 Linux. FMI 2.0 names no platform for ARM
/// Linux, and fmpy looks for an FMI 2.0 binary of any 64-bit Linux in `linux64`, which is the
/// x86-64 one; so the FMI 2.0 FMUs carry the aarch64 library under the FMI 3.0 name
/// `aarch64-linux` (the README's platform table says so).
pub const PLATFORMS: [Platform; 3] = [
    Platform {
        rust_target: "x86_64-unknown-linux-gnu",
        fmi2: "linux64",
        fmi3: "x86_64-linux",
        suffix: "so",
        linker: Linker::Zig { glibc: "2.17" },
        build_std: false,
    },
    Platform {
        rust_target: "x86_64-win7-windows-gnu",
        fmi2: "win64",
        fmi3: "x86_64-windows",
        suffix: "dll",
        linker: Linker::Mingw,
        build_std: true,
    },
    Platform {
        rust_target: "aarch64-unknown-linux-gnu",
        fmi2: "aarch64-linux",
        fmi3: "aarch64-linux",
        suffix: "so",
        linker: Linker::Zig { glibc: "2.17" },
        build_std: true,
    },
];

/// The platforms to build on this machine: all of [`PLATFORMS`] on x86-64 Linux (unless
/// `host_only`: then the first), else this machine's own, built with a plain `cargo build`.
fn platforms_to_build(host_only: bool) -> Vec<Platform> {
    if std::env::consts::OS == "linux" && std::env::consts::ARCH == "x86_64" {
        let n = if host_only { 1 } else { PLATFORMS.len() };
        PLATFORMS[..n].to_vec()
    } else {
        Vec::new()
    }
}

/// Debian's compiler and cargo (packages rustc-web, cargo-web, rust-web-src), which build the
/// standard library for the cross targets.
const CROSS_RUSTC: &str = "/usr/bin/rustc";
const CROSS_CARGO: &str = "/usr/bin/cargo";
/// The standard library's sources of [`CROSS_RUSTC`].
const CROSS_STD_SOURCES: &str = "/usr/lib/rustlib/src/rust/library";

/// Builds the FMU libraries of every model with the feature of `version` (and `features`) for
/// `platform`, in one cargo run; returns the folder that holds them.
pub fn build_libraries(
    platform: &Platform,
    version: FmiVersion,
    features: &[&str],
) -> Result<PathBuf> {
    let packages: Vec<&str> = FMU_CRATES.iter().map(|(p, _)| *p).collect();
    build_libraries_of(platform, version, features, &packages)
}

/// [`build_libraries`] for `packages` only.
///
/// The host platform (x86-64 Linux) is built by `cargo zigbuild` with the machine's toolchain
/// into `target/x86_64-unknown-linux-gnu/fmu-release`. The cross platforms are built by Debian's
/// cargo and rustc with `-Zbuild-std` (`RUSTC_BOOTSTRAP=1`: build-std is unstable) into
/// `target/cross/<target>/fmu-release`, linked by Zig or by mingw-w64's gcc.
fn build_libraries_of(
    platform: &Platform,
    version: FmiVersion,
    features: &[&str],
    packages: &[&str],
) -> Result<PathBuf> {
    let mut path_dirs = vec![workspace_root().join(".venv").join("bin")];
    let mut command = match platform.linker {
        // cargo-zigbuild runs Zig as `python3 -m ziglang` when no `zig` is on the PATH: the
        // workspace venv (tools/scripts/setup.sh) comes first.
        Linker::Zig { glibc } => {
            let mut c = Command::new(zigbuild_program());
            c.arg("zigbuild")
                .arg("--target")
                .arg(format!("{}.{glibc}", platform.rust_target));
            c
        }
        Linker::Mingw => {
            let mut c = Command::new(CROSS_CARGO);
            c.args(["build", "--target", platform.rust_target]);
            let var = format!(
                "CARGO_TARGET_{}_LINKER",
                platform.rust_target.to_uppercase().replace('-', "_")
            );
            c.env(var, "x86_64-w64-mingw32-gcc");
            c
        }
    };
    let out_root = if platform.build_std {
        for (file, what) in [
            (CROSS_RUSTC, "rustc-web"),
            (CROSS_CARGO, "cargo-web"),
            (CROSS_STD_SOURCES, "rust-web-src"),
        ] {
            if !Path::new(file).exists() {
                bail!(
                    "{file} is missing: the {} libraries are built with Debian's {what} (install \
                     the cross tools with tools/scripts/setup.sh, or package for this machine \
                     only with `cargo xtask fmu --host-only`)",
                    platform.rust_target
                );
            }
        }
        // cargo-zigbuild calls `cargo` and `rustc` from the PATH: Debian's come first.
        let toolchain = target_dir().join("cross").join("toolchain");
        std::fs::create_dir_all(&toolchain)?;
        for (name, file) in [("cargo", CROSS_CARGO), ("rustc", CROSS_RUSTC)] {
            let link = toolchain.join(name);
            if !link.exists() {
                #[cfg(unix)]
                std::os::unix::fs::symlink(file, &link)
                    .with_context(|| format!("linking {}", link.display()))?;
                #[cfg(not(unix))]
                bail!("cross builds need a Unix host ({})", link.display());
            }
        }
        path_dirs.push(toolchain);
        command
            .env("RUSTC", CROSS_RUSTC)
            .env("CARGO", CROSS_CARGO)
            .env_remove("RUSTDOC")
            .env("RUSTC_BOOTSTRAP", "1")
            .env("CARGO_TARGET_DIR", target_dir().join("cross"))
            .arg("-Zbuild-std=std,panic_unwind");
        target_dir().join("cross")
    } else {
        target_dir()
    };
    let path = std::env::var_os("PATH").unwrap_or_default();
    path_dirs.extend(std::env::split_paths(&path));
    command.env("PATH", std::env::join_paths(path_dirs)?);
    command.args([
        "--profile",
        FMU_PROFILE,
        "--quiet",
        "--lib",
        "--no-default-features",
    ]);
    let mut all_features: Vec<String> = features.iter().map(|f| f.to_string()).collect();
    for package in packages {
        command.args(["-p", package]);
        all_features.push(format!("{package}/{}", version.feature()));
    }
    command.args(["--features", &all_features.join(",")]);
    let status = command
        .current_dir(workspace_root())
        .status()
        .with_context(|| {
            format!(
                "running the build for {} (install the tools with tools/scripts/setup.sh)",
                platform.rust_target
            )
        })?;
    if !status.success() {
        bail!(
            "building the FMU libraries (FMI {}) for {} failed",
            version.name(),
            platform.rust_target
        );
    }
    Ok(out_root.join(platform.rust_target).join(FMU_PROFILE))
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

/// Packs the FMU of model `M` from the libraries `lib<lib_stem>` of each built platform (the
/// platform and the folder that holds its libraries), or, with none, from a plain `cargo build`
/// for this machine; returns its path, its model identifier and the files written (path inside
/// the archive, contents).
fn pack<M: CoSimModel>(
    built: &[(Platform, PathBuf)],
    lib_stem: &str,
    version: FmiVersion,
) -> Result<(PathBuf, &'static str, Vec<ArchiveFile>)> {
    let out_dir = version.out_dir();
    std::fs::create_dir_all(&out_dir)?;
    let id = M::INFO.model_identifier;
    let fmu = out_dir.join(format!("{id}.fmu"));
    let description = match version {
        FmiVersion::V2 => prnn_abc_xml::fmi2::model_description::<M>(),
        FmiVersion::V3 => prnn_abc_xml::fmi3::model_description::<M>(),
    };
    let mut files: Vec<ArchiveFile> =
        vec![("modelDescription.xml".into(), description.into_bytes())];
    let mut binaries = Vec::new();
    for (platform, libs) in built {
        binaries.push((
            platform.folder(version),
            platform.suffix,
            libs.join(platform.library_file(lib_stem)),
        ));
    }
    if built.is_empty() {
        let (folder, suffix) = platform_of(version)?;
        let libs = build_host_libraries(version)?;
        let file = match suffix {
            "dll" => format!("{lib_stem}.dll"),
            _ => format!("lib{lib_stem}.{suffix}"),
        };
        binaries.push((folder, suffix, libs.join(file)));
    }
    for (folder, suffix, library) in binaries {
        files.push((
            format!("binaries/{folder}/{id}.{suffix}"),
            std::fs::read(&library).with_context(|| format!("reading {}", library.display()))?,
        ));
    }
    files.push((
        "documentation/index.html".into(),
        prnn_abc_xml::documentation::index_html::<M>().into_bytes(),
    ));
    write_zip(&fmu, &files)?;
    Ok((fmu, id, files))
}

/// On a machine other than x86-64 Linux: its own FMU libraries of `version`, from a plain
/// `cargo build` into `target/fmu-release`; returns that folder.
fn build_host_libraries(version: FmiVersion) -> Result<PathBuf> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut command = Command::new(cargo);
    command.args([
        "build",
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
    if !command.current_dir(workspace_root()).status()?.success() {
        bail!("building the FMU libraries (FMI {}) failed", version.name());
    }
    Ok(target_dir().join(FMU_PROFILE))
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
