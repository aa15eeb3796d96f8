//! The MD Einstein–Helfand viscosity measurement, translated: its settings in, its lags and
//! snapshots out.

use deltamix_core::md::viscosity::{channels, Viscosity, ViscosityConfig};
use numpy::ndarray::{Array1, Array2};
use numpy::IntoPyArray;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// The configuration from the bindings' optional arguments (`None` = the core's default).
pub fn config_from(every: Option<u64>, points: Option<usize>, factor: Option<usize>) -> PyResult<ViscosityConfig> {
    let d = ViscosityConfig::default();
    let config = ViscosityConfig {
        every: every.unwrap_or(d.every),
        points: points.unwrap_or(d.points),
        factor: factor.unwrap_or(d.factor),
    };
    config.validate().map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(config)
}

/// `None`, or a dict: `interval` (time per lag sample), `dim`, `every`, `lag_samples` (L), `origins` (L),
/// `msd` (L × channels: Σ ΔG², cumulative), `started_at_sample` (engine samples in the series
/// when it started), `engine_samples` (seen since), `snapshots`: list of dicts
/// `engine_samples`, `samples`, `lag_samples`, `origins`, `msd` (the same, cumulative then).
pub fn lags_dict<'py>(py: Python<'py>, viscosity: Option<&Viscosity>) -> PyResult<Option<Bound<'py, PyDict>>> {
    let Some(viscosity) = viscosity else { return Ok(None) };
    let c = channels(viscosity.dim());
    let lags = viscosity.lags();
    let msd: Vec<f64> = lags.iter().flat_map(|l| l.sums.iter().map(|s| s[0])).collect();
    let out = PyDict::new(py);
    out.set_item("interval", viscosity.interval)?;
    out.set_item("dim", viscosity.dim())?;
    out.set_item("every", viscosity.config.every)?;
    out.set_item("lag_samples", Array1::from_iter(lags.iter().map(|l| l.samples)).into_pyarray(py))?;
    out.set_item("origins", Array1::from_iter(lags.iter().map(|l| l.origins)).into_pyarray(py))?;
    out.set_item("msd", Array2::from_shape_vec((lags.len(), c), msd).expect("shape").into_pyarray(py))?;
    out.set_item("started_at_sample", viscosity.started_at_sample)?;
    out.set_item("engine_samples", viscosity.engine_samples())?;
    let snapshots = PyList::empty(py);
    for s in viscosity.snapshots() {
        let d = PyDict::new(py);
        d.set_item("engine_samples", s.engine_samples)?;
        d.set_item("samples", s.samples)?;
        d.set_item("lag_samples", Array1::from_vec(s.lag_samples.clone()).into_pyarray(py))?;
        d.set_item("origins", Array1::from_vec(s.origins.clone()).into_pyarray(py))?;
        d.set_item("msd", Array2::from_shape_vec((s.lag_samples.len(), c), s.sums.clone()).expect("shape").into_pyarray(py))?;
        snapshots.append(d)?;
    }
    out.set_item("snapshots", snapshots)?;
    Ok(Some(out))
}
