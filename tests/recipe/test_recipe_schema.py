import pytest

from augment.errors import InputError
from augment.recipe.load import apply_overrides, dump_yaml, read_yaml, validate
from augment.recipe.schema import Recipe


def test_defaults_round_trip_through_yaml(tmp_path):
    r = validate(Recipe, {"name": "q"}, "q.yaml")
    (tmp_path / "r.yaml").write_text(dump_yaml(r))
    again = validate(Recipe, read_yaml(tmp_path / "r.yaml"), "r.yaml")
    assert again == r


@pytest.mark.parametrize("data, field", [
    ({"name": "../up"}, "name"),
    ({"name": "q", "bogus": 1}, "bogus"),
    ({"name": "q", "render": {"spp": "many"}}, "render.spp"),
    ({"name": "q", "render": {"width": 0}}, "render.width"),
    ({"name": "q", "sequences": -1}, "sequences"),
    ({"name": "q", "timing": {"fps": {"dist": "uniform", "low": 0, "high": 500}}}, "timing"),
    ({"name": "q", "timing": {"duration_s": {"dist": "uniform", "low": 3, "high": 1}}}, "timing.duration_s"),
    ({"name": "q", "performance": {"source": "take"}}, "performance"),
    ({"name": "q", "head_pose": {"rotation_std_deg": [1, 2]}}, "head_pose.rotation_std_deg"),
    ({"name": "q", "output": {"images": ["jpg"]}}, "output.images"),
    ({"name": "q", "output": {"dense_landmarks": 5000}}, "output.dense_landmarks"),
])
def test_invalid_recipes_name_the_field(data, field):
    with pytest.raises(InputError) as info:
        validate(Recipe, data, "bad.yaml")
    assert "bad.yaml" in str(info.value)
    assert f"\n  {field}" in str(info.value)


def test_overrides_parse_yaml_values():
    data = apply_overrides({"name": "q"}, ["render.spp=4", "timing.fps=[24, 30]", "name=z"])
    assert data == {"name": "z", "render": {"spp": 4}, "timing": {"fps": [24, 30]}}
    with pytest.raises(InputError, match="KEY=VALUE"):
        apply_overrides({}, ["render.spp"])
    with pytest.raises(InputError, match="is a value"):
        apply_overrides({"name": "q"}, ["name.x=1"])


def test_read_yaml_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(InputError, match="bad.yaml.*line"):
        read_yaml(bad)
    (tmp_path / "list.yaml").write_text("- 1\n")
    with pytest.raises(InputError, match="mapping"):
        read_yaml(tmp_path / "list.yaml")
    with pytest.raises(InputError, match="does not exist"):
        read_yaml(tmp_path / "missing.yaml")
