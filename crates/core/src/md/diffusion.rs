//! The MD side of the self-diffusion measurement ([`crate::diffusion`]): switching it on, and
//! feeding it the particles at the engine's samples. The per-flight displacement updates are
//! the hook in the collision (`engine.rs`). Particles are keyed by their internal index (so that
//! a collision's update lies next to its particle's neighbours' in memory) and the records follow
//! the renumbering (the hook in `renumber_in_cell_order`); the tagged ones are chosen by
//! user-visible id.

use super::engine::MdEngine;
use crate::diffusion::{Diffusion, DiffusionConfig};
use crate::error::Result;

impl<const D: usize> MdEngine<D> {
    /// Switches the measurement on from now (displacements start at zero), replacing any
    /// earlier one. The correlator's interval is `config.every` engine sampling intervals.
    pub fn enable_diffusion(&mut self, config: DiffusionConfig) -> Result<()> {
        if self.shear.is_some() {
            return Err(crate::error::Error::Invalid(
                "diffusion: the self-diffusion measurement is not available under shear (shear_rate > 0)".into(),
            ));
        }
        let mut species = vec![0u32; self.particles.len()];
        for (particle, &id) in self.particles.iter().zip(&self.ids) {
            species[id as usize] = particle.species;
        }
        let mut diffusion =
            Diffusion::new(D, self.mixture.species(), &species, config, self.measurements.interval, self.now)?;
        // Keyed by id so far; internal index k holds id ids[k].
        diffusion.renumber(&self.ids);
        self.diffusion = Some(Box::new(diffusion));
        Ok(())
    }

    pub fn diffusion(&self) -> Option<&Diffusion> {
        self.diffusion.as_deref()
    }

    /// At an engine sample (the clock at the sample time).
    pub(super) fn sample_diffusion(&mut self) {
        let Some(diffusion) = self.diffusion.as_deref_mut() else { return };
        if !diffusion.sample_due() {
            return;
        }
        for (p, particle) in self.particles.iter().enumerate() {
            diffusion.record(p, &particle.vel, self.now);
        }
        diffusion.finish();
    }
}
