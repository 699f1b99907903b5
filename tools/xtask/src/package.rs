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
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{mpsc, OnceLock};
use std::time::{Duration, Instant};

use crate::reference;
pub use prnn_cosim::import::archive::write_zip;
use prnn_cosim::import::{platform_of, FmiVersion};

/// The workspace's root folder.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("tools/xtask lies inside the workspace")
        .to_path_buf()
}

/// The cargo target folder (honours `CARGO_TARGET_DIR`).
pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("target"))
}

/// The cargo feature of the FMU crates that exports FMI `version`.
fn feature(version: FmiVersion) -> &'static str {
    match version {
        FmiVersion::V2 => "fmi2",
        FmiVersion::V3 => "fmi3",
    }
}

/// The folder below `target/` that holds the packaged FMUs of FMI `version`: `target/fmu` and
/// `target/fmu/fmi3`.
pub fn out_dir(version: FmiVersion) -> PathBuf {
    match version {
        FmiVersion::V2 => target_dir().join("fmu"),
        FmiVersion::V3 => target_dir().join("fmu").join("fmi3"),
    }
}

/// How often [`stage`] repeats the line of a step that is still running.
const HEARTBEAT: Duration = Duration::from_secs(60);

/// Runs `work` as a stage of the packaging: prints `what` with the seconds since the first stage
/// on standard error, and repeats it each minute while `work` runs, so that a cold build (many
/// minutes of compiling) is never silent for long.
fn stage<T>(what: &str, work: impl FnOnce() -> Result<T>) -> Result<T> {
    static START: OnceLock<Instant> = OnceLock::new();
    let start = *START.get_or_init(Instant::now);
    eprintln!("[{:>4}s] {what}", start.elapsed().as_secs());
    let (done, waiting) = mpsc::channel::<()>();
    std::thread::scope(|scope| {
        scope.spawn(move || {
            while let Err(mpsc::RecvTimeoutError::Timeout) = waiting.recv_timeout(HEARTBEAT) {
                eprintln!("[{:>4}s]   still: {what}", start.elapsed().as_secs());
            }
        });
        let result = work();
        drop(done);
        result
    })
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
    let builds = 2 * platforms.len();
    let mut packed = Vec::new();
    for (v, version) in [FmiVersion::V2, FmiVersion::V3].into_iter().enumerate() {
        let mut built = Vec::new();
        for (p, platform) in platforms.iter().enumerate() {
            let what = format!(
                "building the FMU libraries, FMI {} for {} ({}/{builds}; a cold build takes minutes)",
                version.name(),
                platform.rust_target,
                v * platforms.len() + p + 1,
            );
            let libs = stage(&what, || build_libraries(platform, version, &[]))?;
            built.push((*platform, libs));
        }
        let what = format!(
            "packing PrnnAbc, CartPole, CartPoleRapier (FMI {})",
            version.name()
        );
        stage(&what, || {
            packed.push(pack::<PrnnAbcModel>(&built, "prnn_abc_fmu", version)?);
            packed.push(pack::<CartPoleModel>(&built, "cart_pole_fmu", version)?);
            packed.push(pack::<CartPoleRapierModel>(
                &built,
                "cart_pole_rapier_fmu",
                version,
            )?);
            Ok(())
        })?;
    }
    let controller = out_dir(FmiVersion::V2).join("PrnnAbc.fmu");
    stage(
        "recording the reference results into each FMU (FMI-LS-REF)",
        || {
            let record =
                reference::record_closed_loop(&prnn_cosim::import::Fmu::load(&controller)?)?;
            for (fmu, id, files) in &packed {
                let mut all = files.clone();
                let imported = prnn_cosim::import::Fmu::load(fmu)?;
                all.extend(reference::reference_files(&imported, id, &record)?);
                drop(imported);
                write_zip(fmu, &all)?;
            }
            Ok(())
        },
    )?;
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
    /// Whether the standard library is built from source (`-Zbuild-std`, from Debian's
    /// `rust-web-src`): `rustc-web` comes with the standard library of its host only.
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
/// `aarch64-linux` (the platform table of docs/compatibility.md says so).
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
/// Every platform is built by Debian's cargo and rustc (packages cargo-web, rustc-web), not by
/// the machine's rustup toolchain: the packaged bits then depend on one pinned compiler, the one
/// whose standard library sources (rust-web-src) the cross targets need, and not on whichever
/// toolchain a machine has. The x86-64 Linux standard library comes prebuilt with rustc-web; the
/// others are built from source with `-Zbuild-std` (unstable: `RUSTC_BOOTSTRAP=1`). The Linux
/// libraries are linked by Zig through cargo-zigbuild, the Windows ones by mingw-w64's gcc. All
/// go to the machine's packaging target folder ([`packaging_target_dir`]), so that each target's
/// standard library and dependencies are built once per machine.
fn build_libraries_of(
    platform: &Platform,
    version: FmiVersion,
    features: &[&str],
    packages: &[&str],
) -> Result<PathBuf> {
    for (file, what) in [
        (CROSS_RUSTC, "rustc-web"),
        (CROSS_CARGO, "cargo-web"),
        (CROSS_STD_SOURCES, "rust-web-src"),
    ] {
        if !Path::new(file).exists() {
            bail!(
                "{file} is missing: the FMU libraries are built with Debian's {what} (install it \
                 with tools/scripts/setup.sh)"
            );
        }
    }
    let out_root = packaging_target_dir();
    // cargo-zigbuild runs Zig as `python3 -m ziglang` when no `zig` is on the PATH: the
    // workspace venv (tools/scripts/setup.sh) comes first. It calls `cargo` and `rustc` from
    // the PATH: Debian's come next.
    let toolchain = out_root.join("toolchain");
    std::fs::create_dir_all(&toolchain)
        .with_context(|| format!("creating {}", toolchain.display()))?;
    for (name, file) in [("cargo", CROSS_CARGO), ("rustc", CROSS_RUSTC)] {
        let link = toolchain.join(name);
        if !link.exists() {
            #[cfg(unix)]
            std::os::unix::fs::symlink(file, &link)
                .with_context(|| format!("linking {}", link.display()))?;
            #[cfg(not(unix))]
            bail!("the packaging needs a Unix host ({})", link.display());
        }
    }
    let mut path_dirs = vec![workspace_root().join(".venv").join("bin"), toolchain];
    let mut command = match platform.linker {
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
    command
        .env("RUSTC", CROSS_RUSTC)
        .env("CARGO", CROSS_CARGO)
        .env_remove("RUSTDOC")
        .env_remove("RUSTUP_TOOLCHAIN")
        .env("CARGO_TARGET_DIR", &out_root);
    if platform.build_std {
        command
            .env("RUSTC_BOOTSTRAP", "1")
            .arg("-Zbuild-std=std,panic_unwind");
    }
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
        all_features.push(format!("{package}/{}", feature(version)));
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

/// The cargo target folder of the packaged libraries, one per machine: `$PRNN_ABC_FMU_TARGET_DIR`,
/// else `$XDG_CACHE_HOME/prnn-abc/fmu-target`, else `~/.cache/prnn-abc/fmu-target`, else (no
/// home) `target/fmu-target` of the checkout.
pub fn packaging_target_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("PRNN_ABC_FMU_TARGET_DIR") {
        return PathBuf::from(dir);
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")));
    match cache {
        Some(cache) => cache.join("prnn-abc").join("fmu-target"),
        None => target_dir().join("fmu-target"),
    }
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
    let out_dir = out_dir(version);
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
        features.push(format!("{package}/{}", feature(version)));
    }
    command.args(["--features", &features.join(",")]);
    if !command.current_dir(workspace_root()).status()?.success() {
        bail!("building the FMU libraries (FMI {}) failed", version.name());
    }
    Ok(target_dir().join(FMU_PROFILE))
}

/// Writes `target/ssp/ClosedLoop-CartPole.ssp`, `target/ssp/ClosedLoop-CartPoleRapier.ssp` and
/// their measured-force variants `ClosedLoop-CartPole-MeasuredForce.ssp`,
/// `ClosedLoop-CartPoleRapier-MeasuredForce.ssp` ([`prnn_cosim::master::ssp::Variant`]) from the
/// packaged FMI 2.0 FMUs of `target/fmu/` (which must exist); returns their paths.
pub fn write_shipped_ssp() -> Result<Vec<PathBuf>> {
    let fmu_dir = out_dir(FmiVersion::V2);
    let out_dir = target_dir().join("ssp");
    let mut written = Vec::new();
    for variant in prnn_cosim::master::ssp::Variant::ALL {
        for plant in ["CartPole", "CartPoleRapier"] {
            let out = out_dir.join(format!("{}.ssp", variant.name(plant)));
            prnn_cosim::master::ssp::write_ssp(
                &out,
                plant,
                variant,
                &fmu_dir.join(format!("{plant}.fmu")),
                &fmu_dir.join("PrnnAbc.fmu"),
            )?;
            written.push(out);
        }
    }
    Ok(written)
}
