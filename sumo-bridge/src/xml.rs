//! Streaming XML elements with their attributes and line numbers, so that a day of a large
//! network's output is read with little memory and every error names its line.

use crate::error::{BridgeError, Result};
use quick_xml::events::{BytesStart, Event};
use std::io::BufRead;
use std::path::Path;

/// One element's name and attributes.
pub struct Element {
    pub name: String,
    pub line: usize,
    attributes: Vec<(String, String)>,
}

impl Element {
    pub fn get(&self, key: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// A required attribute, or an error naming the element, the attribute and the line.
    pub fn require(&self, key: &str, file: &Path) -> Result<&str> {
        self.get(key).ok_or_else(|| {
            xml_error(
                file,
                self.line,
                format!("<{}> without the `{key}` attribute", self.name),
            )
        })
    }

    /// A numeric attribute, if present.
    pub fn number(&self, key: &str, file: &Path) -> Result<Option<f64>> {
        self.get(key)
            .map(|v| {
                v.trim().parse::<f64>().map_err(|_| {
                    xml_error(
                        file,
                        self.line,
                        format!(
                            "<{}> attribute `{key}` = \"{v}\": expected a number",
                            self.name
                        ),
                    )
                })
            })
            .transpose()
    }
}

pub fn xml_error(file: &Path, line: usize, message: impl Into<String>) -> BridgeError {
    BridgeError::Xml {
        file: file.to_path_buf(),
        line,
        message: message.into(),
    }
}

fn element(start: &BytesStart<'_>, line: usize, file: &Path) -> Result<Element> {
    let name = String::from_utf8_lossy(start.name().as_ref()).into_owned();
    let mut attributes = Vec::new();
    for attribute in start.attributes() {
        let attribute = attribute.map_err(|e| xml_error(file, line, format!("<{name}>: {e}")))?;
        let key = String::from_utf8_lossy(attribute.key.as_ref()).into_owned();
        let value = attribute
            .unescape_value()
            .map_err(|e| xml_error(file, line, format!("<{name}> `{key}`: {e}")))?;
        attributes.push((key, value.into_owned()));
    }
    Ok(Element {
        name,
        line,
        attributes,
    })
}

/// Calls `visit` for every element named in `names` (every element if `names` is empty), in
/// document order. `file` names the source in errors.
pub fn for_each_element<R: BufRead>(
    source: R,
    file: &Path,
    names: &[&str],
    visit: &mut dyn FnMut(&Element) -> Result<()>,
) -> Result<()> {
    for_each_element_and_doctype(source, file, names, visit, &mut |_, _| Ok(()))
}

/// [`for_each_element`], also calling `doctype` with the text of a `<!DOCTYPE …>` and its line.
pub fn for_each_element_and_doctype<R: BufRead>(
    source: R,
    file: &Path,
    names: &[&str],
    visit: &mut dyn FnMut(&Element) -> Result<()>,
    doctype: &mut dyn FnMut(&str, usize) -> Result<()>,
) -> Result<()> {
    let mut reader = quick_xml::Reader::from_reader(source);
    reader.config_mut().check_end_names = true;
    let mut buf = Vec::new();
    let mut line = 1;
    loop {
        let event = reader
            .read_event_into(&mut buf)
            .map_err(|e| xml_error(file, line, e.to_string()))?;
        let newlines = bytecount(&event);
        match &event {
            Event::Eof => return Ok(()),
            Event::Start(e) | Event::Empty(e)
                if names.is_empty() || names.iter().any(|n| n.as_bytes() == e.name().as_ref()) =>
            {
                visit(&element(e, line, file)?)?;
            }
            Event::DocType(t) => doctype(&String::from_utf8_lossy(t.as_ref()), line)?,
            _ => {}
        }
        line += newlines;
        buf.clear();
    }
}

fn bytecount(event: &Event<'_>) -> usize {
    let raw: &[u8] = match event {
        Event::Start(e) | Event::Empty(e) => e.as_ref(),
        Event::Text(t) => t.as_ref(),
        Event::Comment(t) => t.as_ref(),
        Event::CData(t) => t.as_ref(),
        Event::DocType(t) => t.as_ref(),
        _ => &[],
    };
    raw.iter().filter(|&&b| b == b'\n').count()
}

/// Opens `path` for streaming: a regular file only (a pipe would block, a device never end).
pub fn open(path: &Path) -> Result<std::io::BufReader<std::fs::File>> {
    let meta = std::fs::metadata(path).map_err(|source| BridgeError::Read {
        file: path.to_path_buf(),
        source,
    })?;
    if !meta.is_file() {
        return Err(BridgeError::Read {
            file: path.to_path_buf(),
            source: std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "not a regular file (a folder, a pipe or a device)",
            ),
        });
    }
    std::fs::File::open(path)
        .map(std::io::BufReader::new)
        .map_err(|source| BridgeError::Read {
            file: path.to_path_buf(),
            source,
        })
}
