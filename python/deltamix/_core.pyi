"""Type stubs of the compiled core (crates/py). Reduced units as in deltamix.system."""

from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

def md_defaults() -> Dict[str, Any]:
    """Every default of the MD engine's configuration (Rust `MdConfig::new`); None: automatic."""

def md_auto_choices(dim: int, phi: float) -> Dict[str, Any]:
    """The automatic choices of the MD engine at (dim, phi): cells per particle, neighbour shell
    (None: cells with crossing events), the pair test of the cell scans."""

def dsmc_defaults() -> Dict[str, Any]:
    """Every default of the DSMC engine's configuration and of the run plan (Rust)."""

def collide(
    mass_1: float,
    mass_2: float,
    alpha: float,
    delta: float,
    v1: npt.NDArray[np.float64],
    v2: npt.NDArray[np.float64],
    s_hat: npt.NDArray[np.float64],
    restitute: bool = False,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Δ-model rule (eqs. 1.1–1.2) on n pairs: arrays of shape (n, d), d = 2 or 3; `s_hat` unit
    vectors from particle 1 to particle 2. Returns the post-collisional (v1', v2'), or with
    `restitute=True` the pre-collisional velocities of eqs. 1.6–1.7."""

class Dsmc:
    """DSMC of the homogeneous Enskog equation (crates/core/src/dsmc.rs; driven by deltamix.dsmc).
    Mixture arguments as in `System.core_arguments()`; velocities/temperatures in system units."""

    def __init__(
        self,
        dim: int,
        masses: List[float],
        diameters: List[float],
        fractions: List[float],
        phi: float,
        alpha: List[float],
        delta: List[float],
        chi: List[float],
        particles: int,
        seed: int,
        initial_temperatures: List[float],
        sample_interval: float,
        histogram_bins: Optional[int] = None,
        histogram_max_speed: Optional[float] = None,
        histogram_from_collisions: Optional[int] = None,
        sample_every_collisions: Optional[int] = None,
        shear_rate: float = 0.0,
    ) -> None: ...
    def shear_samples(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Sheared runs: (kinetic pressure tensor (n, d, d), cumulative collisional energy change (n,))."""
    @property
    def collisional_energy(self) -> float: ...
    def checkpoint(self, metadata: str) -> bytes:
        """The complete state, with `metadata`, as one deltamix checkpoint."""
    @staticmethod
    def restore(data: bytes) -> Tuple["Dsmc", str]:
        """(engine, metadata) from `checkpoint()`; ValueError for a damaged or inconsistent one."""
    def same_state(self, other: "Dsmc") -> bool: ...
    def config(self) -> Dict[str, Any]: ...
    def samples(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A copy of the samples not yet taken (as `take_samples()`), left in the engine."""
    def advance(self, collision_limit: int, time_limit: Optional[float] = None, chunk: int = ...) -> Tuple[str, bool]:
        """Runs (GIL released) until `collision_limit` collisions in total or `time_limit`; returns
        (stop, interrupted), stop in "collisions", "time", "stalled", "interrupted" (Ctrl-C)."""
    @property
    def collisions(self) -> int: ...
    @property
    def candidates(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def particles(self) -> int: ...
    @property
    def dim(self) -> int: ...
    @property
    def species_counts(self) -> List[int]: ...
    @property
    def density(self) -> float: ...
    @property
    def bytes_per_particle(self) -> int: ...
    def pair_collisions(self) -> npt.NDArray[np.uint64]: ...
    def take_samples(
        self,
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.uint64]]:
        """(time (n,), T_i (n, s), kurtosis (n, s), cumulative collisions per pair (n, s, s)) since the last call."""
    def velocities(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.uint32]]: ...
    def total_momentum(self) -> npt.NDArray[np.float64]: ...
    def speed_histograms(
        self,
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.uint64], npt.NDArray[np.uint64], int]: ...

class MdSimulation:
    """Event-driven MD of Δ-model disks/spheres (crates/core/src/md; driven by deltamix.md).
    Mixture arguments as in `System.core_arguments()`; times in system units; positions in
    [0, L)^d; arrays (N, d) indexed by a particle id that never changes."""

    def __init__(
        self,
        dim: int,
        masses: List[float],
        diameters: List[float],
        fractions: List[float],
        phi: float,
        alpha: List[float],
        delta: List[float],
        chi: List[float],
        particles: int,
        seed: Optional[int] = None,
        temperature: Optional[float] = None,
        sample_interval: Optional[float] = None,
        placement: Optional[str] = None,
        melt_collisions_per_particle: Optional[float] = None,
        gr_every: Optional[int] = None,
        gr_range: Optional[float] = None,
        gr_bins: Optional[int] = None,
        cells_per_particle: Optional[float] = None,
        neighbour_shell: Optional[float] = None,
    ) -> None:
        """None: the engine's default (`md_defaults()`); for `cells_per_particle` and
        `neighbour_shell` the automatic choice (`md_auto_choices(dim, phi)`); a shell of 0
        means cells with crossing events, > 0 neighbour lists of that shell."""
    def checkpoint(self, metadata: str) -> bytes:
        """The complete state (particles, clocks, calendar, RNG, accumulators, series), with
        `metadata`, as one deltamix checkpoint."""
    @staticmethod
    def restore(data: bytes) -> Tuple["MdSimulation", str]:
        """(simulation, metadata) from `checkpoint()`; ValueError for a damaged or inconsistent one."""
    def run(self, collisions: Optional[int] = None, time: Optional[float] = None) -> Tuple[int, bool]:
        """(collisions done, frozen); GIL released; KeyboardInterrupt between chunks on Ctrl-C."""
    @property
    def dim(self) -> int: ...
    @property
    def particles(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def collisions(self) -> int: ...
    @property
    def events(self) -> int: ...
    @property
    def box_length(self) -> float: ...
    @property
    def seed(self) -> int: ...
    @property
    def sample_interval(self) -> float: ...
    @property
    def placement(self) -> str: ...
    @property
    def kinetic_energy(self) -> float: ...
    def config(self) -> Dict[str, Any]: ...
    def positions(self) -> npt.NDArray[np.float64]: ...
    def velocities(self) -> npt.NDArray[np.float64]: ...
    def species(self) -> npt.NDArray[np.uint32]: ...
    def momentum(self) -> npt.NDArray[np.float64]: ...
    def pair_collisions(self) -> npt.NDArray[np.uint64]: ...
    def min_distance_ratio(self) -> Tuple[float, int, int]: ...
    def check_invariants(self) -> None: ...
    def series(self) -> Dict[str, npt.NDArray[Any]]:
        """time (n,), partial_temperatures (n, s), kurtosis (n, s), collisions (n, s, s),
        compressibility_factor (n,), structure_factor (n, s+1)."""
    def histograms(self) -> Dict[str, Any]:
        """range, bins, samples, all / approaching (types, bins) cumulative counts, snapshots."""
    def same_state(self, other: "MdSimulation") -> bool: ...
