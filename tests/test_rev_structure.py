"""Void ratio inside a sub-box, against packings whose solid fraction is known analytically."""
import numpy as np
import pytest

from rev_yade.dem.structure import coordination, solid_fraction_in_box


def lattice(n, d, kind):
    """Centres of touching spheres of diameter d: simple cubic or face-centred cubic, n cells a side."""
    base = {"sc": [[0, 0, 0]], "fcc": [[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]}[kind]
    a = d if kind == "sc" else d * np.sqrt(2)
    cells = np.array(np.meshgrid(*[np.arange(-1, n + 1)] * 3, indexing="ij")).reshape(3, -1).T
    return ((cells[:, None] + np.array(base)[None]).reshape(-1, 3) * a), a


@pytest.mark.parametrize("kind,phi", [("sc", np.pi / 6), ("fcc", np.pi / (3 * np.sqrt(2)))])
def test_lattice_solid_fraction(kind, phi):
    """Simple cubic pi/6 = 0.5236, FCC pi/(3 sqrt 2) = 0.7405, in a box of whole lattice cells."""
    d = 1e-3
    x, a = lattice(4, d, kind)
    got = solid_fraction_in_box(x, np.full(len(x), d / 2), [0, 0, 0], [4 * a] * 3, points_per_axis=60)
    assert got == pytest.approx(phi, abs=2e-3)


def test_one_sphere_fraction_and_empty_box():
    d = 1.0
    got = solid_fraction_in_box(np.array([[0.5, 0.5, 0.5]]), np.array([0.5]), [0, 0, 0], [1, 1, 1], 60)
    assert got == pytest.approx(np.pi / 6, rel=3e-3)
    assert solid_fraction_in_box(np.array([[5.0, 5, 5]]), np.array([d / 2]), [0, 0, 0], [1, 1, 1], 20) == 0.0
    with pytest.raises(ValueError, match="empty box"):
        solid_fraction_in_box(np.array([[0.5, 0.5, 0.5]]), np.array([0.5]), [0, 0, 0], [1, 0, 1])


def test_polydisperse_spheres_are_each_counted_by_their_own_radius():
    """A large and a small sphere side by side (the lifted nearest-neighbour query must not let the
    large one hide the small one): (4/3) pi (R^3 + r^3) / V."""
    c = np.array([[0.3, 0.5, 0.5], [0.75, 0.5, 0.5]])
    r = np.array([0.25, 0.1])
    got = solid_fraction_in_box(c, r, [0, 0, 0], [1, 1, 1], 60)
    assert got == pytest.approx(4 / 3 * np.pi * (r ** 3).sum(), rel=5e-3)


def test_coordination_removes_rattlers_until_none_is_left():
    """A ring of 4 (each 2 contacts) with a chain 3-4-5 hanging off it: 5 has one contact, so it goes,
    then 4 has one, so it goes too; 6 has none. Left: the ring, 4 contacts on 4 spheres -> Z = 2."""
    pairs = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [3, 4], [4, 5]])
    z, rattlers = coordination(pairs, 7)
    assert z == 2.0 and rattlers == pytest.approx(3 / 7)
    z, rattlers = coordination(np.array([[0, 1], [1, 2], [2, 0], [0, 3], [1, 3], [2, 3]]), 4)  # tetrahedron
    assert z == 3.0 and rattlers == 0.0
