"""Run-store adapter: variables, statuses, censoring, class speeds, clear errors."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import CLASSES, make_store
from flutterrisk.errors import InputError
from flutterrisk.provenance import file_sha256
from flutterrisk.surrogates.data import classes_from_participation, from_store


def test_statuses_and_censoring():
    ds = make_store(50, seed=0, v_max=1.04, n_failed=3)
    with pytest.warns(UserWarning, match="3 failed runs left out"):
        td = from_store(ds)
    assert td.X.shape == (47, 5) and td.n_failed == 3
    st = np.array([str(s) for s in ds["status"].values])[3:]
    np.testing.assert_array_equal(np.isnan(td.y), st == "no_flutter")
    assert (td.mechanism[np.isnan(td.y)] == "").all()
    assert td.v_max == 1.04
    assert td.class_names == list(CLASSES)
    assert td.class_speeds.shape == (47, 2)


def test_v_max_argument_overrides_attribute():
    td = from_store(make_store(20, seed=0, v_max=1.04), v_max=1.2)
    assert td.v_max == 1.2


def test_feature_selection_and_missing_features():
    ds = make_store(20, seed=0)
    td = from_store(ds, features=["x3", "x0"])
    np.testing.assert_array_equal(td.X, ds["features"].values[:, [3, 0]])
    with pytest.raises(InputError, match=r"lacks the features \['x9'\]"):
        from_store(ds, features=["x0", "x9"])


@pytest.mark.parametrize("var", ["features", "flutter_speed", "status"])
def test_missing_required_variable_is_named(var):
    ds = make_store(20, seed=0).drop_vars(var)
    with pytest.raises(InputError, match=f"lacks the variable '{var}'"):
        from_store(ds)


def test_missing_class_speeds_is_named_when_needed():
    td = from_store(make_store(20, seed=0).drop_vars("class_flutter_speed"))
    assert td.class_speeds is None
    with pytest.raises(InputError, match="lacks the variable 'class_flutter_speed'"):
        td.require_class_speeds()
    with pytest.raises(InputError, match="lacks the variable 'participation'"):
        td.require_participation()


def test_class_names_from_a_coordinate():
    ds = make_store(20, seed=0)
    cs = ds["class_flutter_speed"].values
    ds = ds.drop_vars("class_flutter_speed")
    ds["class_flutter_speed"] = (("run", "klass"), cs)
    ds = ds.assign_coords(klass=["a", "b"])
    assert from_store(ds).class_names == ["a", "b"]
    ds2 = ds.drop_vars("klass")
    with pytest.raises(InputError, match="no names"):
        from_store(ds2)


def test_round_trip_through_a_netcdf_file(tmp_path):
    from flutterrisk.virtual_tests.store import write_atomic

    ds = make_store(30, seed=0)
    ds["class_flutter_speed"].attrs["classes"] = "fin,rudder"
    path = tmp_path / "runs.nc"
    write_atomic(ds, path)
    td = from_store(path)
    assert td.X.shape == (30, 5) and td.class_names == ["fin", "rudder"]
    assert len(file_sha256(path)) == 64


def test_bad_status_and_bad_values():
    ds = make_store(20, seed=0)
    ds["status"].values[2] = "weird"
    with pytest.raises(InputError, match="unknown status"):
        from_store(ds)
    ds = make_store(20, seed=0)
    ds["flutter_speed"].values[4] = np.nan
    with pytest.raises(InputError, match="status 'ok' but no finite"):
        from_store(ds)
    ds = make_store(20, seed=0)
    ds["features"].values[5, 1] = np.nan
    with pytest.raises(InputError, match="run 5 has non-finite features"):
        from_store(ds)


def test_classes_from_participation():
    P = np.array([[0.7, 0.2, 0.1], [0.1, 0.3, 0.6], [0, 0, 0]])
    lab = classes_from_participation(P, ["fin", "rudder", "rudder"])
    assert list(lab) == ["fin", "rudder", ""]
    with pytest.raises(InputError, match="mode classes"):
        classes_from_participation(P, ["fin"])
