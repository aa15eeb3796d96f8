//! The MD engine as a Python object: construction from the flat system arguments, running in
//! chunks with the GIL released (Ctrl-C is noticed between chunks and leaves the state
//! consistent), numpy views of the state and the measurements, and checkpoints as bytes.

use deltamix_core::md::{Md, MdConfig, Placement};
use deltamix_core::mixture::Mixture;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};

/// Events per chunk between two checks for Ctrl-C (a few milliseconds of work).
const CHUNK_EVENTS: u64 = 200_000;

/// An event-driven MD simulation of a Δ-model mixture (see `deltamix_core::md`).
///
/// Arguments are those of `System.core_arguments()` plus the run parameters; times in the
/// system's unit. Positions are in `[0, L)^d`, arrays of shape `(N, d)`.
#[pyclass(module = "deltamix._core")]
pub struct MdSimulation {
    engine: Md,
}

fn placement_from(name: &str) -> PyResult<Placement> {
    match name {
        "auto" => Ok(Placement::Auto),
        "random" => Ok(Placement::Random),
        "lattice" => Ok(Placement::Lattice),
        other => Err(PyValueError::new_err(format!("placement: must be 'auto', 'random' or 'lattice', got {other:?}"))),
    }
}

fn placement_name(placement: Placement) -> &'static str {
    match placement {
        Placement::Auto => "auto",
        Placement::Random => "random",
        Placement::Lattice => "lattice",
    }
}

fn flat2<'py>(py: Python<'py>, data: Vec<f64>, columns: usize) -> Bound<'py, PyArray2<f64>> {
    let rows = if columns == 0 { 0 } else { data.len() / columns };
    Array2::from_shape_vec((rows, columns), data).expect("shape").into_pyarray(py)
}

#[pymethods]
impl MdSimulation {
    #[new]
    #[pyo3(signature = (dim, masses, diameters, fractions, phi, alpha, delta, chi, particles, seed=0, temperature=1.0,
                        sample_interval=1.0, placement="auto", melt_collisions_per_particle=50.0, gr_every=10,
                        gr_range=3.0, gr_bins=300, cells_per_particle=0.0, neighbour_shell=-1.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        dim: usize,
        masses: Vec<f64>,
        diameters: Vec<f64>,
        fractions: Vec<f64>,
        phi: f64,
        alpha: Vec<f64>,
        delta: Vec<f64>,
        chi: Vec<f64>,
        particles: usize,
        seed: u64,
        temperature: f64,
        sample_interval: f64,
        placement: &str,
        melt_collisions_per_particle: f64,
        gr_every: u64,
        gr_range: f64,
        gr_bins: usize,
        cells_per_particle: f64,
        neighbour_shell: f64,
    ) -> PyResult<Self> {
        let mixture = Mixture::new(dim, masses, diameters, fractions, phi, alpha, delta, chi)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let config = MdConfig {
            particles,
            seed,
            temperature,
            sample_interval,
            placement: placement_from(placement)?,
            melt_collisions_per_particle,
            gr_every,
            gr_range,
            gr_bins,
            cells_per_particle,
            neighbour_shell,
        };
        let engine = py.detach(|| Md::new(&mixture, config)).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(MdSimulation { engine })
    }

    /// Restores a simulation from `to_bytes()`.
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Self> {
        let engine = Md::from_bytes(data).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(MdSimulation { engine })
    }

    /// The complete state (particles, clocks, calendar, RNG, accumulators, series).
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.engine.to_bytes())
    }

    /// Runs `collisions` more collisions and/or for `time` more time units (whichever ends
    /// first; at least one must be given). Returns `(collisions_done, frozen)`; `frozen` means
    /// nothing can happen any more (all particles at rest). Raises KeyboardInterrupt on Ctrl-C
    /// after stopping cleanly between two events.
    #[pyo3(signature = (collisions=None, time=None))]
    fn run(&mut self, py: Python<'_>, collisions: Option<u64>, time: Option<f64>) -> PyResult<(u64, bool)> {
        if collisions.is_none() && time.is_none() {
            return Err(PyValueError::new_err("run: give collisions, time or both"));
        }
        if let Some(t) = time {
            if !(t.is_finite() && t >= 0.0) {
                return Err(PyValueError::new_err(format!("time: must be finite and >= 0, got {t}")));
            }
        }
        let until = time.map(|t| self.engine.time() + t).unwrap_or(f64::INFINITY);
        let target = collisions.unwrap_or(u64::MAX);
        let mut done = 0u64;
        loop {
            let engine = &mut self.engine;
            let outcome = py.detach(|| engine.run(target - done, until, CHUNK_EVENTS));
            done += outcome.collisions;
            if outcome.frozen {
                return Ok((done, true));
            }
            if outcome.oversampled {
                return Err(PyRuntimeError::new_err(format!(
                    "the time per collision grew without bound after {} collisions: sampling every {:.6} time units took over 100 \
                     samples per collision per particle (the gas cools with no steady state); give a longer sample_interval, \
                     or drive the gas (delta > 0)",
                    self.engine.collisions(),
                    self.engine.config().sample_interval
                )));
            }
            if done >= target || outcome.events < CHUNK_EVENTS {
                return Ok((done, false));
            }
            py.check_signals()?;
        }
    }

    #[getter]
    fn dim(&self) -> usize {
        self.engine.dim()
    }
    #[getter]
    fn particles(&self) -> usize {
        self.engine.particles()
    }
    #[getter]
    fn time(&self) -> f64 {
        self.engine.time()
    }
    #[getter]
    fn collisions(&self) -> u64 {
        self.engine.collisions()
    }
    #[getter]
    fn events(&self) -> u64 {
        self.engine.events()
    }
    #[getter]
    fn box_length(&self) -> f64 {
        self.engine.box_length()
    }
    #[getter]
    fn seed(&self) -> u64 {
        self.engine.config().seed
    }
    #[getter]
    fn sample_interval(&self) -> f64 {
        self.engine.config().sample_interval
    }
    #[getter]
    fn placement(&self) -> &'static str {
        placement_name(self.engine.config().placement)
    }
    #[getter]
    fn kinetic_energy(&self) -> f64 {
        self.engine.kinetic_energy()
    }

    /// Run parameters as a dict (what `new` was given besides the system).
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.engine.config();
        let d = PyDict::new(py);
        d.set_item("particles", c.particles)?;
        d.set_item("seed", c.seed)?;
        d.set_item("temperature", c.temperature)?;
        d.set_item("sample_interval", c.sample_interval)?;
        d.set_item("placement", placement_name(c.placement))?;
        d.set_item("melt_collisions_per_particle", c.melt_collisions_per_particle)?;
        d.set_item("gr_every", c.gr_every)?;
        d.set_item("gr_range", c.gr_range)?;
        d.set_item("gr_bins", c.gr_bins)?;
        d.set_item("cells_per_particle", c.cells_per_particle)?;
        d.set_item("neighbour_shell", c.neighbour_shell)?;
        Ok(d)
    }

    /// Positions at the current time, shape (N, d), in [0, L).
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        flat2(py, self.engine.positions(), self.engine.dim())
    }

    /// Velocities, shape (N, d).
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        flat2(py, self.engine.velocities(), self.engine.dim())
    }

    /// Species index of each particle, shape (N,).
    fn species<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        Array1::from_vec(self.engine.species_of()).into_pyarray(py)
    }

    /// Total momentum Σ m v, shape (d,).
    fn momentum<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_vec(self.engine.momentum()).into_pyarray(py)
    }

    /// Cumulative collisions per species pair, shape (s, s), upper triangle.
    fn pair_collisions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u64>> {
        let s = self.engine.mixture().species();
        Array2::from_shape_vec((s, s), self.engine.pair_collisions().to_vec()).expect("shape").into_pyarray(py)
    }

    /// `(min |r_ij|/σ_ij, i, j)` over all pairs now.
    fn min_distance_ratio(&self) -> (f64, usize, usize) {
        self.engine.min_distance_ratio()
    }

    /// Raises RuntimeError if an internal invariant is broken (cells, calendar, clocks).
    fn check_invariants(&self) -> PyResult<()> {
        self.engine.check_invariants().map_err(PyRuntimeError::new_err)
    }

    /// The time series: dict of numpy arrays `time` (n,), `partial_temperatures` (n, s),
    /// `kurtosis` (n, s), `collisions` (n, s, s), `compressibility_factor` (n,),
    /// `structure_factor` (n, s+1) (total then per species).
    fn series<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.engine.mixture().species();
        let series = &self.engine.measurements().series;
        let n = series.time.len();
        let d = PyDict::new(py);
        d.set_item("time", Array1::from_vec(series.time.clone()).into_pyarray(py))?;
        d.set_item("partial_temperatures", flat2(py, series.temperatures.clone(), s))?;
        d.set_item("kurtosis", flat2(py, series.kurtosis.clone(), s))?;
        let collisions: Bound<'py, PyArray3<u64>> =
            Array3::from_shape_vec((n, s, s), series.collisions.clone()).expect("shape").into_pyarray(py);
        d.set_item("collisions", collisions)?;
        d.set_item("compressibility_factor", Array1::from_vec(series.compressibility.clone()).into_pyarray(py))?;
        d.set_item("structure_factor", flat2(py, series.structure_factor.clone(), s + 1))?;
        Ok(d)
    }

    /// Pair-distance histograms: dict with `range`, `bins`, `samples` (g-samples), `all` and
    /// `approaching` (types, bins) cumulative counts, types ordered (0,0), (0,1), ..., (1,1), ...;
    /// `snapshots`: list of dicts `series_len`, `samples`, `all`, `approaching` (cumulative
    /// counts when `series_len` samples had been taken).
    fn histograms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let h = &self.engine.measurements().histograms;
        let d = PyDict::new(py);
        d.set_item("range", h.range)?;
        d.set_item("bins", h.bins)?;
        d.set_item("samples", h.samples)?;
        let table = |data: &Vec<u64>| Array2::from_shape_vec((h.types, h.bins), data.clone()).expect("shape");
        d.set_item("all", table(&h.all).into_pyarray(py))?;
        d.set_item("approaching", table(&h.approaching).into_pyarray(py))?;
        let snapshots = PyList::empty(py);
        for snap in &h.snapshots {
            let entry = PyDict::new(py);
            entry.set_item("series_len", snap.series_len)?;
            entry.set_item("samples", snap.samples)?;
            entry.set_item("all", table(&snap.all).into_pyarray(py))?;
            entry.set_item("approaching", table(&snap.approaching).into_pyarray(py))?;
            snapshots.append(entry)?;
        }
        d.set_item("snapshots", snapshots)?;
        Ok(d)
    }

    /// True if the two simulations are in exactly the same state.
    fn same_state(&self, other: &MdSimulation) -> bool {
        self.engine == other.engine
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<MdSimulation>()?;
    Ok(())
}
