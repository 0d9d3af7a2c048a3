"""Bad input raises a ValueError subclass carrying the library's message and field path."""

import pytest

import mixplat


def test_an_unknown_key_names_the_key_and_the_nearest_valid_one():
    with pytest.raises(mixplat.ConfigError) as err:
        mixplat.study(headway_s=1.0)
    assert isinstance(err.value, ValueError)
    assert err.value.key == "headway_s"
    assert "did you mean `controllers.acc.headway_s`?" in str(err.value)


def test_a_field_out_of_range_names_its_dotted_path():
    with pytest.raises(ValueError) as err:
        mixplat.study(controllers={"acc": {"headway_s": -1.0}})
    assert err.value.key == "controllers.acc.headway_s"
    assert "invalid `controllers.acc.headway_s` = -1: expected finite and > 0" in str(err.value)


def test_a_file_error_has_its_line_and_column(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('kind = "braking"\n[scenario]\ndeceleration = -2.0\n')
    with pytest.raises(mixplat.ConfigError) as err:
        mixplat.run(path)
    assert err.value.key == "scenario.deceleration"
    assert err.value.location == f"{path}:3:16"
    assert str(err.value).startswith(f"{path}:3:16: invalid `scenario.deceleration` = -2")


def test_a_bad_configuration_letter_names_the_vehicle():
    with pytest.raises(mixplat.MixplatError) as err:
        mixplat.Platoon("-PXG")
    assert err.value.key == "configs[0]"
    assert "unknown controller letter `X` at position 2 (V2)" in str(err.value)


def test_ring_fields_and_wrong_types():
    with pytest.raises(ValueError) as err:
        mixplat.Ring(density_per_km=-3.0)
    assert err.value.key == "density_per_km"
    with pytest.raises(ValueError) as err:
        mixplat.ring(length_m="long")
    assert err.value.key == "length_m"
    with pytest.raises(ValueError) as err:
        mixplat.study(seed=object())
    assert err.value.key == "seed"


def test_a_controller_for_v0_or_a_missing_vehicle_is_refused():
    class Law:
        def data_needs(self):
            return ["radar"]

        def desired_acceleration(self, inputs):
            return 0.0

    for vehicle in (0, 4):
        with pytest.raises(mixplat.SetupError, match=f"vehicle {vehicle}"):
            mixplat.Platoon("-PLG", laws={vehicle: Law()})


def test_a_missing_file_is_an_os_error():
    with pytest.raises(FileNotFoundError):
        mixplat.run("no/such/scenario.toml")


def test_numpy_scalars_are_numbers_of_their_kind():
    import numpy as np

    res = mixplat.study(n=np.int64(3), alphabet="PL", cruise_speed_kmh=np.float64(90.0))
    assert len(res.configs) == 4
    with pytest.raises(ValueError) as err:
        mixplat.study(n=np.float64(3.0))
    assert err.value.key == "n"
