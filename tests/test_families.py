"""Procedural furniture families, the box/cylinder parts they are made of, and their MJCF.

Contract tests run over every registered family; numerical checks compare the analytic mass
properties with the union mesh's and with what MuJoCo compiles.
"""

from __future__ import annotations

import json
import re

import mujoco
import numpy as np
import pytest

from collabot.artifacts import from_jsonable, to_jsonable
from collabot.errors import ConfigError
from collabot.objects import FAMILIES, BoxPart, CylinderPart, ObjectModel, family_ranges, sample_family, sample_table
from collabot.objects.options import TableFamily
from collabot.objects.registry import register
from collabot.planning.floor_obstacles import object_footprint
from collabot.sim.object_xml import object_mjcf

SEEDS = range(20)

# realistic totals [kg] from catalogue weights of wooden furniture
MASS_RANGE_KG = {
    "table_rect": (15.0, 60.0),
    "table_round": (15.0, 60.0),
    "table_pedestal": (15.0, 60.0),
    "table_trestle": (15.0, 60.0),
    "desk": (20.0, 65.0),
    "chair": (3.0, 12.0),
    "chair_slatted": (3.0, 12.0),
    "armchair": (5.0, 18.0),
    "bench": (8.0, 40.0),
    "stool": (2.0, 8.0),
    "shelf": (25.0, 90.0),
    "cabinet": (20.0, 80.0),
    "crate": (2.0, 15.0),
}


def _compiled(xml: str) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], centre of mass (3,) and inertia (3, 3) of body "object" as MuJoCo compiles ``xml``."""
    model = mujoco.MjModel.from_xml_string(xml)
    body = model.body("object").id
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, model.body_iquat[body])
    R = R.reshape(3, 3)
    return float(model.body_mass[body]), model.body_ipos[body].copy(), R @ np.diag(model.body_inertia[body]) @ R.T


def _without_inertial(xml: str) -> str:
    """The MJCF as it was before the explicit inertial: MuJoCo sums the geoms' densities."""
    return re.sub(r"\s*<inertial[^>]*/>", "", xml)


def test_every_family_of_the_brief_is_registered():
    assert set(FAMILIES) == set(MASS_RANGE_KG)
    for name, family in FAMILIES.items():
        assert family.name == name and {"density_kg_m3", "friction"} <= set(family.ranges)


@pytest.mark.parametrize("name", sorted(MASS_RANGE_KG))
def test_family_builds_sound_solids_of_realistic_mass(name):
    low, high = MASS_RANGE_KG[name]
    for seed in SEEDS:
        obj = sample_family(name, np.random.default_rng(seed))
        mesh = obj.mesh()
        assert mesh.is_watertight and mesh.is_volume and mesh.volume > 0, (name, seed)
        assert low <= obj.mass <= high, (name, seed, obj.mass)
        assert obj.mass == pytest.approx(obj.params["density_kg_m3"] * obj.volume)
        assert mesh.volume == pytest.approx(obj.volume, rel=0.01)  # 32-gon prisms vs true cylinders
        lower, upper = obj.bounds
        assert lower[2] == pytest.approx(0.0, abs=1e-12) and mesh.bounds[0, 2] == pytest.approx(0.0, abs=1e-3)
        np.testing.assert_allclose((lower[:2] + upper[:2]) / 2, 0.0, atol=1e-12)  # origin below footprint centre
        com = obj.center_of_mass
        assert np.all(lower < com) and np.all(com < upper)
        inertia = obj.inertia
        np.testing.assert_allclose(inertia, inertia.T, atol=1e-12)
        assert np.linalg.eigvalsh(inertia).min() > 0
        mesh.density = obj.density
        np.testing.assert_allclose(mesh.center_mass, com, atol=2e-3)
        np.testing.assert_allclose(mesh.moment_inertia, inertia, rtol=0.02, atol=0.02 * np.abs(inertia).max())
        assert obj.id == f"{name}-{obj.source.rsplit(':', 1)[1]}" and obj.source.startswith(f"procedural:{name}:")
        assert obj.category == FAMILIES[name].category
        assert all(lo <= obj.params[k] <= hi for k, (lo, hi) in FAMILIES[name].ranges.items())
        assert len({part.name for part in obj.parts}) == len(obj.parts)


@pytest.mark.parametrize("name", sorted(MASS_RANGE_KG))
def test_mass_is_realistic_over_many_seeds(name):
    low, high = MASS_RANGE_KG[name]
    masses = [sample_family(name, np.random.default_rng(seed)).mass for seed in range(100, 200)]
    assert low <= min(masses) and max(masses) <= high, (name, min(masses), max(masses))


@pytest.mark.parametrize("name", sorted(MASS_RANGE_KG))
def test_range_corners_stay_realistic(name):
    """The lightest and heaviest corners of the default ranges are still real furniture."""
    low, high = MASS_RANGE_KG[name]
    ranges = FAMILIES[name].ranges
    for corner in (0, 1):
        obj = FAMILIES[name].build({key: bounds[corner] for key, bounds in ranges.items()})
        assert low <= obj.mass <= high, (name, corner, obj.mass)


def test_ids_follow_the_parameters():
    for name in FAMILIES:
        a, b = (sample_family(name, np.random.default_rng(11)) for _ in range(2))
        assert a.id == b.id and a.params == b.params
        assert sample_family(name, np.random.default_rng(12)).id != a.id
        assert FAMILIES[name].build(dict(a.params)).id == a.id


def test_an_override_changes_only_that_parameter_of_that_family():
    default_stool = dict(FAMILIES["stool"].ranges)
    plain = sample_family("chair", np.random.default_rng(4))
    tall = sample_family("chair", np.random.default_rng(4), overrides={"seat_height_m": (0.46, 0.46)})
    assert tall.params["seat_height_m"] == 0.46
    assert {k: v for k, v in tall.params.items() if k != "seat_height_m"} == {
        k: v for k, v in plain.params.items() if k != "seat_height_m"}
    assert tall.id != plain.id
    assert dict(FAMILIES["stool"].ranges) == default_stool
    assert FAMILIES["chair"].ranges["seat_height_m"] == (0.42, 0.48)
    assert family_ranges("chair", {"seat_height_m": (0.45, 0.47)})["seat_height_m"] == (0.45, 0.47)


def test_discrete_parameters_are_rounded_in_build():
    shelf = sample_family("shelf", np.random.default_rng(0), overrides={"shelf_count": (4.2, 4.2)})
    assert sum(part.name.startswith("shelf") for part in shelf.parts) == 4
    stool = sample_family("stool", np.random.default_rng(0), overrides={"leg_count": (2.6, 2.6)})
    assert sum(part.name.startswith("leg") for part in stool.parts) == 3


@pytest.mark.parametrize(("name", "overrides", "match"), [
    ("chair", {"seat_heigth_m": (0.4, 0.5)}, r"chair\.seat_heigth_m: unknown parameter"),
    ("chair", {"seat_height_m": (0.5, 0.4)}, r"chair\.seat_height_m: range must satisfy low <= high"),
    ("stool", {"leg_count": "three"}, r"stool\.leg_count: expected a \(low, high\) pair"),
    ("sofa", None, r"family: unknown object family 'sofa'; available: armchair, bench"),
    ("chair_slatted", {"slat_count": (6, 6), "slat_width_m": (0.09, 0.09)}, r"chair_slatted\.slat_width_m: 6 slats"),
])
def test_bad_requests_raise_one_line_config_errors(name, overrides, match):
    with pytest.raises(ConfigError, match=match) as error:
        sample_family(name, np.random.default_rng(0), overrides)
    assert "\n" not in str(error.value)


def test_build_names_missing_and_unknown_parameters():
    params = dict(sample_family("bench", np.random.default_rng(0)).params)
    del params["seat_depth_m"]
    with pytest.raises(ConfigError, match=r"bench\.seat_depth_m: missing parameter"):
        FAMILIES["bench"].build(params)
    with pytest.raises(ConfigError, match=r"bench\.colour: unknown parameter"):
        FAMILIES["bench"].build({**sample_family("bench", np.random.default_rng(0)).params, "colour": 1.0})


def test_a_family_name_cannot_be_registered_twice():
    with pytest.raises(ValueError, match="'chair' is registered twice"):
        register("chair", "chair", {"density_kg_m3": (1.0, 2.0), "friction": (0.5, 0.5)})(lambda p: [])


@pytest.mark.parametrize("name", sorted(MASS_RANGE_KG))
def test_family_mjcf_compiles_with_the_model_mass_properties(name):
    obj = sample_family(name, np.random.default_rng(2))
    mass, com, inertia = _compiled(object_mjcf(obj))
    assert mass == pytest.approx(obj.mass, rel=1e-12)
    np.testing.assert_allclose(com, obj.center_of_mass, atol=1e-12)
    np.testing.assert_allclose(inertia, obj.inertia, rtol=1e-6, atol=1e-6 * np.abs(obj.inertia).max())


def test_table_mjcf_mass_and_inertia_are_what_geom_densities_gave():
    for seed in range(5):
        table = sample_table(TableFamily(), np.random.default_rng(seed))
        xml = object_mjcf(table)
        new, old = _compiled(xml), _compiled(_without_inertial(xml))
        # the old text rounded sizes to 1 µm and density to 6 decimals: ~1e-5 relative
        assert new[0] == pytest.approx(old[0], rel=1e-4)
        np.testing.assert_allclose(new[1], old[1], atol=1e-5)
        np.testing.assert_allclose(new[2], old[2], rtol=1e-4, atol=1e-4 * np.abs(old[2]).max())
        assert "quat=" not in xml and 'type="cylinder"' not in xml


def test_overlapping_geoms_no_longer_double_their_mass():
    stool = sample_family("stool", np.random.default_rng(0))  # legs and rungs are buried in each other
    assert _compiled(_without_inertial(object_mjcf(stool)))[0] > 1.005 * stool.mass
    assert _compiled(object_mjcf(stool))[0] == pytest.approx(stool.mass)


def _turn(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]), "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def test_rotated_parts_agree_with_their_meshes():
    R = _turn("z", 0.4) @ _turn("x", 0.7)
    box = BoxPart("b", np.array([0.1, -0.2, 0.5]), np.array([0.3, 0.1, 0.05]), R)
    cylinder = CylinderPart("c", np.array([0.0, 0.3, 0.4]), 0.05, 0.2, R)
    for part in (box, cylinder):
        mesh = part.mesh()
        assert mesh.is_watertight and mesh.volume == pytest.approx(part.volume, rel=0.01)
        mesh.density = 1.0
        np.testing.assert_allclose(mesh.center_mass, part.center, atol=1e-12)
        np.testing.assert_allclose(mesh.moment_inertia, part.inertia(part.volume), rtol=0.02, atol=1e-9)
        lower, upper = part.aabb
        assert np.all(mesh.bounds[0] >= lower - 1e-12) and np.all(mesh.bounds[1] <= upper + 1e-12)
        np.testing.assert_allclose(mesh.bounds, np.array([lower, upper]), atol=0.01 * part.half_extents.max())
    assert BoxPart("a", np.zeros(3), np.ones(3)).rotation.tolist() == np.eye(3).tolist()
    rod = CylinderPart.between("r", np.zeros(3), np.array([0.0, 0.0, -2.0]), 0.1)
    np.testing.assert_allclose(np.abs(rod.axis), [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(rod.center, [0, 0, -1])


def test_rotated_geoms_reach_mujoco_in_wxyz_order():
    R = _turn("y", np.pi / 2)  # cylinder axis along x
    obj = ObjectModel("rod", "test", (CylinderPart("rod", np.array([0.0, 0.0, 0.1]), 0.1, 0.5, R),), 3.0, 0.8, "test")
    model = mujoco.MjModel.from_xml_string(object_mjcf(obj))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(model.geom("rod").size[:2], [0.1, 0.5])
    np.testing.assert_allclose(data.geom("rod").xmat.reshape(3, 3), R, atol=1e-12)


def test_bad_parts_are_refused():
    with pytest.raises(ConfigError, match=r"half_size: part 'x': must be positive"):
        BoxPart("x", np.zeros(3), np.array([0.1, 0.0, 0.1]))
    with pytest.raises(ConfigError, match="rotation"):
        CylinderPart("x", np.zeros(3), 0.1, 0.1, 2 * np.eye(3))


def test_overlapping_parts_count_shared_volume_once():
    parts = (BoxPart("a", np.array([0.0, 0.0, 0.5]), np.full(3, 0.5)),
             BoxPart("b", np.array([0.5, 0.0, 0.5]), np.full(3, 0.5)))  # half of b lies inside a
    obj = ObjectModel("two", "test", parts, 1.5, 0.8, "test")
    assert obj.volume == pytest.approx(1.5) and obj.density == pytest.approx(1.0)
    one_box = ObjectModel("one", "test", (BoxPart("u", np.array([0.25, 0.0, 0.5]), np.array([0.75, 0.5, 0.5])),),
                          1.5, 0.8, "test")
    np.testing.assert_allclose(obj.center_of_mass, one_box.center_of_mass, atol=1e-12)
    np.testing.assert_allclose(obj.inertia, one_box.inertia, atol=1e-12)


def test_footprint_uses_part_bounding_boxes():
    table = sample_table(TableFamily(), np.random.default_rng(0))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = _turn("z", 0.3), [1.0, 2.0, 0.0]
    expected = [[*(T[:3, :3] @ p.center + T[:3, 3])[:2], *p.half_size[:2], 0.3] for p in table.parts]
    np.testing.assert_allclose(object_footprint(table.parts, T), expected, atol=1e-15)
    rod = CylinderPart.between("rod", np.array([-0.5, 0.0, 0.1]), np.array([0.5, 0.0, 0.1]), 0.1)
    np.testing.assert_allclose(object_footprint((rod,), np.eye(4))[0, 2:4], [0.5, 0.1], atol=1e-12)


def test_objects_round_trip_through_json_with_their_part_kinds():
    stool = sample_family("stool", np.random.default_rng(1))
    back = from_jsonable(ObjectModel, json.loads(json.dumps(to_jsonable(stool))))
    assert [type(p) for p in back.parts] == [type(p) for p in stool.parts]
    np.testing.assert_allclose(back.parts[1].rotation, stool.parts[1].rotation)
    np.testing.assert_allclose(back.inertia, stool.inertia, rtol=1e-12)
    # scene artifacts written before parts could turn have no "rotation": they read as axis-aligned
    old = to_jsonable(sample_table(TableFamily(), np.random.default_rng(0)))
    for part in old["parts"]:
        del part["rotation"]
    assert from_jsonable(ObjectModel, old).parts[0].rotation.tolist() == np.eye(3).tolist()
