"""Fields and scenario sets: NumPy round trips, views without copies, the file formats."""

import numpy as np
import pytest

import tidepool


def test_a_field_round_trips_through_numpy_with_row_zero_the_south_edge():
    values = np.random.default_rng(0).uniform(0, 20, size=(5, 7))
    f = tidepool.Field(values, dx_m=10.0, dy_m=20.0)
    assert (f.cols, f.rows, f.dx_m, f.dy_m) == (7, 5, 10.0, 20.0)
    assert f.values.shape == (5, 7) and f.values.dtype == np.float64
    np.testing.assert_array_equal(f.values, values)
    assert f.at(3, 2) == values[2, 3]
    assert not f.land.any() and f.land.dtype == np.bool_


def test_values_and_land_are_read_only_views_of_the_field():
    land = np.zeros((4, 4), dtype=bool)
    land[0, 0] = True
    f = tidepool.Field(np.ones((4, 4)), land=land)
    v = f.values
    assert not v.flags.writeable and not v.flags.owndata
    assert v.base is not None
    with pytest.raises(ValueError):
        v[1, 1] = 5.0
    assert np.isnan(v[0, 0]) and f.land[0, 0] and f.water_count == 15
    assert not f.land.flags.writeable


def test_a_bad_shape_or_value_names_the_argument():
    with pytest.raises(tidepool.InvalidInputError, match="values"):
        tidepool.Field(np.ones(5))
    with pytest.raises(ValueError, match="values"):
        tidepool.Field(np.array([[1.0, np.nan], [1.0, 1.0]]))
    with pytest.raises(tidepool.TidepoolError, match="land"):
        tidepool.Field(np.ones((2, 2)), land=np.ones((3, 3), dtype=bool))


def test_field_json_and_csv_round_trip(tmp_path, ramp):
    assert tidepool.Field.from_json(ramp.to_json()) == ramp
    ramp.write(tmp_path / "f.csv")
    ramp.write(tmp_path / "f.json")
    assert tidepool.Field.read(tmp_path / "f.json") == ramp
    back = tidepool.Field.read(tmp_path / "f.csv")
    np.testing.assert_allclose(back.values, ramp.values)


def test_the_paper_scenarios_are_six_gp_draws_then_six_mixtures_scaled_to_0_20(scenarios):
    assert [s.id for s in scenarios] == list(range(1, 13))
    assert [s.family for s in scenarios] == ["gp"] * 6 + ["mixture"] * 6
    for s in scenarios:
        v = s.field.values
        assert v.shape == (21, 41)
        assert v.min() == pytest.approx(0.0) and v.max() == pytest.approx(20.0)
    again = tidepool.paper_scenarios(1)
    assert all(a.field == b.field for a, b in zip(scenarios, again))


def test_a_scenario_folder_round_trips(tmp_path, scenarios):
    tidepool.write_scenarios(tmp_path / "sc", scenarios, master_seed=1)
    assert (tmp_path / "sc" / "manifest.json").exists()
    back = tidepool.load_scenarios(tmp_path / "sc")
    assert [s.id for s in back] == [s.id for s in scenarios]
    assert [s.seed for s in back] == [s.seed for s in scenarios]
    for a, b in zip(back, scenarios):
        np.testing.assert_allclose(a.field.values, b.field.values, rtol=0, atol=1e-9)


def test_study_sets_take_their_size_and_grid():
    small = tidepool.generate_scenarios(3, per_family=2, cols=11, rows=6)
    assert [s.family for s in small] == ["gp", "gp", "mixture", "mixture"]
    assert small[0].field.shape == (6, 11)
    with pytest.raises(tidepool.InvalidInputError, match="scenario"):
        tidepool.generate_scenarios(1, per_family=0)
