//! The cubic periodic grid of cells and the geometry of the periodic box.
//!
//! Cells hold doubly linked lists of particles (heads here, links in the particle records):
//! with cell crossings a particle is in the cell of its position, with neighbour lists in the
//! cell of its list's centre.

use super::particle::Particle;
use crate::error::Error;
use crate::util::{prefetch, NONE};
use std::mem::MaybeUninit;

/// The cubic periodic grid of cells: `n^d` cells of side `len ≥ σ_max`, `n ≥ 3`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Grid<const D: usize> {
    pub n: usize,
    pub len: f64,
    /// First particle of each cell.
    pub head: Vec<u32>,
}

impl<const D: usize> Grid<D> {
    #[inline(always)]
    pub fn index(&self, coord: &[u32; D]) -> usize {
        let mut index = 0usize;
        for k in (0..D).rev() {
            index = index * self.n + coord[k] as usize;
        }
        index
    }

    /// Cell coordinates of a position in `[0, L)^d` (clamped against rounding).
    pub fn coord_of(&self, pos: &[f64; D]) -> [u32; D] {
        std::array::from_fn(|k| ((pos[k] / self.len).floor().max(0.0) as usize).min(self.n - 1) as u32)
    }

    /// Calls `visit(cell, shift)` for the `3^d` cells around `coord` (or only the layer at offset
    /// `layer = (axis, ±1)`), with the shift that brings a particle of that cell to the periodic
    /// image nearest `coord`.
    #[inline(always)]
    pub fn for_each_neighbour(&self, coord: &[u32; D], box_len: f64, layer: Option<(usize, i32)>, mut visit: impl FnMut(usize, &[f64; D])) {
        // Per axis: the (up to) three cell coordinates, pre-multiplied by the axis stride, and
        // their image shifts.
        let mut offsets = [[(0usize, 0.0f64); 3]; D];
        let mut counts = [3usize; D];
        let mut stride = 1usize;
        for k in 0..D {
            let c = coord[k] as usize;
            let below = if c == 0 { ((self.n - 1) * stride, -box_len) } else { ((c - 1) * stride, 0.0) };
            let here = (c * stride, 0.0);
            let above = if c + 1 == self.n { (0, box_len) } else { ((c + 1) * stride, 0.0) };
            match layer {
                Some((axis, dir)) if axis == k => {
                    offsets[k][0] = if dir > 0 { above } else { below };
                    counts[k] = 1;
                }
                _ => offsets[k] = [below, here, above],
            }
            stride *= self.n;
        }
        // Nested loops, axis 0 fastest (an odometer over the digits costs many more
        // instructions).
        let mut shift = [0.0; D];
        if D == 2 {
            for &(py, sy) in &offsets[1][..counts[1]] {
                shift[1] = sy;
                for &(px, sx) in &offsets[0][..counts[0]] {
                    shift[0] = sx;
                    visit(px + py, &shift);
                }
            }
        } else {
            assert!(D == 3, "cells of {D} dimensions");
            for &(pz, sz) in &offsets[2][..counts[2]] {
                shift[2] = sz;
                for &(py, sy) in &offsets[1][..counts[1]] {
                    shift[1] = sy;
                    for &(px, sx) in &offsets[0][..counts[0]] {
                        shift[0] = sx;
                        visit(pz + py + px, &shift);
                    }
                }
            }
        }
    }

    /// Calls `visit(q, particle q, shift)` for every particle of the cells of
    /// [`Grid::for_each_neighbour`], in cell order, each cell's list from its head. `INTERLEAVED`
    /// walks the lists side by side instead, one particle of each per round, asking for every
    /// next particle (and calling `ask(q)` for the caller's own data of it) a round ahead: the
    /// misses of different cells then overlap instead of queueing behind each list's
    /// unpredictable end. That pays once the state outgrows the caches and costs its
    /// bookkeeping before.
    #[inline(always)]
    pub fn walk<const INTERLEAVED: bool>(
        &self,
        particles: &[Particle<D>],
        coord: &[u32; D],
        box_len: f64,
        layer: Option<(usize, i32)>,
        mut visit: impl FnMut(u32, &Particle<D>, &[f64; D]),
        mut ask: impl FnMut(u32),
    ) {
        if !INTERLEAVED {
            // The occupied cells are gathered without a branch (whether a cell is empty is a
            // coin flip when dilute), then walked.
            let mut firsts = [MaybeUninit::<u32>::uninit(); 27];
            let mut shifts = [MaybeUninit::<[f64; D]>::uninit(); 27];
            let mut occupied = 0usize;
            self.for_each_neighbour(coord, box_len, layer, |cell, shift| {
                let q = self.head[cell];
                firsts[occupied].write(q);
                shifts[occupied].write(*shift);
                occupied += (q != NONE) as usize;
            });
            for i in 0..occupied {
                // SAFETY: the entries below `occupied` are written.
                let (mut q, shift) = unsafe { (firsts[i].assume_init(), shifts[i].assume_init()) };
                loop {
                    let particle = &particles[q as usize];
                    visit(q, particle, &shift);
                    q = particle.next;
                    if q == NONE {
                        break;
                    }
                }
            }
            return;
        }
        // At most 3^d ≤ 27 lists; left uninitialised (zeroing them is a cost a dilute run notices).
        let mut cursor = [MaybeUninit::<u32>::uninit(); 27];
        let mut shifts = [MaybeUninit::<[f64; D]>::uninit(); 27];
        let mut live = 0usize;
        self.for_each_neighbour(coord, box_len, layer, |cell, shift| {
            let q = self.head[cell];
            // Without a branch, as above (an empty cell asks for particle 0, harmlessly).
            let asked = if q == NONE { 0 } else { q };
            prefetch(&particles[asked as usize]);
            ask(asked);
            cursor[live].write(q);
            shifts[live].write(*shift);
            live += (q != NONE) as usize;
        });
        while live > 0 {
            let mut i = 0;
            while i < live {
                // SAFETY: the entries below `live` are written.
                let (q, shift) = unsafe { (cursor[i].assume_init(), shifts[i].assume_init()) };
                let particle = &particles[q as usize];
                let next = particle.next;
                visit(q, particle, &shift);
                if next == NONE {
                    live -= 1;
                    cursor[i] = cursor[live];
                    shifts[i] = shifts[live];
                } else {
                    prefetch(&particles[next as usize]);
                    ask(next);
                    cursor[i].write(next);
                    i += 1;
                }
            }
        }
    }

    /// Calls `visit(cell)` for the first cell of every row (along axis 0) of the `3^d`
    /// neighbourhood, for prefetching the heads (a row's three heads are adjacent).
    #[inline(always)]
    pub fn for_each_row_start(&self, coord: &[u32; D], mut visit: impl FnMut(usize)) {
        let n = self.n;
        let below = |c: usize| if c == 0 { n - 1 } else { c - 1 };
        let above = |c: usize| if c + 1 == n { 0 } else { c + 1 };
        let x = below(coord[0] as usize);
        if D == 2 {
            let y = coord[1] as usize;
            for yy in [below(y), y, above(y)] {
                visit(x + n * yy);
            }
        } else {
            let (y, z) = (coord[1] as usize, coord[2] as usize);
            for zz in [below(z), z, above(z)] {
                for yy in [below(y), y, above(y)] {
                    visit(x + n * (yy + n * zz));
                }
            }
        }
    }

    /// The cells of [`Grid::for_each_neighbour`] collected.
    pub fn neighbours(&self, coord: &[u32; D], box_len: f64, layer: Option<(usize, i32)>, out: &mut Vec<(u32, [f64; D])>) {
        out.clear();
        self.for_each_neighbour(coord, box_len, layer, |cell, shift| out.push((cell as u32, *shift)));
    }

    /// Cells per side for a box of side `box_len`: cells at least `cell_min` wide, at least 3
    /// per side, at most `cells_per_particle · N` in all.
    pub fn cells_per_side(box_len: f64, cell_min: f64, particles: usize, cells_per_particle: f64) -> Result<usize, Error> {
        let by_size = (box_len / (cell_min * (1.0 + 1e-9))).floor() as usize;
        let by_count = ((cells_per_particle * particles as f64).powf(1.0 / D as f64)).floor() as usize;
        let n = by_size.min(by_count.max(3));
        if n < 3 {
            return Err(Error::Invalid(format!(
                "particles: the box (side {box_len:.4} = {:.3} largest diameters) must hold at least 3 cells per side; use more particles",
                box_len / cell_min
            )));
        }
        Ok(n)
    }

    /// Puts particle `p` (its `coord` set) at the head of its cell's list.
    #[inline]
    pub fn insert(&mut self, particles: &mut [Particle<D>], p: usize) {
        let cell = self.index(&particles[p].coord);
        let first = self.head[cell];
        particles[p].next = first;
        if first != NONE {
            particles[first as usize].prev = p as u32;
        }
        particles[p].prev = NONE;
        self.head[cell] = p as u32;
    }

    /// Takes particle `p` out of its cell's list.
    #[inline]
    pub fn remove(&mut self, particles: &mut [Particle<D>], p: usize) {
        let prev = particles[p].prev;
        let next = particles[p].next;
        if prev == NONE {
            let cell = self.index(&particles[p].coord);
            self.head[cell] = next;
        } else {
            particles[prev as usize].next = next;
        }
        if next != NONE {
            particles[next as usize].prev = prev;
        }
    }
}

/// The periodic image of a coordinate difference `x` nearest to 0 (for |x| < 3L/2).
#[inline(always)]
pub(crate) fn minimum_image(x: f64, box_len: f64) -> f64 {
    if x > 0.5 * box_len {
        x - box_len
    } else if x < -0.5 * box_len {
        x + box_len
    } else {
        x
    }
}
