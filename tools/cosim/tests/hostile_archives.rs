//! FMU and SSP archives from a supplier nobody here controls, read as hostile: each bad archive
//! is refused with one line naming the archive and what is wrong with it, before anything of it
//! is loaded, and nothing is written outside the importer's temporary folder. The archives are
//! built here from the zip format and the FMI and SSP texts, not from the FMUs this workspace
//! packages, so every case is one defect of an otherwise loadable archive.

use prnn_cosim::import::{Fmu, ImportLimits};
use prnn_cosim::master::ssp;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A model description of an FMI 2.0 Co-Simulation FMU `M` with the variables `vars` (each a
/// `<ScalarVariable>` element).
fn md2(vars: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{{8c4e810f-3df3-4a00-8276-176fa3c9f000}}">
  <CoSimulation modelIdentifier="M"/>
  <ModelVariables>
{vars}
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"#
    )
}

/// An input `u` (1) and an output `y` (2).
const VARS2: &str = r#"    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous"><Real/></ScalarVariable>"#;

/// A model description of an FMI 3.0 Co-Simulation FMU `M` with the variables `vars`.
fn md3(vars: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="M" instantiationToken="{{8c4e810f-3df3-4a00-8276-176fa3c9f000}}">
  <CoSimulation modelIdentifier="M"/>
  <ModelVariables>
{vars}
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"#
    )
}

/// The binary's path inside an FMI 2.0 FMU on this machine.
fn binary2() -> String {
    let (platform, suffix) =
        prnn_cosim::import::platform_of(prnn_cosim::import::FmiVersion::V2).unwrap();
    format!("binaries/{platform}/M.{suffix}")
}

/// Writes a zip archive of `entries` (name, contents) to a new file in `dir`.
fn archive(dir: &Path, name: &str, entries: &[(&str, &[u8])]) -> PathBuf {
    let path = dir.join(name);
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for (entry, bytes) in entries {
        zip.start_file(*entry, options).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
    path
}

/// The error of loading the FMU `path` within `limits`, as the user reads it.
fn refusal(path: &Path, limits: &ImportLimits) -> String {
    match Fmu::load_with(path, limits) {
        Ok(_) => panic!("{} was accepted", path.display()),
        Err(e) => format!("{e:#}"),
    }
}

/// Asserts that `message` is one line that names `path` and says `what`.
fn says(message: &str, path: &Path, what: &str) {
    assert!(!message.contains('\n'), "not one line: {message}");
    assert!(
        message.contains(&path.display().to_string()),
        "does not name the archive: {message}"
    );
    assert!(message.contains(what), "does not say {what:?}: {message}");
}

/// Replaces every occurrence of `from` by `to` (of the same length) in the file `path`.
fn patch(path: &Path, from: &[u8], to: &[u8]) {
    assert_eq!(from.len(), to.len());
    let mut bytes = std::fs::read(path).unwrap();
    let mut n = 0;
    for i in 0..=bytes.len() - from.len() {
        if &bytes[i..i + from.len()] == from {
            bytes[i..i + from.len()].copy_from_slice(to);
            n += 1;
        }
    }
    assert!(n > 0, "nothing to patch");
    std::fs::write(path, bytes).unwrap();
}

fn dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn an_archive_that_inflates_past_the_limit_in_all_is_refused_as_a_zip_bomb() {
    let d = dir();
    // 2 MiB of random-looking bytes (no compression helps) against a limit of 1 MiB.
    let noise: Vec<u8> = (0u32..1 << 21)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let md = md2(VARS2);
    let p = archive(
        d.path(),
        "big.fmu",
        &[
            ("modelDescription.xml", md.as_bytes()),
            ("resources/big.bin", &noise),
        ],
    );
    let limits = ImportLimits {
        max_unpacked_bytes: 1 << 20,
        ..ImportLimits::DEFAULT
    };
    says(&refusal(&p, &limits), &p, "refused as a zip bomb");
}

#[test]
fn an_entry_that_inflates_more_than_a_thousand_times_is_refused_as_a_zip_bomb() {
    let d = dir();
    let zeros = vec![0u8; 16 << 20];
    let md = md2(VARS2);
    let p = archive(
        d.path(),
        "bomb.fmu",
        &[
            ("modelDescription.xml", md.as_bytes()),
            ("resources/zeros", &zeros),
        ],
    );
    let m = refusal(&p, &ImportLimits::DEFAULT);
    says(&m, &p, "refused as a zip bomb");
    says(&m, &p, "resources/zeros");
}

/// An archive of `entries` in which `entry` (5000 bytes of `a`) states 1000 bytes, in its local
/// header and in the central directory.
fn lying(d: &Path, name: &str, entry: &str, rest: &[(&str, &[u8])]) -> PathBuf {
    let text = vec![b'a'; 5000];
    let mut entries = rest.to_vec();
    entries.push((entry, &text));
    let p = archive(d, name, &entries);
    patch(&p, &5000u32.to_le_bytes(), &1000u32.to_le_bytes());
    p
}

#[test]
fn an_entry_whose_stated_size_lies_is_refused() {
    let d = dir();
    let md = md2(VARS2);
    // The binary is read (for its header) before anything is unpacked.
    let p = lying(
        d.path(),
        "lies.fmu",
        &binary2(),
        &[("modelDescription.xml", md.as_bytes())],
    );
    let m = refusal(&p, &ImportLimits::DEFAULT);
    says(&m, &p, "states 1000 bytes but inflates to more than 1000");
    // Any other entry is held to its stated size as it is unpacked.
    #[cfg(target_os = "linux")]
    {
        let lib = a_library_without_fmi();
        let p = lying(
            d.path(),
            "lies-in-a-resource.fmu",
            "resources/a.txt",
            &[("modelDescription.xml", md.as_bytes()), (&binary2(), &lib)],
        );
        let m = refusal(&p, &ImportLimits::DEFAULT);
        says(
            &m,
            &p,
            "the entry resources/a.txt states 1000 bytes but inflates to more than 1000",
        );
    }
}

#[test]
fn a_truncated_archive_is_refused() {
    let d = dir();
    let md = md2(VARS2);
    let p = archive(
        d.path(),
        "cut.fmu",
        &[("modelDescription.xml", md.as_bytes())],
    );
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "not a zip archive, or a damaged one",
    );
}

#[test]
fn an_entry_that_climbs_out_with_dot_dot_is_refused_and_nothing_is_written() {
    let d = dir();
    let inner = d.path().join("a/b");
    std::fs::create_dir_all(&inner).unwrap();
    let md = md2(VARS2);
    let name = format!("../../escaped-{}.txt", std::process::id());
    let p = archive(
        &inner,
        "climb.fmu",
        &[("modelDescription.xml", md.as_bytes()), (&name, b"out")],
    );
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "climbs out with ..",
    );
    // Two levels above the temporary folder unpacked into, or above this test's folders.
    let file = format!("escaped-{}.txt", std::process::id());
    let tmp = std::env::temp_dir();
    for above in [tmp.parent().unwrap_or(&tmp), &tmp, d.path()] {
        let escaped = above.join(&file);
        assert!(!escaped.exists(), "{} was written", escaped.display());
    }
}

#[test]
fn an_entry_with_an_absolute_path_is_refused() {
    let d = dir();
    let md = md2(VARS2);
    let p = archive(
        d.path(),
        "abs.fmu",
        &[
            ("modelDescription.xml", md.as_bytes()),
            ("/tmp/absolute.txt", b"out"),
        ],
    );
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "has an absolute path",
    );
}

#[test]
fn a_symbolic_link_entry_is_refused() {
    let d = dir();
    let p = d.path().join("link.fmu");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&p).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    zip.start_file("modelDescription.xml", options).unwrap();
    zip.write_all(md2(VARS2).as_bytes()).unwrap();
    zip.add_symlink("resources/passwd", "/etc/passwd", options)
        .unwrap();
    zip.finish().unwrap();
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "is a symbolic link",
    );
}

#[test]
fn a_name_twice_in_the_central_directory_is_refused() {
    let d = dir();
    let md = md2(VARS2);
    let p = archive(
        d.path(),
        "twice.fmu",
        &[
            ("modelDescription.xml", md.as_bytes()),
            ("modelDescriptioN.xml", b"<a/>"),
        ],
    );
    patch(&p, b"modelDescriptioN.xml", b"modelDescription.xml");
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "the entry modelDescription.xml is in the archive twice",
    );
}

#[test]
fn too_many_entries_are_refused() {
    let d = dir();
    let md = md2(VARS2);
    let names: Vec<String> = (0..20).map(|i| format!("resources/{i}")).collect();
    let mut entries: Vec<(&str, &[u8])> = vec![("modelDescription.xml", md.as_bytes())];
    entries.extend(names.iter().map(|n| (n.as_str(), &b"x"[..])));
    let p = archive(d.path(), "many.fmu", &entries);
    let limits = ImportLimits {
        max_entries: 10,
        ..ImportLimits::DEFAULT
    };
    says(
        &refusal(&p, &limits),
        &p,
        "21 entries, more than the limit of 10",
    );
}

/// An FMU of the model description `md` (and no binary).
fn fmu_of(d: &Path, md: &[u8]) -> PathBuf {
    archive(d, "md.fmu", &[("modelDescription.xml", md)])
}

#[test]
fn a_document_type_declaration_billion_laughs_is_refused() {
    let d = dir();
    let laughs = r#"<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
]>
<fmiModelDescription fmiVersion="2.0" modelName="&lol3;" guid="x"><CoSimulation modelIdentifier="M"/></fmiModelDescription>
"#;
    let p = fmu_of(d.path(), laughs.as_bytes());
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "modelDescription.xml has a document type declaration",
    );
}

#[test]
fn elements_nested_thousands_deep_are_refused() {
    let d = dir();
    let deep = format!(
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="x">{}{}</fmiModelDescription>"#,
        "<a>".repeat(5000),
        "</a>".repeat(5000)
    );
    let p = fmu_of(d.path(), deep.as_bytes());
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "nests elements more than 256 deep",
    );
}

#[test]
fn more_variables_than_the_limit_are_refused() {
    let d = dir();
    let vars: String = (0..200_001)
        .map(|i| {
            format!(r#"<ScalarVariable name="v{i}" valueReference="{i}"><Real/></ScalarVariable>"#)
        })
        .collect();
    let p = fmu_of(d.path(), md2(&vars).as_bytes());
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "more than the limit of 100000 variables",
    );
}

#[test]
fn a_model_description_larger_than_the_limit_is_refused() {
    let d = dir();
    let p = fmu_of(d.path(), md2(VARS2).as_bytes());
    let limits = ImportLimits {
        max_description_bytes: 100,
        ..ImportLimits::DEFAULT
    };
    says(
        &refusal(&p, &limits),
        &p,
        "more than the limit of 100 bytes",
    );
}

#[test]
fn a_variable_name_given_twice_is_refused() {
    let d = dir();
    let vars = VARS2.replace(r#"name="y""#, r#"name="u""#);
    let p = fmu_of(d.path(), md2(&vars).as_bytes());
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "declares the variable u twice",
    );
}

#[test]
fn an_fmi3_value_reference_given_twice_is_refused() {
    let d = dir();
    let vars = r#"    <Float64 name="u" valueReference="1" causality="input" start="0"/>
    <Float64 name="y" valueReference="1" causality="output"/>"#;
    let p = fmu_of(d.path(), md3(vars).as_bytes());
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "gives the value reference 1 to both u and y (FMI 3.0 value references are unique)",
    );
}

#[test]
fn an_fmi2_alias_of_another_type_is_refused_and_one_of_the_same_type_is_not() {
    let d = dir();
    let other = r#"    <ScalarVariable name="u" valueReference="1" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="1" causality="output"><Integer/></ScalarVariable>"#;
    let p = fmu_of(d.path(), md2(other).as_bytes());
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "gives the value reference 1 to both u and n of different types",
    );
    // An alias of the same type is the standard's: refused only for the missing binary.
    let alias = r#"    <ScalarVariable name="u" valueReference="1" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="w" valueReference="1" causality="local"><Real/></ScalarVariable>"#;
    let q = archive(
        d.path(),
        "alias.fmu",
        &[("modelDescription.xml", md2(alias).as_bytes())],
    );
    says(&refusal(&q, &ImportLimits::DEFAULT), &q, "has no binary");
}

#[test]
fn a_value_reference_out_of_range_is_refused() {
    let d = dir();
    let vars = VARS2.replace(r#"valueReference="2""#, r#"valueReference="4294967296""#);
    let p = fmu_of(d.path(), md2(&vars).as_bytes());
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "variable y: valueReference 4294967296 is not a value reference",
    );
}

#[test]
fn an_fmi_version_that_is_neither_is_refused() {
    let d = dir();
    let md = md2(VARS2).replace(r#"fmiVersion="2.0""#, r#"fmiVersion="1.0""#);
    let p = fmu_of(d.path(), md.as_bytes());
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "is an FMI 1.0 FMU: this importer runs FMI 2.0 and 3.0",
    );
}

#[test]
fn invalid_utf8_is_refused_with_its_offset() {
    let d = dir();
    let mut md = md2(VARS2).into_bytes();
    let at = md.len() - 30;
    md[at] = 0xff;
    let p = fmu_of(d.path(), &md);
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        &format!("modelDescription.xml is not UTF-8 (an invalid byte at offset {at})"),
    );
}

#[test]
fn a_utf8_byte_order_mark_is_read_past_and_a_utf16_one_refused() {
    let d = dir();
    let mut md = vec![0xef, 0xbb, 0xbf];
    md.extend(md2(VARS2).into_bytes());
    let p = fmu_of(d.path(), &md);
    // Past the description: refused for the binary this archive lacks.
    says(&refusal(&p, &ImportLimits::DEFAULT), &p, "has no binary");
    let mut utf16 = vec![0xff, 0xfe];
    utf16.extend(md2(VARS2).encode_utf16().flat_map(u16::to_le_bytes));
    let q = archive(d.path(), "utf16.fmu", &[("modelDescription.xml", &utf16)]);
    says(&refusal(&q, &ImportLimits::DEFAULT), &q, "is UTF-16");
}

/// An FMI 2.0 FMU whose binary is `binary`.
fn fmu_with_binary(d: &Path, name: &str, binary: &[u8]) -> PathBuf {
    let md = md2(VARS2);
    archive(
        d,
        name,
        &[
            ("modelDescription.xml", md.as_bytes()),
            (&binary2(), binary),
        ],
    )
}

/// A shared library of this machine that exports no FMI function: the C library this test
/// process has loaded (from /proc/self/maps).
fn a_library_without_fmi() -> Vec<u8> {
    let maps = std::fs::read_to_string("/proc/self/maps").unwrap();
    let libc = maps
        .lines()
        .filter_map(|l| l.split_whitespace().nth(5))
        .find(|p| p.contains("/libc.so") || p.contains("/libc-"))
        .expect("the C library among the mappings");
    std::fs::read(libc).unwrap()
}

#[test]
#[cfg(target_os = "linux")]
fn a_binary_that_lacks_an_fmi_function_is_refused_naming_it() {
    let d = dir();
    let p = fmu_with_binary(d.path(), "nofmi.fmu", &a_library_without_fmi());
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "the FMU does not export fmi2Instantiate",
    );
}

#[test]
#[cfg(target_os = "linux")]
fn a_truncated_binary_is_refused_before_it_is_loaded() {
    let d = dir();
    let lib = a_library_without_fmi();
    let p = fmu_with_binary(d.path(), "cut.fmu", &lib[..lib.len() / 2]);
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        &format!("{} is truncated", binary2()),
    );
}

#[test]
#[cfg(not(windows))]
fn a_binary_for_another_platform_is_refused() {
    let d = dir();
    // A PE header (Windows, x86-64) with no sections.
    let mut pe = vec![0u8; 512];
    pe[..2].copy_from_slice(b"MZ");
    pe[0x3c..0x40].copy_from_slice(&0x80u32.to_le_bytes());
    pe[0x80..0x84].copy_from_slice(b"PE\0\0");
    pe[0x84..0x86].copy_from_slice(&0x8664u16.to_le_bytes());
    let p = fmu_with_binary(d.path(), "pe.fmu", &pe);
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "is a PE (Windows) x86-64 library; this machine loads",
    );
}

#[test]
fn an_empty_binary_is_refused() {
    let d = dir();
    let p = fmu_with_binary(d.path(), "empty.fmu", b"");
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        &format!("{} is an empty file", binary2()),
    );
}

#[test]
fn a_folder_where_the_binary_should_be_is_refused() {
    let d = dir();
    let md = md2(VARS2);
    let folder = format!("{}/", binary2());
    let p = d.path().join("folder.fmu");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&p).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    zip.start_file("modelDescription.xml", options).unwrap();
    zip.write_all(md.as_bytes()).unwrap();
    zip.add_directory(folder, options).unwrap();
    zip.finish().unwrap();
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        &format!("{} is a folder", binary2()),
    );
}

/// The error of running the SSP archive `path`.
fn ssp_refusal(path: &Path) -> String {
    match ssp::run(path, &ssp::Options::default()) {
        Ok(_) => panic!("{} was run", path.display()),
        Err(e) => format!("{e:#}"),
    }
}

#[test]
fn an_ssp_that_refers_to_a_missing_resource_is_refused() {
    let d = dir();
    let ssd = ssp::system_structure("CartPole");
    // The controller's FMU is there (as any file: it is not reached), the plant's is not.
    let p = archive(
        d.path(),
        "missing.ssp",
        &[
            ("SystemStructure.ssd", ssd.as_bytes()),
            ("resources/PrnnAbc.fmu", b"x"),
        ],
    );
    let m = ssp_refusal(&p);
    says(
        &m,
        &p,
        "component plant: its source resources/CartPole.fmu is not in the archive",
    );
}

#[test]
fn an_ssp_whose_source_lies_outside_the_archive_is_refused() {
    let d = dir();
    let ssd =
        ssp::system_structure("CartPole").replacen("resources/CartPole.fmu", "../CartPole.fmu", 1);
    // A file of that name beside the archive: it must not be reached.
    std::fs::write(d.path().join("CartPole.fmu"), b"x").unwrap();
    let p = archive(
        d.path(),
        "outside.ssp",
        &[("SystemStructure.ssd", ssd.as_bytes())],
    );
    says(
        &ssp_refusal(&p),
        &p,
        "component plant: its source ../CartPole.fmu climbs out with ..",
    );
}

#[test]
fn an_ssp_that_connects_a_component_to_itself_is_refused() {
    let d = dir();
    let ssd = ssp::system_structure("CartPole");
    let i = ssd
        .find(r#"startElement="plant""#)
        .expect("a connection from the plant");
    let ssd = format!(
        "{}{}",
        &ssd[..i],
        ssd[i..].replacen(r#"startElement="plant""#, r#"startElement="controller""#, 1)
    );
    let p = archive(
        d.path(),
        "self.ssp",
        &[("SystemStructure.ssd", ssd.as_bytes())],
    );
    let m = ssp_refusal(&p);
    says(&m, &p, "connects the component controller to itself");
}

#[test]
fn an_ssp_with_a_document_type_declaration_is_refused() {
    let d = dir();
    let ssd =
        ssp::system_structure("CartPole").replacen("?>", "?><!DOCTYPE x [<!ENTITY a \"a\">]>", 1);
    let p = archive(
        d.path(),
        "dtd.ssp",
        &[("SystemStructure.ssd", ssd.as_bytes())],
    );
    says(
        &ssp_refusal(&p),
        &p,
        "SystemStructure.ssd has a document type declaration",
    );
}

#[test]
fn text_of_the_archive_that_a_refusal_quotes_stays_on_one_line() {
    let d = dir();
    // A control character and a newline inside a closing tag, which the XML parser quotes.
    let md = md2(VARS2).replace("</ModelVariables>", "</ModelVariables\n\u{13}>");
    let p = fmu_of(d.path(), md.as_bytes());
    let m = refusal(&p, &ImportLimits::DEFAULT);
    says(&m, &p, "is not well-formed XML");
    assert!(
        m.contains("\\n\\u{13}"),
        "the characters are not escaped: {m}"
    );
    // An entry name with a newline.
    let p = archive(d.path(), "name.fmu", &[("a\n/../b", b"x")]);
    says(
        &refusal(&p, &ImportLimits::DEFAULT),
        &p,
        "a\\n/../b climbs out with ..",
    );
}
