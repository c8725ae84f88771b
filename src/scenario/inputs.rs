//! Designs and vehicles from the library or from TOML files (docs/model.md names), where a file may
//! set only some keys on top of a named base.

use anyhow::{anyhow, bail, Context, Result};
use bumpyield_core::{HarvesterDesign, Vehicle};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::Path;
use toml::{Table, Value};

/// Largest TOML input read (a scenario, a design or a vehicle file): far above any real one.
const MAX_TOML_BYTES: u64 = 16 << 20;

/// Refuses an input that is not a regular file (a pipe would block, a device never end), or a
/// TOML input over [`MAX_TOML_BYTES`] when `toml` is set.
pub fn check_input_file(path: &Path, what: &str, toml: bool) -> Result<()> {
    let meta = std::fs::metadata(path)
        .map_err(|e| anyhow!("cannot read {what} {}: {e}", path.display()))?;
    if !meta.is_file() {
        bail!(
            "{what} {}: not a regular file (a folder, a pipe or a device)",
            path.display()
        );
    }
    if toml && meta.len() > MAX_TOML_BYTES {
        bail!(
            "{what} {}: {} bytes, more than the {} a TOML input may have",
            path.display(),
            meta.len(),
            MAX_TOML_BYTES
        );
    }
    Ok(())
}

/// A design with the name it was asked for by (library name or file path).
#[derive(Debug, Clone)]
pub struct NamedDesign {
    pub label: String,
    pub design: HarvesterDesign,
}

/// True when `arg` names a file rather than a library entry.
fn is_file(arg: &str) -> bool {
    arg.ends_with(".toml") || arg.contains('/') || arg.contains('\\')
}

/// `thesis` or `FILE.toml` with a `[design]` table.
pub fn load_design(arg: &str) -> Result<NamedDesign> {
    let design = if is_file(arg) {
        let table = read_section(Path::new(arg), "design")?;
        design_from_table(&table, arg)?
    } else {
        HarvesterDesign::named(arg)?
    };
    design.validate().with_context(|| origin(arg, "design"))?;
    Ok(NamedDesign {
        label: arg.to_string(),
        design,
    })
}

/// `class-d` or `FILE.toml` with a `[vehicle]` table.
pub fn load_vehicle(arg: &str) -> Result<Vehicle> {
    let vehicle = if is_file(arg) {
        let table = read_section(Path::new(arg), "vehicle")?;
        vehicle_from_table(&table, arg)?
    } else {
        Vehicle::named(arg)?
    };
    vehicle.validate().with_context(|| origin(arg, "vehicle"))?;
    Ok(vehicle)
}

/// How errors name an input: its file, or the library entry.
fn origin(arg: &str, what: &str) -> String {
    if is_file(arg) {
        arg.to_string()
    } else {
        format!("{what} `{arg}`")
    }
}

/// Builds a design from a `[design]` table: `base` (default `thesis`) plus the keys given.
/// `origin` names where the table came from, for errors.
pub fn design_from_table(table: &Table, origin: &str) -> Result<HarvesterDesign> {
    let base_name = base_name(table, origin)?.unwrap_or("thesis");
    let base = HarvesterDesign::named(base_name)
        .with_context(|| format!("{origin}: key `design.base`"))?;
    overlay(&base, table, "design", origin)
}

/// Builds a vehicle from a `[vehicle]` table: `base` (a library vehicle) plus the keys given;
/// without a base every key is needed.
pub fn vehicle_from_table(table: &Table, origin: &str) -> Result<Vehicle> {
    match base_name(table, origin)? {
        Some(name) => {
            let base =
                Vehicle::named(name).with_context(|| format!("{origin}: key `vehicle.base`"))?;
            let mut vehicle: Vehicle = overlay(&base, table, "vehicle", origin)?;
            if !table.contains_key("name") {
                vehicle.name = format!("{name}*");
            }
            Ok(vehicle)
        }
        None => deserialize(Value::Table(table.clone()), "vehicle", origin),
    }
}

fn base_name<'t>(table: &'t Table, origin: &str) -> Result<Option<&'t str>> {
    match table.get("base") {
        None => Ok(None),
        Some(Value::String(s)) => Ok(Some(s.as_str())),
        Some(other) => bail!(
            "{origin}: key `base` is {}, expected a library name as a string",
            other.type_str()
        ),
    }
}

/// Reads `path` and returns its `[section]` table; any other top-level key is an error.
fn read_section(path: &Path, section: &str) -> Result<Table> {
    check_input_file(path, section, true)?;
    let text = std::fs::read_to_string(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::InvalidData => {
            anyhow!(
                "{}: not a {section} TOML file (not UTF-8 text)",
                path.display()
            )
        }
        _ => anyhow!("cannot read {}: {e}", path.display()),
    })?;
    // The error names the line but never quotes it: the file may not be what it was said to
    // be, and its contents are not echoed.
    let mut doc: Table = text.parse().map_err(|e: toml::de::Error| {
        let line = e
            .span()
            .map(|span| text[..span.start.min(text.len())].matches('\n').count() + 1);
        anyhow!(
            "{}: not a {section} TOML file (line {}: {})",
            path.display(),
            line.map_or("?".into(), |l| l.to_string()),
            e.message().trim().replace('\n', "; ")
        )
    })?;
    if let Some(key) = doc.keys().find(|k| k.as_str() != section) {
        bail!(
            "{}: unknown top-level key `{key}`: expected only a [{section}] table",
            path.display()
        );
    }
    match doc.remove(section) {
        Some(Value::Table(t)) => Ok(t),
        Some(_) => bail!(
            "{}: `{section}` must be a table ([{section}])",
            path.display()
        ),
        None => bail!("{}: missing the [{section}] table", path.display()),
    }
}

/// Applies the keys of `table` (except `base`) over `base`, rejecting keys `base` does not have.
pub fn overlay<T: Serialize + DeserializeOwned>(
    base: &T,
    table: &Table,
    section: &str,
    origin: &str,
) -> Result<T> {
    let Value::Table(mut merged) =
        Value::try_from(base).context("internal: base does not serialize")?
    else {
        bail!("internal: base is not a table");
    };
    for (key, value) in table.iter().filter(|(k, _)| k.as_str() != "base") {
        let path = format!("{section}.{key}");
        match merged.get_mut(key) {
            None => bail!(
                "{origin}: unknown key `{path}`: expected one of {}",
                key_list(&merged)
            ),
            Some(slot) => merge_value(slot, value, &path, origin)?,
        }
    }
    deserialize(Value::Table(merged), section, origin)
}

/// Merges one value: tables key by key (a table with a new `kind` replaces the old one),
/// arrays of tables element by element, anything else replaced.
fn merge_value(slot: &mut Value, value: &Value, path: &str, origin: &str) -> Result<()> {
    match (slot, value) {
        (Value::Table(old), Value::Table(new)) => {
            if new.get("kind").is_some_and(|k| Some(k) != old.get("kind")) {
                *old = new.clone();
                return Ok(());
            }
            for (key, v) in new {
                let sub = format!("{path}.{key}");
                match old.get_mut(key) {
                    Some(s) => merge_value(s, v, &sub, origin)?,
                    None => bail!(
                        "{origin}: unknown key `{sub}`: expected one of {}",
                        key_list(old)
                    ),
                }
            }
            Ok(())
        }
        (Value::Array(old), Value::Array(new)) => {
            // By index: the first table overrides the first axle; tables past the base's axles
            // add axles (and must then be complete).
            for (i, v) in new.iter().enumerate() {
                match old.get_mut(i) {
                    Some(s) => merge_value(s, v, &format!("{path}[{i}]"), origin)?,
                    None => old.push(v.clone()),
                }
            }
            Ok(())
        }
        (slot, value) => {
            let same_kind = matches!(
                (&*slot, value),
                (
                    Value::Float(_) | Value::Integer(_),
                    Value::Float(_) | Value::Integer(_)
                ) | (Value::Boolean(_), Value::Boolean(_))
                    | (Value::String(_), Value::String(_))
            );
            if !same_kind {
                bail!(
                    "{origin}: key `{path}` is {}, expected {}",
                    value.type_str(),
                    expected_kind(slot)
                );
            }
            *slot = value.clone();
            Ok(())
        }
    }
}

fn expected_kind(v: &Value) -> &'static str {
    match v {
        Value::Float(_) | Value::Integer(_) => "a number",
        Value::Boolean(_) => "true or false",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
        Value::Datetime(_) => "a date",
    }
}

fn key_list(t: &Table) -> String {
    t.keys().map(String::as_str).collect::<Vec<_>>().join(", ")
}

fn deserialize<T: DeserializeOwned>(value: Value, section: &str, origin: &str) -> Result<T> {
    T::deserialize(value)
        .map_err(|e| anyhow!("{origin}: in [{section}]: {}", e.to_string().trim_end()))
}

/// Sets `key` (a docs/model.md design name, or `profile.h` and the like) to `value` in a design.
pub fn set_design_key(
    design: &HarvesterDesign,
    key: &str,
    value: Value,
) -> Result<HarvesterDesign> {
    set_design_key_for(design, key, value, &format!("--param {key}"))
}

/// As [`set_design_key`], errors starting with `origin` (the flag and key the value came from).
pub fn set_design_key_for(
    design: &HarvesterDesign,
    key: &str,
    value: Value,
    origin: &str,
) -> Result<HarvesterDesign> {
    let nested = key.rsplit('.').fold(value, |inner, part| {
        let mut t = Table::new();
        t.insert(part.to_string(), inner);
        Value::Table(t)
    });
    let Value::Table(table) = nested else {
        bail!("{origin}: not a key");
    };
    let design = overlay(design, &table, "design", origin)?;
    design.validate().with_context(|| origin.to_string())?;
    Ok(design)
}

/// The number `key` (as [`set_design_key`] names it) holds in a design, None when the design
/// has no such key or it holds something else than a number.
pub fn design_key_number(design: &HarvesterDesign, key: &str) -> Option<f64> {
    let mut value = Value::try_from(design).ok()?;
    for part in key.split('.') {
        value = value.as_table()?.get(part)?.clone();
    }
    match value {
        Value::Float(f) => Some(f),
        Value::Integer(i) => Some(i as f64),
        _ => None,
    }
}
