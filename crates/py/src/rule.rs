//! The collision rule, exposed vectorised so that Python checks (e.g. the Monte Carlo
//! quadrature of the cooling rates) use the very rule the engines use.

use deltamix_core::collision::PairRule;
use numpy::{PyArray2, PyReadonlyArray2, ToPyArray};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

fn apply<const D: usize>(
    rule: &PairRule,
    v1: &mut numpy::ndarray::Array2<f64>,
    v2: &mut numpy::ndarray::Array2<f64>,
    s_hat: &numpy::ndarray::ArrayView2<f64>,
    restitute: bool,
) {
    for row in 0..v1.nrows() {
        let mut a: [f64; D] = std::array::from_fn(|k| v1[[row, k]]);
        let mut b: [f64; D] = std::array::from_fn(|k| v2[[row, k]]);
        let s: [f64; D] = std::array::from_fn(|k| s_hat[[row, k]]);
        if restitute {
            rule.restitute(&mut a, &mut b, &s);
        } else {
            rule.collide(&mut a, &mut b, &s);
        }
        for k in 0..D {
            v1[[row, k]] = a[k];
            v2[[row, k]] = b[k];
        }
    }
}

/// Applies the Δ-model rule (eqs. 1.1–1.2) to `n` pairs at once.
///
/// `v1`, `v2`, `s_hat` have shape `(n, d)`, d = 2 or 3; `s_hat` rows are unit vectors from
/// particle 1 (mass `mass_1`) to particle 2. Returns the post-collisional `(v1', v2')`, or the
/// pre-collisional velocities of the restituting collision (eqs. 1.6–1.7) with `restitute=True`.
/// The rule is applied to every row whatever the sign of `ŝ·g`.
#[pyfunction]
#[pyo3(signature = (mass_1, mass_2, alpha, delta, v1, v2, s_hat, restitute=false))]
#[allow(clippy::too_many_arguments)]
fn collide<'py>(
    py: Python<'py>,
    mass_1: f64,
    mass_2: f64,
    alpha: f64,
    delta: f64,
    v1: PyReadonlyArray2<'py, f64>,
    v2: PyReadonlyArray2<'py, f64>,
    s_hat: PyReadonlyArray2<'py, f64>,
    restitute: bool,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
    let (v1, v2, s_hat) = (v1.as_array(), v2.as_array(), s_hat.as_array());
    if v1.shape() != v2.shape() || v1.shape() != s_hat.shape() {
        return Err(PyValueError::new_err("v1, v2 and s_hat must have the same shape (n, d)"));
    }
    let rule = PairRule::new(mass_1, mass_2, alpha, delta);
    let (mut out_1, mut out_2) = (v1.to_owned(), v2.to_owned());
    match v1.ncols() {
        2 => apply::<2>(&rule, &mut out_1, &mut out_2, &s_hat, restitute),
        3 => apply::<3>(&rule, &mut out_1, &mut out_2, &s_hat, restitute),
        d => return Err(PyValueError::new_err(format!("d must be 2 or 3, got {d}"))),
    }
    Ok((out_1.to_pyarray(py), out_2.to_pyarray(py)))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(collide, m)?)?;
    Ok(())
}
