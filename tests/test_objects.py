"""Procedural tables: parameter ranges, stable ids, mass properties from geometry."""

from __future__ import annotations

import numpy as np
import pytest

from collabot.objects import sample_table
from collabot.objects.options import TableFamily


def test_sampled_table_respects_ranges_and_id_is_stable():
    family = TableFamily()
    a = sample_table(family, np.random.default_rng(5))
    b = sample_table(family, np.random.default_rng(5))
    assert a.id == b.id and a.id.startswith("table-")
    assert family.mass_kg.low <= a.mass <= family.mass_kg.high
    top = a.parts[0]
    assert top.center[2] + top.half_size[2] == pytest.approx(a.params["height_m"])
    assert 2 * top.half_size[0] == pytest.approx(a.params["top_length_m"])
    assert sample_table(family, np.random.default_rng(6)).id != a.id


def test_mass_properties_match_the_mesh():
    table = sample_table(TableFamily(), np.random.default_rng(1))
    mesh = table.mesh()
    assert all(part.volume > 0 for part in table.parts)
    mesh.density = table.density
    assert mesh.volume * table.density == pytest.approx(table.mass, rel=1e-6)
    np.testing.assert_allclose(mesh.center_mass, table.center_of_mass, atol=1e-9)
    np.testing.assert_allclose(mesh.moment_inertia, table.inertia, rtol=1e-6, atol=1e-9)
