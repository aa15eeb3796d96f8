//! PyO3 bindings of deltamix-core: translation only (numpy in, numpy out), no physics.

use pyo3::prelude::*;

mod diffusion;
mod dsmc;
mod md;
mod rule;
mod viscosity;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    rule::register(m)?;
    dsmc::register(m)?;
    md::register(m)?;
    m.add_function(wrap_pyfunction!(diffusion::diffusion_defaults, m)?)?;
    Ok(())
}
