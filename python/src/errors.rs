//! The package's exceptions: the library's errors with their messages and field paths.

use mixplat::config_file::ConfigFileError;
use mixplat::SetupError as LibSetupError;
use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    mixplat,
    MixplatError,
    PyValueError,
    "Input the simulator rejects. `key` is the dotted path of the offending field \
     (e.g. `controllers.acc.headway_s`), or None when the input as a whole is wrong."
);
create_exception!(
    mixplat,
    ConfigError,
    MixplatError,
    "A scenario (a TOML file or its dict) rejected by the loader, with the same message as \
     `mixplat validate`; `location` is `file:line:column` (a file) or `<dict>`."
);
create_exception!(
    mixplat,
    SetupError,
    MixplatError,
    "A set-up that cannot run (a field out of range, a bad configuration string, a \
     controller given for V0 …)."
);
create_exception!(
    mixplat,
    RunError,
    PyRuntimeError,
    "A run that could not complete: a control law returned a non-finite acceleration, or \
     the outputs could not be written."
);

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("MixplatError", py.get_type::<MixplatError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("SetupError", py.get_type::<SetupError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    Ok(())
}

/// An exception instance of class `E` with `key` (and `location`) set.
fn with_attributes<E: pyo3::PyTypeInfo>(
    message: String,
    key: Option<String>,
    location: Option<String>,
) -> PyErr {
    Python::attach(|py| {
        let err = PyErr::from_type(py.get_type::<E>(), message);
        let value = err.value(py);
        // setting attributes on a fresh exception instance cannot fail
        let _ = value.setattr("key", key);
        if let Some(location) = location {
            let _ = value.setattr("location", location);
        }
        err
    })
}

/// A loader error: the message as the command line prints it, the key it names.
pub fn config_error(e: &ConfigFileError) -> PyErr {
    // several problems of one file: the first one's key and place, every message
    let first = e.all().first().unwrap_or(e);
    let (key, at) = match first {
        ConfigFileError::UnknownKey { key, at, .. }
        | ConfigFileError::InvalidValue { key, at, .. }
        | ConfigFileError::OutOfRange { key, at, .. }
        | ConfigFileError::Ring { key, at, .. }
        | ConfigFileError::Param { key, at, .. } => (Some(key.clone()), Some(at)),
        ConfigFileError::Syntax { at, .. }
        | ConfigFileError::MissingKind { at }
        | ConfigFileError::NotYetSupported { at, .. } => (None, Some(at)),
        ConfigFileError::Campaign { at, .. } => (None, Some(at)),
        ConfigFileError::Read { source, .. } => {
            return if source.kind() == std::io::ErrorKind::NotFound {
                PyFileNotFoundError::new_err(e.to_string())
            } else {
                PyOSError::new_err(e.to_string())
            };
        }
        _ => (None, None),
    };
    with_attributes::<ConfigError>(e.to_string(), key, at.map(ToString::to_string))
}

/// A set-up error: its message, and the field path when a field is out of range.
pub fn setup_error(e: &LibSetupError) -> PyErr {
    let key = match e {
        LibSetupError::Field(f) => Some(f.path.to_string()),
        LibSetupError::OffsetCount { .. } => Some("comm.offsets".to_owned()),
        _ => None,
    };
    with_attributes::<SetupError>(e.to_string(), key, None)
}

/// Any other library error of a run (I/O, a failed law): a [`RunError`].
pub fn run_error(e: &dyn std::error::Error) -> PyErr {
    let mut message = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let text = s.to_string();
        if !message.contains(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
        source = s.source();
    }
    RunError::new_err(message)
}

/// A plain invalid argument of the binding itself (not of the library's schema).
pub fn invalid(key: &str, message: String) -> PyErr {
    with_attributes::<SetupError>(message, Some(key.to_owned()), None)
}
