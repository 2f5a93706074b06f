//! Typed, read-only Python objects over a copy of a core struct (`Status`, `Estimate`): one
//! getter per attribute, each converting only its own field, and `to_dict()` for logs.

/// For a `#[pyclass]` `$ty` with `fn value(&self, py, name) -> PyResult<Bound<PyAny>>` (the
/// conversion of one attribute) and `fn summary(&self) -> String` (its `repr`), generates the
/// getters `$name`, `to_dict()` (every attribute, in the order given) and `__repr__`.
macro_rules! attributes {
    ($ty:ty; $($name:ident),* $(,)?) => {
        impl $ty {
            /// The attribute names, in the order of `to_dict`.
            const NAMES: &'static [&'static str] = &[$(stringify!($name)),*];
        }

        #[pymethods]
        impl $ty {
            $(
                #[getter]
                fn $name<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                    self.value(py, stringify!($name))
                }
            )*

            /// Every attribute in one dict (for logs and JSON).
            fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
                let d = pyo3::types::PyDict::new(py);
                for name in Self::NAMES {
                    d.set_item(name, self.value(py, name)?)?;
                }
                Ok(d)
            }

            fn __repr__(&self) -> String {
                self.summary()
            }
        }
    };
}

pub(crate) use attributes;

/// The error of an attribute name that `value` does not know (unreachable through the getters).
pub(crate) fn unknown_attribute(name: &str) -> pyo3::PyErr {
    pyo3::exceptions::PyAttributeError::new_err(name.to_string())
}
