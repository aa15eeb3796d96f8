"""The system description: validation, files, derived quantities."""

import json
import math

import numpy as np
import pytest

from deltamix import System, SystemError
from deltamix.system import PHI_MAX

BINARY_TOML = """
dim = 2
phi = 0.1
[[species]]
mass = 1.0
diameter = 1.0
fraction = 0.5
[[species]]
mass = 2.0
diameter = 1.0
fraction = 0.5
[collisions]
alpha = 0.7
delta = [[1.0, 1.0], [1.0, 1.0]]
"""


def binary(**changes):
    arguments = dict(masses=[1.0, 2.0], diameters=[2.0, 1.0], fractions=[0.4, 0.6], dim=2, phi=0.1,
                     alpha=[[0.9, 0.8], [0.8, 0.7]], delta=[[1.0, 0.5], [0.5, 2.0]])
    arguments.update(changes)
    return System(arguments.pop("masses"), arguments.pop("diameters"), arguments.pop("fractions"), **arguments)


def test_design_example_loads_with_its_values():
    system = System.from_toml(BINARY_TOML)
    assert system.species == 2 and system.dim == 2 and system.phi == 0.1
    np.testing.assert_array_equal(system.masses, [1.0, 2.0])
    np.testing.assert_array_equal(system.alpha, np.full((2, 2), 0.7))
    assert system.delta_scale == pytest.approx(math.sqrt(3.0), rel=1e-15)  # eq. 3.8: Δ11² + Δ22² + Δ12²


@pytest.mark.parametrize("dim", [2, 3])
def test_toml_and_json_round_trip_unchanged(tmp_path, dim):
    system = System([1.0, 3.3, 0.1], [1.0, 0.5, 2.0], [0.2, 0.3, 0.5], dim=dim, phi=0.123456789,
                    alpha=[[0.9, 0.1, 0.5], [0.1, 1.0, 0.3], [0.5, 0.3, 0.77]], delta=0.3, chi=[[1.0, 2.0, 1.5], [2.0, 1.1, 1.2], [1.5, 1.2, 3.0]])
    assert System.from_toml(system.to_toml()) == system
    assert System.from_json(system.to_json()) == system
    for name in ("s.toml", "s.json"):
        system.save(tmp_path / name)
    assert System.from_toml(tmp_path / "s.toml") == system
    assert System.from_json(tmp_path / "s.json") == system
    np.testing.assert_array_equal(System.from_toml(system.to_toml()).chi, system.chi)


def test_arrays_are_read_only():
    system = binary()
    for array in (system.masses, system.alpha, system.delta, system.chi, system.mu, system.sigma):
        with pytest.raises(ValueError):
            array[0] = 5.0


def test_derived_quantities():
    system = binary()
    assert system.mean_mass == 1.5 and system.mean_diameter == 1.5  # plain averages
    np.testing.assert_allclose(system.mu + system.mu.T, 1.0, rtol=0, atol=1e-15)
    assert system.mu[0, 1] == pytest.approx(1.0 / 3.0)
    assert system.sigma[0, 1] == 1.5
    area = np.sum(system.partial_densities * math.pi / 4 * system.diameters**2)
    assert area == pytest.approx(0.1, rel=1e-14)
    assert system.delta_scale == pytest.approx(math.sqrt(1.0 + 4.0 + 0.25))


def test_chi_monodisperse_limits_are_the_classical_equations_of_state():
    # 2D Jenkins–Mancini reduces to Henderson's (1 − 7φ/16)/(1 − φ)²; 3D BMCSL to Carnahan–Starling.
    for phi in (0.05, 0.2, 0.4):
        disks = System([1.0, 5.0], [1.0, 1.0], [0.3, 0.7], dim=2, phi=phi)
        np.testing.assert_allclose(disks.chi, (1 - 7 * phi / 16) / (1 - phi) ** 2, rtol=1e-14)
        spheres = System([1.0, 5.0], [1.0, 1.0], [0.3, 0.7], dim=3, phi=phi)
        np.testing.assert_allclose(spheres.chi, (1 - phi / 2) / (1 - phi) ** 3, rtol=1e-14)


def test_chi_of_the_paper_at_phi_0_2_is_1_43():
    system = System([1.0, 1.0], [1.0, 1.0], [0.5, 0.5], phi=0.2, alpha=0.7, delta=1.0)
    assert system.chi_model == "jenkins-mancini"
    np.testing.assert_allclose(system.chi, 1.43, atol=0.005)


def test_chi_is_one_in_the_boltzmann_limit_and_user_chi_wins():
    np.testing.assert_array_equal(binary(phi=0.0).chi, 1.0)
    np.testing.assert_array_equal(binary(dim=3, phi=0.0).chi, 1.0)
    user = binary(chi=2.5)
    assert user.chi_model == "user"
    np.testing.assert_array_equal(user.chi, 2.5)


def test_bmcsl_cross_term_is_between_the_like_terms():
    system = System([1.0, 1.0], [1.0, 3.0], [0.5, 0.5], dim=3, phi=0.3)
    chi = system.chi
    assert chi[0, 0] < chi[0, 1] < chi[1, 1]


def test_with_parameter():
    system = binary()
    assert system.with_parameter("mass_ratio", 4.0).masses.tolist() == [8.0, 2.0]
    assert system.with_parameter("diameter_ratio", 3.0).diameters.tolist() == [3.0, 1.0]
    assert system.with_parameter("x1", 0.25).fractions.tolist() == [0.25, 0.75]
    assert system.with_parameter("delta_12", 7.0).delta.tolist() == [[1.0, 7.0], [7.0, 2.0]]
    np.testing.assert_array_equal(system.with_parameter("alpha", 0.5).alpha, 0.5)
    with pytest.raises(SystemError, match="unknown parameter"):
        system.with_parameter("temperature", 1.0)


FAULTS = [
    (dict(alpha=1.2), "collisions.alpha", r"\(0, 1\]"),
    (dict(alpha=0.0), "collisions.alpha", r"\(0, 1\]"),
    (dict(alpha=-0.5), "collisions.alpha", r"\(0, 1\]"),
    (dict(delta=-1.0), "collisions.delta", ">= 0"),
    (dict(masses=[1.0, 0.0]), "species 2.mass", "> 0"),
    (dict(masses=[-1.0, 1.0]), "species 1.mass", "> 0"),
    (dict(diameters=[1.0, -2.0]), "species 2.diameter", "> 0"),
    (dict(fractions=[0.5, 0.6]), "species.fraction", "sum to 1"),
    (dict(fractions=[1.2, -0.2]), "species 2.fraction", "> 0"),
    (dict(alpha=[[0.9, 0.8], [0.7, 0.9]]), "collisions.alpha", "symmetric"),
    (dict(delta=[[1.0, 2.0], [0.0, 1.0]]), "collisions.delta", "symmetric"),
    (dict(delta=[[1.0, 2.0, 3.0], [2.0, 1.0, 3.0]]), "collisions.delta", "2×2"),
    (dict(alpha=[0.9, 0.9]), "collisions.alpha", "2×2"),
    (dict(dim=4), "dim", "2 or 3"),
    (dict(dim=1), "dim", "2 or 3"),
    (dict(phi=-0.01), "phi", r"\[0, "),
    (dict(phi=0.95), "phi", r"densest packing"),
    (dict(dim=3, phi=0.75), "phi", r"0\.740480"),
    (dict(phi=float("nan")), "phi", "finite"),
    (dict(chi=[[1.0, 0.0], [0.0, 1.0]]), "chi", "> 0"),
]


@pytest.mark.parametrize("change, field, allowed", FAULTS)
def test_every_fault_is_refused_naming_field_and_range(change, field, allowed):
    with pytest.raises(SystemError, match=allowed) as info:
        binary(**change)
    assert info.value.field == field
    assert str(info.value).startswith(field + ":")


def test_phi_max_is_the_densest_packing():
    assert PHI_MAX[2] == pytest.approx(0.9068996821171089)
    assert PHI_MAX[3] == pytest.approx(0.7404804896930609)
    System([1.0], [1.0], [1.0], dim=2, phi=0.906)  # just below: accepted


def test_fraction_tolerance_is_1e_6_and_renormalises():
    # issue 19: 0.333333 three times is accepted (the tolerance was 1e-9), renormalised to sum to 1.
    system = System([1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [0.333333] * 3)
    assert system.fractions.sum() == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(system.fractions, 1 / 3, rtol=1e-15)
    assert System.from_toml(system.to_toml()) == system  # the renormalised fractions round-trip
    System([1.0, 1.0], [1.0, 1.0], [0.5, 0.5 + 5e-10])
    with pytest.raises(SystemError, match="sum to 1.*got a sum of 1.000002"):
        System([1.0, 1.0], [1.0, 1.0], [0.5, 0.5 + 2e-6])


@pytest.mark.parametrize("text, field", [
    (BINARY_TOML.replace("[collisions]", "[collisions]\nalpah = 0.5"), "collisions.alpah"),
    (BINARY_TOML.replace("mass = 2.0", "mass = 2.0\nmas = 1.0"), "species 2.mas"),
    ("temperature = 1.0\n" + BINARY_TOML, "temperature"),
    (BINARY_TOML.replace("dim = 2", ""), "dim"),
    (BINARY_TOML.replace("mass = 2.0", ""), "species 2.mass"),
    (BINARY_TOML.replace("alpha = 0.7", 'alpha = "high"'), "collisions.alpha"),
    ("dim = 2\nspecies = [", "toml"),
])
def test_file_faults_name_the_key(text, field):
    with pytest.raises(SystemError) as info:
        System.from_toml(text)
    assert info.value.field == field


def test_single_species_is_allowed():
    system = System([2.0], [1.0], [1.0], dim=3, phi=0.2, alpha=0.8, delta=1.0)
    assert system.species == 1 and system.delta_scale == 1.0
    assert json.loads(system.to_json())["collisions"] == {"alpha": 0.8, "delta": 1.0}
