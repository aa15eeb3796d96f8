//! The DSMC side of the self-diffusion measurement ([`crate::diffusion`]): switching it on for
//! a bounded set of tagged particles per species, and feeding it at the engine's samples. The
//! per-flight displacement updates are the hook in the collision loop (`engine.rs`);
//! particles are keyed by their index, which DSMC never changes.
//!
//! The tagged particle's velocity autocorrelation in the homogeneous state and its running
//! integral `⟨v(0)·Δr(τ)⟩ = ∫₀^τ ⟨v(0)·v(s)⟩ds` give `D_i` of the kinetic equation itself
//! (Enskog–Lorentz for a tracer species), with no Sonine truncation.

use super::engine::DsmcEngine;
use crate::diffusion::{Diffusion, DiffusionConfig};
use crate::error::Result;

impl<const D: usize> DsmcEngine<D> {
    /// Switches the measurement on from now (displacements start at zero), replacing any
    /// earlier one; the correlator's interval is `config.every` sampling intervals.
    pub fn enable_diffusion(&mut self, config: DiffusionConfig) -> Result<()> {
        if self.shear.is_some() {
            return Err(crate::Error::Invalid(
                "diffusion: not measured in a sheared run (shear_rate > 0: the tagged particles' velocities are peculiar ones)".into(),
            ));
        }
        let mut species = vec![0u32; self.velocities.len()];
        for i in 0..self.species() {
            for key in self.range(i) {
                species[key] = i as u32;
            }
        }
        let diffusion = Diffusion::new(D, self.species(), &species, config, self.config.sample_interval, self.time)?;
        // The collision loop tells tagged particles from their species' range.
        assert!(diffusion.tags_leading_keys(), "DSMC species occupy contiguous index ranges");
        self.diffusion = Some(Box::new(diffusion));
        Ok(())
    }

    pub fn diffusion(&self) -> Option<&Diffusion> {
        self.diffusion.as_deref()
    }

    /// At an engine sample, time `at` (no collision between the last event and `at`).
    pub(super) fn sample_diffusion(&mut self, at: f64) {
        let Some(diffusion) = self.diffusion.as_deref_mut() else { return };
        if !diffusion.sample_due() {
            return;
        }
        for c in 0..diffusion.channels() {
            let key = diffusion.key_of(c);
            diffusion.record(key, &self.velocities[key], at);
        }
        diffusion.finish();
    }
}
