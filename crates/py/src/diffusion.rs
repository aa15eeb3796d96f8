//! The self-diffusion measurement of both engines, translated: its settings in, its lags out.

use deltamix_core::diffusion::{Diffusion, DiffusionConfig, DEFAULT_BLOCKS, DEFAULT_FACTOR, DEFAULT_POINTS};
use numpy::ndarray::{Array1, Array3};
use numpy::IntoPyArray;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The keyword arguments of both engines' `enable_diffusion(**options)`, the one place they are
/// listed: each optional, `None` (or absent) takes the core's default (`tracers_per_species`:
/// all particles).
pub const OPTIONS: [&str; 5] = ["every", "points", "factor", "tracers_per_species", "blocks"];

/// The configuration from `enable_diffusion`'s keyword arguments ([`OPTIONS`]); a name not in
/// the list, a value that is not a non-negative integer, or a configuration the core refuses:
/// ValueError naming the field.
pub fn config_from(options: Option<&Bound<'_, PyDict>>) -> PyResult<DiffusionConfig> {
    let mut given: [Option<u64>; 5] = [None; 5];
    if let Some(options) = options {
        for (key, value) in options.iter() {
            let key: String = key.extract()?;
            let Some(at) = OPTIONS.iter().position(|&name| name == key) else {
                return Err(PyValueError::new_err(format!(
                    "enable_diffusion: unknown option {key:?} (allowed: {})",
                    OPTIONS.join(", ")
                )));
            };
            if !value.is_none() {
                given[at] = Some(value.extract::<u64>().map_err(|_| {
                    PyValueError::new_err(format!("diffusion {key}: must be a non-negative integer, got {value}"))
                })?);
            }
        }
    }
    let d = DiffusionConfig::default();
    let size = |v: Option<u64>, default: usize| v.map_or(default, |v| usize::try_from(v).unwrap_or(usize::MAX));
    let config = DiffusionConfig {
        every: given[0].unwrap_or(d.every),
        points: size(given[1], d.points),
        factor: size(given[2], d.factor),
        tracers_per_species: size(given[3], d.tracers_per_species),
        blocks: size(given[4], d.blocks),
    };
    config.validate().map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(config)
}

/// `None`, or a dict: `interval` (time per lag sample), `lag_samples` (L), `origins` (L),
/// `sums` (L × groups × 3: Σ|Δr|², Σ v(0)·v(τ), Σ v(0)·Δr(τ)), `group_sizes` (groups,
/// species-major), `blocks`, `tagged` (per species), `bytes`.
pub fn lags_dict<'py>(py: Python<'py>, diffusion: Option<&Diffusion>) -> PyResult<Option<Bound<'py, PyDict>>> {
    let Some(diffusion) = diffusion else { return Ok(None) };
    let lags = diffusion.lags();
    let groups = diffusion.group_sizes().len();
    let mut sums = Vec::with_capacity(lags.len() * groups * 3);
    for lag in &lags {
        for g in &lag.sums {
            sums.extend_from_slice(g);
        }
    }
    let out = PyDict::new(py);
    out.set_item("interval", diffusion.interval)?;
    out.set_item("lag_samples", Array1::from_iter(lags.iter().map(|l| l.samples)).into_pyarray(py))?;
    out.set_item("origins", Array1::from_iter(lags.iter().map(|l| l.origins)).into_pyarray(py))?;
    out.set_item("sums", Array3::from_shape_vec((lags.len(), groups, 3), sums).expect("shape").into_pyarray(py))?;
    out.set_item("group_sizes", Array1::from_vec(diffusion.group_sizes()).into_pyarray(py))?;
    out.set_item("blocks", diffusion.config.blocks)?;
    out.set_item("every", diffusion.config.every)?;
    out.set_item("points", diffusion.config.points)?;
    out.set_item("factor", diffusion.config.factor)?;
    out.set_item("tagged", diffusion.tagged())?;
    out.set_item("bytes", diffusion.bytes())?;
    Ok(Some(out))
}

/// The correlator's defaults (`points`, `factor`, `blocks`), the one place they live.
#[pyfunction]
pub fn diffusion_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("points", DEFAULT_POINTS)?;
    d.set_item("factor", DEFAULT_FACTOR)?;
    d.set_item("blocks", DEFAULT_BLOCKS)?;
    Ok(d)
}
