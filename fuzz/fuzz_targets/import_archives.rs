//! The master's import path from raw bytes: the archive reader, the model-description checks
//! and parsers of both versions, the binary's header check, the SSP reader and its connection
//! checks ([`fmi_import::inspect`], [`fmi_import::ssp::inspect`]), within the default
//! [`ImportLimits`]. Nothing here writes a file or loads a library.
//!
//! The first byte picks how the rest is read (`a` to `e`, then cyclically):
//! - `a`: an FMU or SSP archive, as is;
//! - `b`: an XML document, through the checks and into both model-description readers and the
//!   system-structure reader;
//! - `c`: the modelDescription.xml of an FMU archive that also holds a header-only library of
//!   this platform (so that a description that passes reaches the binary check);
//! - `d`: the SystemStructure.ssd of an SSP archive with two such FMUs (`resources/a.fmu`, with
//!   inputs `u`, `w` and output `y`, and `resources/b.fmu`, with input `y` and outputs `u`, `z`),
//!   so that the connection checks run;
//! - `e`: the entries of an archive, each `name \x01 contents`, separated by `\x00` (stored and
//!   deflated in turn), read as an FMU and as an SSP.
//!
//! Invariants: no panic, no hang, memory within the limits; every refusal is one line that names
//! the archive.
#![no_main]

use fmi_import::{ssp, ImportLimits};
use std::io::Write;

const FMU: &str = "fuzz.fmu";
const SSP: &str = "fuzz.ssp";

/// A one-line refusal that names `shown`, or an accepted input.
fn one_line<T>(result: anyhow::Result<T>, shown: &str) {
    if let Err(e) = result {
        let message = format!("{e:#}");
        assert!(!message.contains('\n'), "not one line: {message:?}");
        assert!(
            message.contains(shown),
            "does not name {shown}: {message:?}"
        );
    }
}

/// A zip archive of `entries`, deflated and stored in turn; entries the writer refuses (a name
/// given twice) are left out.
fn zip_of(entries: &[(String, &[u8])]) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (i, (name, bytes)) in entries.iter().enumerate() {
        let method = if i % 2 == 0 {
            zip::CompressionMethod::Deflated
        } else {
            zip::CompressionMethod::Stored
        };
        let options = zip::write::SimpleFileOptions::default().compression_method(method);
        if zip.start_file(name.as_str(), options).is_ok() {
            let _ = zip.write_all(bytes);
        }
    }
    zip.finish().map(|c| c.into_inner()).unwrap_or_default()
}

/// The 64-byte ELF header of an x86-64 or AArch64 shared library with no segments or sections:
/// whole, of this platform, and nothing to load.
fn header_only_library() -> Vec<u8> {
    let mut elf = vec![0u8; 64];
    elf[..4].copy_from_slice(b"\x7fELF");
    elf[4] = 2; // 64-bit
    elf[5] = 1; // little-endian
    elf[6] = 1;
    elf[16] = 3; // a shared object
    let machine: u16 = if cfg!(target_arch = "aarch64") {
        183
    } else {
        62
    };
    elf[18..20].copy_from_slice(&machine.to_le_bytes());
    elf
}

/// An FMU archive of the FMI 2.0 description `md` and a header-only library.
fn fmu_of(md: &[u8]) -> Vec<u8> {
    let (platform, suffix) = fmi_import::platform_of(fmi_import::FmiVersion::V2).unwrap();
    zip_of(&[
        ("modelDescription.xml".into(), md),
        (
            format!("binaries/{platform}/M.{suffix}"),
            &header_only_library(),
        ),
    ])
}

/// The FMI 2.0 description of a model `M` with these Real variables (name, causality).
fn md2(vars: &[(&str, &str)]) -> String {
    let mut text = String::from(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{0}">
<CoSimulation modelIdentifier="M"/>
<ModelVariables>
"#,
    );
    for (i, (name, causality)) in vars.iter().enumerate() {
        text += &format!(
            "<ScalarVariable name=\"{name}\" valueReference=\"{i}\" causality=\"{causality}\"><Real/></ScalarVariable>\n"
        );
    }
    text + "</ModelVariables>\n<ModelStructure/>\n</fmiModelDescription>\n"
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let limits = ImportLimits::DEFAULT;
    match mode.wrapping_sub(b'a') % 5 {
        0 => {
            one_line(fmi_import::inspect(rest, FMU, &limits), FMU);
            one_line(ssp::inspect(rest, SSP, &limits), SSP);
        }
        1 => {
            if let Ok(text) = fmi_import::xml_check::check_text(rest.to_vec(), &limits) {
                one_line(fmi_import::Description::read(&text, FMU), FMU);
                let _ = ssp::parse_system_structure(&text);
            }
        }
        2 => one_line(fmi_import::inspect(&fmu_of(rest), FMU, &limits), FMU),
        3 => {
            let a = fmu_of(md2(&[("u", "input"), ("w", "input"), ("y", "output")]).as_bytes());
            let b = fmu_of(md2(&[("y", "input"), ("u", "output"), ("z", "output")]).as_bytes());
            let archive = zip_of(&[
                ("SystemStructure.ssd".into(), rest),
                ("resources/a.fmu".into(), &a),
                ("resources/b.fmu".into(), &b),
            ]);
            one_line(ssp::inspect(&archive, SSP, &limits), SSP);
        }
        _ => {
            let entries: Vec<(String, &[u8])> = rest
                .split(|&b| b == 0)
                .map(|chunk| {
                    let at = chunk.iter().position(|&b| b == 1).unwrap_or(chunk.len());
                    let name = String::from_utf8_lossy(&chunk[..at]).into_owned();
                    (name, chunk.get(at + 1..).unwrap_or_default())
                })
                .collect();
            let archive = zip_of(&entries);
            one_line(fmi_import::inspect(&archive, FMU, &limits), FMU);
            one_line(ssp::inspect(&archive, SSP, &limits), SSP);
        }
    }
});
