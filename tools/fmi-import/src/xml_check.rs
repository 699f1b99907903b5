//! The checks an XML file of an archive (an FMU's modelDescription.xml, an SSP's
//! SystemStructure.ssd) passes before its parser sees it: a size limit, UTF-8 (a UTF-8 byte order
//! mark is allowed and dropped), well-formed, no document type declaration (whose entities can
//! expand without bound: "billion laughs"; FMI and SSP files have none), a nesting limit, and,
//! for a model description, a limit on the variables and value references that are unsigned
//! 32-bit numbers. Each refusal is one line naming the archive, the file and what is wrong.

use super::archive::{Archive, ImportLimits};
use anyhow::{anyhow, bail, Result};
use quick_xml::events::Event;

/// The text of the XML file `file` of `archive`, within `limits`: no larger than
/// [`ImportLimits::max_description_bytes`], then [`check_text`]. The message names the archive
/// and the file.
pub fn read_from(archive: &mut Archive<'_>, file: &str, limits: &ImportLimits) -> Result<String> {
    let bytes = archive
        .read(file, limits.max_description_bytes)
        .map_err(|why| anyhow!("{}: {why}", archive.shown()))?;
    check_text(bytes, limits).map_err(|why| anyhow!("{}: {file} {why}", archive.shown()))
}

/// The text of the XML document `bytes`, or why it is refused (a phrase that follows the file's
/// name: "is not UTF-8 ...").
pub fn check_text(bytes: Vec<u8>, limits: &ImportLimits) -> Result<String> {
    if bytes.starts_with(&[0xff, 0xfe]) || bytes.starts_with(&[0xfe, 0xff]) {
        bail!("is UTF-16 (refused: FMI and SSP files are UTF-8)");
    }
    let mut text = String::from_utf8(bytes).map_err(|e| {
        anyhow!(
            "is not UTF-8 (an invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        )
    })?;
    // A UTF-8 byte order mark is dropped in place (no copy of the document).
    if text.starts_with('\u{feff}') {
        text.drain(..'\u{feff}'.len_utf8());
    }
    scan(&text, limits)?;
    Ok(text)
}

/// Walks the document once: well-formedness, no DTD, the nesting limit, and the variables of
/// `ModelVariables` (the root's child) counted, with their value references read as `u32`.
fn scan(text: &str, limits: &ImportLimits) -> Result<()> {
    let mut reader = quick_xml::Reader::from_str(text);
    reader.config_mut().check_end_names = true;
    let mut depth = 0usize;
    // The depth of the open ModelVariables element, if one is open.
    let mut variables_at: Option<usize> = None;
    let mut variables = 0usize;
    loop {
        let position = reader.buffer_position();
        let event = reader
            .read_event()
            .map_err(|e| anyhow!("is not well-formed XML (at byte {position}): {e}"))?;
        match event {
            Event::DocType(_) => bail!(
                "has a document type declaration (<!DOCTYPE ...>): refused, since its entities can expand without bound; FMI and SSP files have none"
            ),
            Event::Start(ref e) | Event::Empty(ref e) => {
                let empty = matches!(event, Event::Empty(_));
                depth += 1;
                if depth > limits.max_depth {
                    bail!(
                        "nests elements more than {} deep (at byte {position})",
                        limits.max_depth
                    );
                }
                if variables_at == Some(depth - 1) {
                    variables += 1;
                    if variables > limits.max_variables {
                        bail!(
                            "declares more than the limit of {} variables",
                            limits.max_variables
                        );
                    }
                    check_value_reference(e)?;
                }
                if depth == 2 && e.local_name().as_ref() == b"ModelVariables" && !empty {
                    variables_at = Some(depth);
                }
                if empty {
                    depth -= 1;
                }
            }
            Event::End(_) => {
                if variables_at == Some(depth) {
                    variables_at = None;
                }
                depth = depth.saturating_sub(1);
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if depth != 0 {
        bail!("is not well-formed XML: it ends inside an element");
    }
    Ok(())
}

/// Refuses a variable whose `valueReference` is not an unsigned 32-bit number.
fn check_value_reference(e: &quick_xml::events::BytesStart<'_>) -> Result<()> {
    let attribute = |key: &[u8]| -> Option<String> {
        e.attributes()
            .flatten()
            .find(|a| a.key.as_ref() == key)
            .map(|a| String::from_utf8_lossy(&a.value).into_owned())
    };
    if let Some(vr) = attribute(b"valueReference") {
        if vr.trim().parse::<u32>().is_err() {
            let name = attribute(b"name").unwrap_or_else(|| "without a name".into());
            bail!(
                "variable {name}: valueReference {vr} is not a value reference (an unsigned 32-bit number, 0 to 4294967295)"
            );
        }
    }
    Ok(())
}
