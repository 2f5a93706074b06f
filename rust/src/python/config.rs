//! The configuration tree in and out of Python, generically through the core's schema
//! (`controller::schema`): a nested dict -> `ControllerConfig`, `ControllerConfig` -> the full
//! nested dict, and the schema itself. No key, default or range is named here.

use pyo3::prelude::*;
use pyo3::types::{PyAny, PyBool, PyDict, PyFloat, PyInt, PyString, PyTuple};

use super::config_err;
use crate::controller::schema::{self, FieldSpec, Kind, Value};
use crate::controller::ControllerConfig;
use crate::error::Error;

/// A Python value as a schema [`Value`]; a value of the wrong kind errors naming the key.
fn value_from_py(f: &FieldSpec, obj: &Bound<'_, PyAny>) -> Result<Value, Error> {
    let wrong = || Error::WrongType {
        field: f.path,
        expected: match f.kind {
            Kind::Bool => "true or false",
            Kind::Int | Kind::OptionalInt => "an integer",
            Kind::Float => "a number",
            Kind::Floats(_) => "an array of numbers",
            Kind::Choice(_) => "a string",
        },
        got: obj.repr().map_or_else(|_| "?".into(), |r| r.to_string()),
    };
    if obj.is_none() {
        return Ok(Value::None);
    }
    let number = |o: &Bound<'_, PyAny>| -> Result<f64, Error> {
        if o.is_instance_of::<PyBool>() {
            return Err(wrong());
        }
        o.extract::<f64>().map_err(|_| wrong())
    };
    match f.kind {
        Kind::Bool => obj
            .cast::<PyBool>()
            .map(|b| Value::Bool(b.is_true()))
            .map_err(|_| wrong()),
        Kind::Int | Kind::OptionalInt => {
            if obj.is_instance_of::<PyBool>() || !obj.is_instance_of::<PyInt>() {
                return Err(wrong());
            }
            obj.extract::<i64>().map(Value::Int).map_err(|_| wrong())
        }
        Kind::Float => {
            if obj.is_instance_of::<PyInt>() || obj.is_instance_of::<PyFloat>() {
                number(obj).map(Value::Float)
            } else {
                Err(wrong())
            }
        }
        Kind::Floats(_) => {
            if obj.is_instance_of::<PyString>() {
                return Err(wrong());
            }
            let mut xs = Vec::new();
            for item in obj.try_iter().map_err(|_| wrong())? {
                xs.push(number(&item.map_err(|_| wrong())?)?);
            }
            Ok(Value::Floats(xs))
        }
        Kind::Choice(_) => obj.extract::<String>().map(Value::Str).map_err(|_| wrong()),
    }
}

fn value_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Int(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(x) => PyFloat::new(py, *x).into_any(),
        Value::Str(s) => PyString::new(py, s).into_any(),
        Value::Floats(xs) => PyTuple::new(py, xs)?.into_any(),
        Value::None => py.None().into_bound(py),
    })
}

fn key_str(k: &Bound<'_, PyAny>) -> PyResult<String> {
    k.extract::<String>().map_err(|_| {
        config_err(Error::InvalidConfig {
            field: "config",
            reason: "keys must be strings",
        })
    })
}

fn apply_py(
    cfg: &mut ControllerConfig,
    section: &str,
    key: &str,
    v: &Bound<'_, PyAny>,
) -> PyResult<()> {
    let path = if section.is_empty() {
        key.to_string()
    } else {
        format!("{section}.{key}")
    };
    let f = schema::spec(&path).ok_or_else(|| config_err(schema::unknown_key(section, key)))?;
    let value = value_from_py(f, v).map_err(config_err)?;
    schema::apply(cfg, section, key, &value).map_err(config_err)
}

/// The configuration of a nested dict (tables as dicts; absent keys keep their defaults),
/// validated. Every error is a `ConfigError` naming the key.
fn config_from_py(d: Option<&Bound<'_, PyDict>>) -> PyResult<ControllerConfig> {
    let mut cfg = ControllerConfig::default();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let key = key_str(&k)?;
            if schema::SECTIONS.contains(&key.as_str()) {
                if v.is_none() {
                    continue;
                }
                let table = v.cast::<PyDict>().map_err(|_| {
                    config_err(Error::WrongType {
                        field: schema::SECTIONS
                            .iter()
                            .find(|s| **s == key)
                            .copied()
                            .unwrap_or("config"),
                        expected: "a table (dict)",
                        got: v.repr().map_or_else(|_| "?".into(), |r| r.to_string()),
                    })
                })?;
                for (k2, v2) in table.iter() {
                    apply_py(&mut cfg, &key, &key_str(&k2)?, &v2)?;
                }
            } else {
                apply_py(&mut cfg, "", &key, &v)?;
            }
        }
    }
    cfg.validate().map_err(config_err)?;
    Ok(cfg)
}

/// A core object made by `make` from the configuration of a nested dict (`config_from_py`);
/// an error of `make` is a `ConfigError` too. The constructors of every binding that takes a
/// configuration.
pub(crate) fn build_from_py<T>(
    config: Option<&Bound<'_, PyDict>>,
    make: impl FnOnce(ControllerConfig) -> crate::error::Result<T>,
) -> PyResult<T> {
    make(config_from_py(config)?).map_err(config_err)
}

/// The full nested dict of `cfg` (every key of the schema; arrays as tuples).
pub(crate) fn config_to_py<'py>(
    py: Python<'py>,
    cfg: &ControllerConfig,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for s in schema::SECTIONS {
        out.set_item(s, PyDict::new(py))?;
    }
    for f in schema::FIELDS {
        let v = value_to_py(py, &(f.get)(cfg))?;
        match f.section() {
            "" => out.set_item(f.name(), v)?,
            s => out
                .get_item(s)?
                .map_or(Ok(()), |t| t.set_item(f.name(), v))?,
        }
    }
    Ok(out)
}

/// The schema: {table ("" for the top level): {key: {kind, default, unit, doc, bounds, ...}}}.
#[pyfunction]
fn config_schema(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("", PyDict::new(py))?;
    for s in schema::SECTIONS {
        out.set_item(s, PyDict::new(py))?;
    }
    for f in schema::FIELDS {
        let e = PyDict::new(py);
        e.set_item("kind", f.kind.name())?;
        e.set_item("default", value_to_py(py, &f.default_value())?)?;
        e.set_item("unit", f.unit)?;
        e.set_item("doc", f.doc)?;
        match f.bounds {
            Some(b) => {
                e.set_item("bounds", (b.lo, b.hi))?;
                e.set_item("open", (b.lo_open, b.hi_open))?;
            }
            None => {
                e.set_item("bounds", py.None())?;
                e.set_item("open", py.None())?;
            }
        }
        match f.kind {
            Kind::Choice(names) => e.set_item("choices", PyTuple::new(py, names)?)?,
            _ => e.set_item("choices", py.None())?,
        }
        match f.kind {
            Kind::Floats(n) => e.set_item("length", n)?,
            _ => e.set_item("length", py.None())?,
        }
        if let Some(t) = out.get_item(f.section())? {
            t.set_item(f.name(), e)?;
        }
    }
    Ok(out)
}

/// The full, validated configuration of a partial nested dict (what the core will run).
#[pyfunction]
#[pyo3(signature = (config=None))]
fn normalize_config<'py>(
    py: Python<'py>,
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    config_to_py(py, &config_from_py(config)?)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(config_schema, m)?)?;
    m.add_function(wrap_pyfunction!(normalize_config, m)?)?;
    Ok(())
}
