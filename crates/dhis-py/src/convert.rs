//! Python values into study-file TOML, and studies from a path or a dict.
//!
//! A dict in the study-file layout becomes a `toml::Value`, then TOML text, then goes through
//! [`Study::parse`] like any study file, so it is validated by the same code with the same
//! messages; only the `file:line:column` of the text nobody wrote is replaced by the key or
//! table the error is in.

use std::path::{Path, PathBuf};

use dhis_study::{Study, StudyError};
use pyo3::exceptions::PyFileNotFoundError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::{type_error, value_error};

/// The name dict studies carry in place of a file path.
pub(crate) const DICT_FILE: &str = "<study dict>";

/// A Python value as TOML: dicts (string keys), lists and tuples, str, bool, int, float (and
/// anything with `__float__` or `__index__`, such as NumPy scalars). `where_` names the value in
/// errors.
pub(crate) fn to_toml(v: &Bound<'_, PyAny>, where_: &str) -> PyResult<toml::Value> {
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, v) in d.iter() {
            let Ok(k) = k.cast::<PyString>() else {
                return Err(type_error(format!("{where_}: keys must be strings, not {}", type_name(&k))));
            };
            let k = k.to_str()?.to_string();
            let inner = if where_.is_empty() { k.clone() } else { format!("{where_}.{k}") };
            if v.is_none() {
                // TOML has no null: a key given as None is left out, its default applies.
                continue;
            }
            t.insert(k, to_toml(&v, &inner)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            out.push(to_toml(&item?, &format!("{where_}[{i}]"))?);
        }
        return Ok(toml::Value::Array(out));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_string()));
    }
    if let Ok(b) = v.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if v.is_instance_of::<PyInt>() {
        return v.extract::<i64>().map(toml::Value::Integer).map_err(|_| {
            value_error(format!(
                "{where_}: {} does not fit a 64-bit integer",
                v.repr().map_or_else(|_| "?".into(), |r| r.to_string())
            ))
        });
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract::<f64>()?));
    }
    // NumPy scalars and other numbers: integer dtypes by __index__, the rest by __float__.
    if is_integer_scalar(v) {
        return Ok(toml::Value::Integer(v.call_method0("__index__")?.extract::<i64>()?));
    }
    if v.hasattr("__float__")? {
        return Ok(toml::Value::Float(v.call_method0("__float__")?.extract::<f64>()?));
    }
    if v.is_none() {
        return Err(type_error(format!("{where_}: None has no TOML form; leave the key out for its default")));
    }
    Err(type_error(format!("{where_}: a {} has no TOML form (use dict, list, str, bool, int or float)", type_name(v))))
}

/// Whether `v` is a NumPy integer scalar (`dtype.kind` of `i` or `u`).
fn is_integer_scalar(v: &Bound<'_, PyAny>) -> bool {
    v.getattr("dtype")
        .and_then(|d| d.getattr("kind"))
        .and_then(|k| k.extract::<String>())
        .is_ok_and(|k| k == "i" || k == "u")
}

/// The Python type name of `v`.
pub(crate) fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type().name().map_or_else(|_| "?".to_string(), |n| n.to_string())
}

/// TOML text of a table.
pub(crate) fn toml_text(t: &toml::Table) -> PyResult<String> {
    toml::to_string(t).map_err(|e| value_error(format!("study: {e}")))
}

/// The key or `[table]` of generated TOML `text` that line `line` (1-based) belongs to.
fn section_of(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let upto = line.min(lines.len());
    for l in lines[..upto].iter().rev() {
        let t = l.trim();
        if t.starts_with('[') {
            return Some(t.trim_matches(|c| c == '[' || c == ']').trim().to_string());
        }
    }
    let key = lines.get(line.checked_sub(1)?)?.split('=').next()?.trim().trim_matches('"');
    (!key.is_empty()).then(|| key.to_string())
}

/// The error of a study parsed from generated `text`: the message, after the key or table it
/// is about (renamed by `rename`) instead of a position in text nobody wrote.
pub(crate) fn generated_error(text: &str, e: &StudyError, rename: impl Fn(&str) -> String) -> PyErr {
    if e.file.as_os_str() != DICT_FILE {
        // An error in a file the dict points to (a points CSV) is located in that file.
        return value_error(e.to_string());
    }
    let whole_document = e.line == 1 && e.column == 1;
    match section_of(text, e.line).filter(|_| !whole_document) {
        Some(s) => value_error(format!("{}: {}", rename(&s), e.message)),
        // An error of the whole document (a missing top-level key) is about the study itself.
        None => value_error(format!("study: {}", e.message)),
    }
}

/// A study from a path (str or `os.PathLike`) or a dict in the study-file layout.
pub(crate) fn load_study(study: &Bound<'_, PyAny>) -> PyResult<Study> {
    if study.is_instance_of::<PyDict>() {
        let toml::Value::Table(t) = to_toml(study, "")? else { unreachable!("a dict becomes a table") };
        let text = toml_text(&t)?;
        return Study::parse(Path::new(DICT_FILE), &text).map_err(|e| generated_error(&text, &e, str::to_string));
    }
    let path: PathBuf = study.extract().map_err(|_| {
        type_error(format!("study: expected a path to a study file or a dict, not {}", type_name(study)))
    })?;
    if !path.is_file() {
        return Err(PyFileNotFoundError::new_err((
            2,
            format!("{}: no such study file", path.display()),
            path.display().to_string(),
        )));
    }
    Study::load(&path).map_err(|e| value_error(e.to_string()))
}
