//! The engine's invariants, checked from scratch (for tests and the bindings' checks), and
//! the closest pair.

use super::engine::MdEngine;
use crate::util::NONE;

impl<const D: usize> MdEngine<D> {
    /// `min over pairs of |r_ij|/σ_ij` at the current time (pairs within one cell), with the pair.
    pub fn min_distance_ratio(&self) -> (f64, usize, usize) {
        if self.shear.is_some() {
            return self.min_distance_ratio_sheared();
        }
        let positions: Vec<f64> = self
            .particles
            .iter()
            .flat_map(|p| {
                let dt = self.now - p.time;
                (0..D).map(move |k| p.pos[k] + p.vel[k] * dt)
            })
            .collect();
        let s = self.mixture.species();
        let mut best = (f64::INFINITY, 0, 0);
        let mut cells = Vec::new();
        for p in 0..self.particles.len() {
            self.grid.neighbours(&self.particles[p].coord, self.box_len, None, &mut cells);
            for (cell, _) in &cells {
                let mut q = self.grid.head[*cell as usize];
                while q != NONE {
                    let qi = q as usize;
                    if qi > p {
                        let mut r2 = 0.0;
                        for k in 0..D {
                            let mut x = positions[p * D + k] - positions[qi * D + k];
                            x -= self.box_len * (x / self.box_len).round();
                            r2 += x * x;
                        }
                        let sigma2 = self.sigma2[self.particles[p].species as usize * s + self.particles[qi].species as usize];
                        let ratio = (r2 / sigma2).sqrt();
                        if ratio < best.0 {
                            best = (ratio, self.ids[p] as usize, self.ids[qi] as usize);
                        }
                    }
                    q = self.particles[qi].next;
                }
            }
        }
        best
    }

    /// Checks the engine's invariants (cell membership, calendar keys, clocks); for tests.
    pub fn check_invariants(&self) -> Result<(), String> {
        let n = self.particles.len();
        let mut seen = vec![false; n];
        for cell in 0..self.grid.head.len() {
            let mut q = self.grid.head[cell];
            let mut prev = NONE;
            while q != NONE {
                let qi = q as usize;
                if seen[qi] {
                    return Err(format!("particle {qi} appears twice in the cell lists"));
                }
                seen[qi] = true;
                if self.grid.index(&self.particles[qi].coord) != cell {
                    return Err(format!("particle {qi} listed in cell {cell} but its coordinates say otherwise"));
                }
                if self.particles[qi].prev != prev {
                    return Err(format!("particle {qi}: broken back link"));
                }
                prev = q;
                q = self.particles[qi].next;
            }
        }
        if let Some(missing) = seen.iter().position(|s| !s) {
            return Err(format!("particle {missing} is in no cell"));
        }
        let tolerance = 1e-9 * self.grid.len;
        for p in 0..n {
            let particle = &self.particles[p];
            if particle.time > self.now {
                return Err(format!("particle {p}'s clock is ahead of the current time"));
            }
            let dt = self.now - particle.time;
            // With lists the cell holds the particle's centre, and the particle stays within
            // half a shell of it.
            let mut displacement2 = 0.0;
            for k in 0..D {
                let x = particle.pos[k] + particle.vel[k] * dt;
                let (x, in_cell) = if self.lists.enabled() { (self.lists.centre[p][k], x - self.lists.centre[p][k]) } else { (x, 0.0) };
                displacement2 += in_cell * in_cell;
                let c = self.particles[p].coord[k] as f64;
                if x < c * self.grid.len - tolerance || x > (c + 1.0) * self.grid.len + tolerance {
                    return Err(format!("particle {p} is outside its cell along axis {k}"));
                }
            }
            if self.lists.enabled() && displacement2.sqrt() > 0.5 * self.lists.shell * (1.0 + 1e-9) {
                return Err(format!("particle {p} left its neighbour-list shell"));
            }
            if self.calendar.time_of(p) != self.particles[p].prediction.key() {
                return Err(format!("particle {p}: calendar key differs from its prediction"));
            }
            if self.particles[p].prediction.key() < self.now {
                return Err(format!("particle {p}: event predicted in the past"));
            }
        }
        if self.lists.enabled() {
            self.check_lists()?;
        }
        Ok(())
    }

    /// The lists hold exactly the pairs whose spheres overlap, symmetrically (brute force).
    fn check_lists(&self) -> Result<(), String> {
        let n = self.particles.len();
        let s = self.mixture.species();
        for p in 0..n {
            for &q in self.lists.of(p) {
                if q as usize == p || !self.lists.of(q as usize).contains(&(p as u32)) {
                    return Err(format!("particle {p}: neighbour {q} not listed symmetrically"));
                }
            }
            for q in 0..n {
                if q == p {
                    continue;
                }
                let mut d2 = 0.0;
                for k in 0..D {
                    let mut x = self.lists.centre[p][k] - self.lists.centre[q][k];
                    x -= self.box_len * (x / self.box_len).round();
                    d2 += x * x;
                }
                let cutoff2 = self.lists.cutoff2[self.particles[p].species as usize * s + self.particles[q].species as usize];
                let listed = self.lists.of(p).contains(&(q as u32));
                // Pairs at the cutoff to rounding may go either way.
                if listed != (d2 < cutoff2) && (d2 - cutoff2).abs() > 1e-9 * cutoff2 {
                    return Err(format!("particles {p} and {q}: listed = {listed} with centre distance² {d2} vs cutoff² {cutoff2}"));
                }
            }
        }
        Ok(())
    }
}
