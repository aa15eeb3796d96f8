//! Checkpoints: the complete engine state as bytes (little-endian, versioned), and back.
//!
//! Everything that influences the future or what is reported is written: the mixture and
//! configuration, particles with their clocks and cell links, neighbour lists, predictions,
//! counters (the calendar is rebuilt from the predictions' keys), time origin, event/collision counters, the random generator, the
//! accumulators and the whole time series. Restoring gives an engine equal (`==`) to the saved
//! one, so that continuing it is bit-identical to never having stopped.

use super::calendar::Calendar;
use super::engine::{huge_page_copy, Grid, MdConfig, MdEngine, Particle, Placement, Prediction};
use super::measure::{HistogramSnapshot, Measurements, PairHistograms, Series};
use super::neighbours::NeighbourLists;
use crate::error::Error;
use crate::mixture::Mixture;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Format version 2: neighbour lists (shell, centres, lists) after the particle ids.
const MAGIC: &[u8; 8] = b"DMXMD\x00\x00\x02";

#[derive(Default)]
pub(crate) struct Writer {
    pub bytes: Vec<u8>,
}

impl Writer {
    fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for &x in v {
            self.f64(x);
        }
    }
    fn u64s(&mut self, v: &[u64]) {
        self.u64(v.len() as u64);
        for &x in v {
            self.u64(x);
        }
    }
    fn u32s(&mut self, v: &[u32]) {
        self.u64(v.len() as u64);
        for &x in v {
            self.u32(x);
        }
    }
}

pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

type Read<T> = Result<T, Error>;

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Read<&'a [u8]> {
        if self.at + n > self.bytes.len() {
            return Err(Error::Checkpoint("checkpoint: truncated or corrupt (unexpected end of data)".into()));
        }
        let slice = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(slice)
    }
    fn u64(&mut self) -> Read<u64> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn u32(&mut self) -> Read<u32> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn f64(&mut self) -> Read<f64> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn len(&mut self, item: usize) -> Read<usize> {
        let n = self.u64()? as usize;
        if n.saturating_mul(item) > self.bytes.len() - self.at {
            return Err(Error::Checkpoint("checkpoint: truncated or corrupt (length out of range)".into()));
        }
        Ok(n)
    }
    fn f64s(&mut self) -> Read<Vec<f64>> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    fn u64s(&mut self) -> Read<Vec<u64>> {
        let n = self.len(8)?;
        (0..n).map(|_| self.u64()).collect()
    }
    fn u32s(&mut self) -> Read<Vec<u32>> {
        let n = self.len(4)?;
        (0..n).map(|_| self.u32()).collect()
    }
}

/// Dimension stored in a checkpoint (to choose the engine type before decoding).
pub fn checkpoint_dimension(bytes: &[u8]) -> Result<usize, Error> {
    if bytes.len() < 16 || &bytes[..8] != MAGIC {
        return Err(Error::Checkpoint("checkpoint: not a deltamix MD checkpoint (bad magic or version)".into()));
    }
    Ok(u64::from_le_bytes(bytes[8..16].try_into().unwrap()) as usize)
}

impl<const D: usize> MdEngine<D> {
    /// The complete state as bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer::default();
        w.bytes.extend_from_slice(MAGIC);
        w.u64(D as u64);
        // Mixture.
        let m = &self.mixture;
        w.f64s(&m.masses);
        w.f64s(&m.diameters);
        w.f64s(&m.fractions);
        w.f64(m.phi);
        w.f64s(&m.alpha);
        w.f64s(&m.delta);
        w.f64s(&m.chi);
        // Configuration.
        let c = &self.config;
        w.u64(c.particles as u64);
        w.u64(c.seed);
        w.f64(c.temperature);
        w.f64(c.sample_interval);
        w.u64(c.placement.code() as u64);
        w.f64(c.melt_collisions_per_particle);
        w.u64(c.gr_every);
        w.f64(c.gr_range);
        w.u64(c.gr_bins as u64);
        w.f64(c.cells_per_particle);
        w.f64(c.neighbour_shell);
        // Rules in force (elastic while melting, the system's afterwards): stored as (α, Δ).
        w.u64(self.rules.len() as u64);
        for rule in &self.rules {
            w.f64(rule.alpha);
            w.f64(rule.delta);
        }
        w.f64(self.box_len);
        // Particles.
        w.u64(self.particles.len() as u64);
        for p in &self.particles {
            for k in 0..D {
                w.f64(p.pos[k]);
            }
            for k in 0..D {
                w.f64(p.vel[k]);
            }
            w.f64(p.time);
            w.u32(p.next);
            w.u32(p.species);
        }
        w.u64s(&self.particles.iter().map(|p| p.counter).collect::<Vec<u64>>());
        for e in self.particles.iter().map(|p| &p.prediction) {
            w.f64(e.collision_time);
            w.f64(e.crossing_time);
            w.u64(e.partner_counter);
            w.u32(e.partner);
            w.u32(e.crossing);
        }
        // Grid.
        w.u64(self.grid.n as u64);
        w.f64(self.grid.len);
        w.u32s(&self.grid.head);
        w.u32s(&self.particles.iter().map(|p| p.prev).collect::<Vec<u32>>());
        for coord in self.particles.iter().map(|p| &p.coord) {
            for k in 0..D {
                w.u32(coord[k]);
            }
        }
        // Calendar.
        // The calendar is rebuilt from the predictions: its pop order is a function of the
        // keys alone.
        w.u32s(&self.ids);
        // Neighbour lists (their order decides ties, so they are stored as they are).
        let lists = &self.lists;
        w.f64(lists.shell);
        if lists.enabled() {
            w.u64(lists.capacity as u64);
            w.u64(lists.centre.len() as u64);
            for centre in &lists.centre {
                for k in 0..D {
                    w.f64(centre[k]);
                }
            }
            w.u32s(&lists.len);
            w.u32s(&lists.entries);
        }
        // Clocks and counters.
        w.f64(self.now);
        w.f64(self.origin);
        w.u64(self.events);
        w.u64(self.collisions);
        w.u64s(&self.pair_collisions);
        w.bytes.extend_from_slice(&self.rng.state());
        // Measurements.
        let me = &self.measurements;
        w.f64(me.interval);
        w.u64(me.taken);
        w.u64(me.sampling as u64);
        w.u64(me.gr_every);
        w.f64(me.energy);
        w.f64(me.energy_time);
        w.f64(me.energy_integral);
        w.f64(me.virial);
        let s = &me.series;
        w.f64s(&s.time);
        w.f64s(&s.temperatures);
        w.f64s(&s.kurtosis);
        w.u64s(&s.collisions);
        w.f64s(&s.compressibility);
        w.f64s(&s.structure_factor);
        let h = &me.histograms;
        w.f64(h.range);
        w.u64(h.bins as u64);
        w.u64(h.types as u64);
        w.u64(h.samples);
        w.u64s(&h.all);
        w.u64s(&h.approaching);
        w.u64(h.stride);
        w.u64(h.snapshots.len() as u64);
        for snap in &h.snapshots {
            w.u64(snap.series_len);
            w.u64(snap.samples);
            w.u64s(&snap.all);
            w.u64s(&snap.approaching);
        }
        w.bytes
    }

    /// Restores an engine from [`MdEngine::to_bytes`]; refuses truncated or foreign data.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, Error> {
        let dim = checkpoint_dimension(bytes)?;
        if dim != D {
            return Err(Error::Checkpoint(format!("checkpoint: holds a {dim}-dimensional state, expected {D}")));
        }
        let mut r = Reader { bytes, at: 16 };
        let masses = r.f64s()?;
        let diameters = r.f64s()?;
        let fractions = r.f64s()?;
        let phi = r.f64()?;
        let alpha = r.f64s()?;
        let delta = r.f64s()?;
        let chi = r.f64s()?;
        let mixture = Mixture::new(D, masses, diameters, fractions, phi, alpha, delta, chi)
            .map_err(|e| Error::Checkpoint(format!("checkpoint: invalid mixture: {e}")))?;
        let s = mixture.species();
        let config = MdConfig {
            particles: r.u64()? as usize,
            seed: r.u64()?,
            temperature: r.f64()?,
            sample_interval: r.f64()?,
            placement: Placement::from_code(r.u64()? as u8).ok_or_else(|| Error::Checkpoint("checkpoint: bad placement code".into()))?,
            melt_collisions_per_particle: r.f64()?,
            gr_every: r.u64()?,
            gr_range: r.f64()?,
            gr_bins: r.u64()? as usize,
            cells_per_particle: r.f64()?,
            neighbour_shell: r.f64()?,
        };
        let n_rules = r.u64()? as usize;
        if n_rules != s * s {
            return Err(Error::Checkpoint("checkpoint: rule table of the wrong size".into()));
        }
        let mut rules = Vec::with_capacity(n_rules);
        for k in 0..n_rules {
            let (alpha, delta) = (r.f64()?, r.f64()?);
            rules.push(crate::collision::PairRule::new(mixture.masses[k / s], mixture.masses[k % s], alpha, delta));
        }
        let box_len = r.f64()?;
        let n = r.len(8 * (2 * D + 2))?;
        if n != config.particles {
            return Err(Error::Checkpoint("checkpoint: particle count disagrees with the configuration".into()));
        }
        let mut particles = Vec::with_capacity(n);
        for _ in 0..n {
            let mut pos = [0.0; D];
            let mut vel = [0.0; D];
            for x in pos.iter_mut() {
                *x = r.f64()?;
            }
            for x in vel.iter_mut() {
                *x = r.f64()?;
            }
            let time = r.f64()?;
            let next = r.u32()?;
            let species = r.u32()?;
            if species as usize >= s {
                return Err(Error::Checkpoint("checkpoint: particle of an unknown species".into()));
            }
            let mut particle = Particle::new(pos, vel, species);
            particle.time = time;
            particle.next = next;
            particles.push(particle);
        }
        let counters = r.u64s()?;
        let mut predictions = Vec::with_capacity(n);
        for _ in 0..n {
            predictions.push(Prediction {
                collision_time: r.f64()?,
                crossing_time: r.f64()?,
                partner_counter: r.u64()?,
                partner: r.u32()?,
                crossing: r.u32()?,
            });
        }
        let grid_n = r.u64()? as usize;
        let grid_len = r.f64()?;
        let head = r.u32s()?;
        let prev = r.u32s()?;
        let mut coord = Vec::with_capacity(n);
        for _ in 0..n {
            let mut c = [0u32; D];
            for x in c.iter_mut() {
                *x = r.u32()?;
            }
            coord.push(c);
        }
        let ids = r.u32s()?;
        let shell = r.f64()?;
        let sigma: Vec<f64> = (0..s * s).map(|k| mixture.sigma_ij(k / s, k % s)).collect();
        let lists = if shell > 0.0 {
            let mut lists = NeighbourLists::<D>::new(0, shell, &sigma);
            lists.capacity = r.u64()? as usize;
            let count = r.len(8 * D)?;
            if count != n {
                return Err(Error::Checkpoint("checkpoint: inconsistent sizes (corrupt data)".into()));
            }
            for _ in 0..n {
                let mut c = [0.0; D];
                for x in c.iter_mut() {
                    *x = r.f64()?;
                }
                lists.centre.push(c);
            }
            lists.centre = huge_page_copy(&lists.centre);
            lists.len = huge_page_copy(&r.u32s()?);
            lists.entries = huge_page_copy(&r.u32s()?);
            let consistent = lists.len.len() == n
                && lists.entries.len() == n.saturating_mul(lists.capacity)
                && lists.len.iter().all(|&l| l as usize <= lists.capacity)
                && (0..n).all(|p| lists.of(p).iter().all(|&q| (q as usize) < n));
            if !consistent {
                return Err(Error::Checkpoint("checkpoint: inconsistent neighbour lists (corrupt data)".into()));
            }
            lists
        } else {
            NeighbourLists::none()
        };
        let now = r.f64()?;
        let origin = r.f64()?;
        let events = r.u64()?;
        let collisions = r.u64()?;
        let pair_collisions = r.u64s()?;
        let rng = Xoshiro256PlusPlus::from_seed(r.take(32)?.try_into().unwrap());
        let interval = r.f64()?;
        let taken = r.u64()?;
        let sampling = r.u64()? != 0;
        let gr_every = r.u64()?;
        let energy = r.f64()?;
        let energy_time = r.f64()?;
        let energy_integral = r.f64()?;
        let virial = r.f64()?;
        let series = Series {
            time: r.f64s()?,
            temperatures: r.f64s()?,
            kurtosis: r.f64s()?,
            collisions: r.u64s()?,
            compressibility: r.f64s()?,
            structure_factor: r.f64s()?,
        };
        let range = r.f64()?;
        let bins = r.u64()? as usize;
        let types = r.u64()? as usize;
        let samples = r.u64()?;
        let all = r.u64s()?;
        let approaching = r.u64s()?;
        let stride = r.u64()?;
        let n_snapshots = r.len(32)?;
        let mut snapshots = Vec::with_capacity(n_snapshots);
        for _ in 0..n_snapshots {
            snapshots.push(HistogramSnapshot { series_len: r.u64()?, samples: r.u64()?, all: r.u64s()?, approaching: r.u64s()? });
        }
        if r.at != bytes.len() {
            return Err(Error::Checkpoint("checkpoint: trailing data after the state".into()));
        }
        let cells = grid_n.checked_pow(D as u32).unwrap_or(usize::MAX);
        let consistent = counters.len() == n
            && head.len() == cells
            && prev.len() == n
            && ids.len() == n
            && ids.iter().all(|&id| (id as usize) < n)
            && pair_collisions.len() == s * s
            && all.len() == types * bins
            && approaching.len() == types * bins
            && types == s * (s + 1) / 2
            && coord.iter().all(|c| c.iter().all(|&x| (x as usize) < grid_n));
        if !consistent {
            return Err(Error::Checkpoint("checkpoint: inconsistent sizes (corrupt data)".into()));
        }
        let sigma2 = (0..s * s)
            .map(|k| {
                let sigma = mixture.sigma_ij(k / s, k % s);
                sigma * sigma
            })
            .collect();
        for (k, particle) in particles.iter_mut().enumerate() {
            particle.counter = counters[k];
            particle.prediction = predictions[k];
            particle.prev = prev[k];
            particle.coord = coord[k];
        }
        let calendar = Calendar::new(&predictions.iter().map(|e| e.key()).collect::<Vec<f64>>());
        let pipeline = super::engine::Pipeline::new(n, std::mem::size_of::<super::engine::Particle<D>>(), lists.enabled());
        Ok(MdEngine {
            mixture,
            config,
            rules,
            sigma2,
            box_len,
            // Backed by huge pages, as a fresh engine's arrays.
            particles: huge_page_copy(&particles),
            grid: Grid { n: grid_n, len: grid_len, head: huge_page_copy(&head) },
            calendar,
            now,
            origin,
            events,
            collisions,
            pair_collisions,
            rng,
            measurements: Measurements {
                interval,
                taken,
                sampling,
                gr_every,
                energy,
                energy_time,
                energy_integral,
                virial,
                series,
                histograms: PairHistograms { range, bins, types, samples, all, approaching, snapshots, stride },
            },
            ids,
            lists,
            scratch: super::engine::Spare(Vec::new()),
            spare: super::engine::Spare(Vec::new()),
            pipeline,
            codegen: super::engine::Codegen::detect(),
        })
    }
}
