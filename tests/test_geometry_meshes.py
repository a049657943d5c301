"""Trimesh meshes of magnet, elements, beams and rail: closed, outward, placed as the layout says."""
import numpy as np
import pytest

from geometry.layout import ElementLayout, FrameLayout, GeometryError, element_layout_arrays, round_tube_section
from geometry.meshes import (
    ELEMENT_HEIGHT_M,
    beam_mesh,
    element_meshes,
    hollow_square_dims,
    magnet_mesh,
    rail_mesh,
    rail_profile,
)

F0, E0 = FrameLayout(), ElementLayout()


def closed(m):
    return m.is_watertight and m.is_winding_consistent and m.volume > 0


def test_magnet_mesh_bounds():
    m = magnet_mesh(F0)
    assert closed(m)
    L = F0.magnet_length_m
    lo, hi = m.bounds
    assert lo[0] == pytest.approx(-L / 2) and hi[0] == pytest.approx(L / 2)
    assert lo[1] == pytest.approx(-hi[1])                      # centred over the rail head
    assert lo[2] == pytest.approx(ELEMENT_HEIGHT_M)            # sits on the elements
    assert m.volume < (hi - lo).prod()                          # U section, not a full box


@pytest.mark.parametrize("n_e", [2, 5, 7])
def test_element_meshes_follow_layout(n_e):
    l_end = 0.12 if n_e > 2 else 0.5 * (F0.magnet_length_m - ElementLayout().gap_m)  # n_e = 2 covers the magnet
    el = ElementLayout(n_e=n_e, endpiece_length_m=l_end)
    ms = element_meshes(F0, el)
    ea = element_layout_arrays(F0, el)
    assert len(ms) == n_e
    for m, xi, length in zip(ms, ea.xi_m, ea.length_m):
        assert closed(m)
        lo, hi = m.bounds
        assert lo[0] == pytest.approx(xi - length / 2) and hi[0] == pytest.approx(xi + length / 2)
        assert lo[2] == pytest.approx(0.0) and hi[2] == pytest.approx(ELEMENT_HEIGHT_M)
        assert hi[1] - lo[1] > 2 * el.pole_width_m                # both poles astride the rail head
    # front first, no overlaps
    x_lo = np.array([m.bounds[0, 0] for m in ms])
    x_hi = np.array([m.bounds[1, 0] for m in ms])
    assert np.all(np.diff(x_lo) < 0) and np.all(x_lo[:-1] >= x_hi[1:] - 1e-12)


def test_beam_mesh_volume_equals_section_area():
    for sec in (F0.track_rod, F0.conn_beam, round_tube_section(0.1, 0.049)):
        m = beam_mesh(1.3, sec)
        assert closed(m)
        assert m.volume == pytest.approx(sec.A_m2 * 1.3, rel=1e-9)
        b, bi = hollow_square_dims(sec)
        assert b**2 - bi**2 == pytest.approx(sec.A_m2, rel=1e-9)        # the mesh's section area
        if bi > 0.0:   # hollow square with the section's A and I
            assert (b**4 - bi**4) / 12 == pytest.approx(sec.I_m4, rel=1e-9)
        else:          # I < A²/12 (the solid square's) is out of reach: solid square of the same area
            assert sec.I_m4 < b**4 / 12
        lo, hi = m.bounds
        assert lo[0] == pytest.approx(0.0) and hi[0] == pytest.approx(1.3)
        assert np.allclose([lo[1], lo[2]], [-b / 2, -b / 2]) and np.allclose([hi[1], hi[2]], [b / 2, b / 2])


def test_rail_mesh():
    m = rail_mesh(4.0)
    assert closed(m)
    lo, hi = m.bounds
    assert hi[2] == pytest.approx(0.0) and lo[2] == pytest.approx(-0.172)
    assert lo[0] == pytest.approx(-2.0) and hi[0] == pytest.approx(2.0)
    assert hi[1] - lo[1] == pytest.approx(0.150)               # foot width
    # UIC60 section area 76.7 cm²; the simplified profile within 15 %
    assert rail_profile().area == pytest.approx(76.7e-4, rel=0.15)
    assert m.volume == pytest.approx(rail_profile().area * 4.0, rel=1e-9)
    # head top width 72 mm at z = 0
    top = m.vertices[np.isclose(m.vertices[:, 2], 0.0)]
    assert top[:, 1].max() - top[:, 1].min() == pytest.approx(0.072)


def test_mesh_argument_validation():
    with pytest.raises(GeometryError, match="length_m"):
        rail_mesh(0.0)
    with pytest.raises(GeometryError, match="length_m"):
        beam_mesh(-1.0, F0.track_rod)
    with pytest.raises(GeometryError, match="width_m"):
        magnet_mesh(F0, width_m=0.0)
