"""The result file: datasets, units, stage table, provenance, and an xarray round trip."""

import hashlib
from pathlib import Path

import h5py
import numpy as np
import pytest

import triaxlab
from triaxlab.result import DATASETS, Result
from triaxlab.resources import shipped_dir

QUICKSTART = shipped_dir("protocols") / "quickstart.yaml"


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    result = triaxlab.run(QUICKSTART)
    path = tmp_path_factory.mktemp("res") / "quick.h5"
    result.write_hdf5(path)
    return result, path


def test_datasets_units_and_scale(written):
    result, path = written
    with h5py.File(path) as f:
        for name, (unit, long_name) in DATASETS.items():
            assert f[name].attrs["units"] == unit
            assert f[name].attrs["long_name"] == long_name
            assert np.array_equal(f[name][()], result[name])
        assert f["sample"].is_scale and not f["time"].is_scale
        assert f["deviatoric_stress"].dims[0][0] == f["sample"]
        assert list(f["stages/reason"].asstr()[()])[:2] == ["until: axial_strain"] * 2
        assert list(f["stages/kind"].asstr()[()]) == ["strain_rate"] * 3 + ["creep", "relaxation", "strain_rate"]


def test_provenance(written):
    _, path = written
    text = QUICKSTART.read_text()
    with h5py.File(path) as f:
        assert f.attrs["protocol"] == text
        assert f.attrs["protocol_sha256"] == hashlib.sha256(text.encode()).hexdigest()
        assert f.attrs["triaxlab_version"] == triaxlab.__version__
        assert '"rtol": 1e-08' in f.attrs["solver"]
        assert '"I0_si"' in f.attrs["protocol_resolved"]
        assert "created" in f.attrs


def test_round_trip(written):
    result, path = written
    back = Result.read_hdf5(path)
    for name in DATASETS:
        assert np.array_equal(back[name], result[name])
    assert [s.reason for s in back.stages] == [s.reason for s in result.stages]
    assert back.stages[3].end_time == pytest.approx(result.stages[3].end_time)


def test_xarray_opens_it(written):
    xr = pytest.importorskip("xarray")
    result, path = written
    ds = xr.open_dataset(path, engine="h5netcdf")
    assert ds["deviatoric_stress"].dims == ("sample",)
    assert "time" in ds.coords and "stage" in ds.coords
    # the recipe of the docs: one stage, indexed by its own (unique) times
    creep = ds.isel(sample=(ds.stage == 3).values).swap_dims(sample="time")
    assert creep.sel(time=1500.0, method="nearest")["deviatoric_stress"].size == 1
    assert ds["deviatoric_stress"].attrs["units"] == "Pa"
    np.testing.assert_array_equal(ds["axial_strain"].values, result["axial_strain"])
    ds.close()


def test_stage_table_reports_regime(written):
    result, _ = written
    s = result.stages
    # I ~ rate / sqrt(p'): the x10 rate jump raises I/I0 tenfold, less the rise of p'.
    moving = result["shear_strain_rate"] > 0
    p_min = [result["mean_effective_stress"][(result["stage"] == i) & moving].min() for i in (0, 1)]
    expected = 10 * s[0].max_inertial_ratio * np.sqrt(p_min[0] / p_min[1])
    assert s[1].max_inertial_ratio == pytest.approx(expected, rel=1e-9)
    # Against the stage's largest q the viscous part is small at the slow rate, larger at the x10 jump.
    assert 0 < s[0].max_viscous_share < s[1].max_viscous_share < 1
    assert 0 < s[2].max_viscous_share < s[1].max_viscous_share


def test_two_runs_write_identical_files(tmp_path):
    paths = []
    for name in ("a.h5", "b.h5"):
        triaxlab.run(QUICKSTART).write_hdf5(tmp_path / name)
        paths.append(tmp_path / name)
    with h5py.File(paths[0]) as a, h5py.File(paths[1]) as b:
        for name in DATASETS:
            assert a[name][()].tobytes() == b[name][()].tobytes()
        for name in a["stages"]:
            assert np.array_equal(a["stages"][name][()], b["stages"][name][()])
        attrs = set(a.attrs) - {"created"}
        assert attrs == set(b.attrs) - {"created"}
        for key in attrs:
            assert a.attrs[key] == b.attrs[key], key


def test_provenance_built_when_read_is_the_runs_own(tmp_path, monkeypatch):
    """A run's provenance is built when first read (or written), stamped with the time of the run."""
    import datetime

    from triaxlab import result as result_module

    class Clock(datetime.datetime):
        now_is = datetime.datetime(2030, 1, 2, 3, 4, 5, tzinfo=datetime.timezone.utc)

        @classmethod
        def now(cls, tz=None):
            return cls.now_is

    monkeypatch.setattr(result_module._dt, "datetime", Clock)
    result = triaxlab.run(QUICKSTART)
    Clock.now_is = datetime.datetime(2031, 1, 1, tzinfo=datetime.timezone.utc)  # read a year later
    path = result.write_hdf5(tmp_path / "r.h5")
    assert result.attrs["created"] == "2030-01-02T03:04:05+00:00"
    from triaxlab.portable import portable_attributes

    with h5py.File(path) as f:
        assert f.attrs["created"] == "2030-01-02T03:04:05+00:00"
        # The file holds the run's provenance, its paths relative to the file.
        for key, value in portable_attributes(result.attrs, tmp_path).items():
            assert f.attrs[key] == value, key
    result.attrs = {"name": "renamed"}  # attrs are still set as a plain dict
    assert result.attrs == {"name": "renamed"}


def test_a_run_kept_in_memory_builds_no_provenance(monkeypatch):
    from triaxlab.protocol import Protocol

    built = []
    monkeypatch.setattr(Protocol, "resolved_json", lambda self: built.append(self.name) or "{}")
    result = triaxlab.run(QUICKSTART)
    assert result["deviatoric_stress"].size and not built
    assert result.attrs["protocol_resolved"] == "{}" and len(built) == 1
    result.attrs
    assert len(built) == 1  # built once


def test_overrides_and_versions_are_recorded(tmp_path):
    import json

    import h5py

    import triaxlab
    from triaxlab.resources import shipped_dir

    result = triaxlab.run(shipped_dir("protocols") / "quickstart.yaml", overrides=["initial.cell_pressure=80 kPa"])
    out = result.write_hdf5(tmp_path / "o.h5")
    with h5py.File(out) as f:
        assert json.loads(f.attrs["overrides"]) == ["initial.cell_pressure=80 kPa"]
        versions = json.loads(f.attrs["versions"])
        assert set(versions) == {"triaxlab", "python", "numpy", "scipy", "h5py"}
        assert json.loads(f.attrs["protocol_resolved"])["initial"]["cell_pressure"] == 80e3


@pytest.mark.parametrize("name", sorted(p.name for p in shipped_dir("protocols").glob("*.yaml")))
def test_the_resolved_protocol_is_the_dataclasses_own_form(name):
    """The resolved protocol of the provenance (and of a study's identity) is what dataclasses.asdict
    gives, field for field, for every stage, condition and setting."""
    import json
    from dataclasses import asdict

    from triaxlab.protocol import load_protocol

    proto = load_protocol(shipped_dir("protocols") / name)
    expected = proto.resolved()
    expected["solver"], expected["output"] = asdict(proto.solver), asdict(proto.output)
    expected["stages"] = [
        {k: v for k, v in asdict(s).items() if v not in (None, ()) and not (k == "cycle" and v == 0)} | {"until": [asdict(c) for c in s.until]}
        for s in proto.stages
    ]
    assert proto.resolved_json() == json.dumps(expected, sort_keys=True, default=str)


def test_a_result_records_the_users_files_relative_to_itself(tmp_path):
    import shutil

    import h5py

    import triaxlab

    home = tmp_path / "home" / "someone"
    (home / "project").mkdir(parents=True)
    root = Path(__file__).resolve().parents[1]
    shutil.copy(root / "protocols" / "quickstart.yaml", home / "project" / "q.yaml")
    result = triaxlab.run(home / "project" / "q.yaml")
    (home / "project" / "results").mkdir()
    out = result.write_hdf5(home / "project" / "results" / "q.h5")
    with h5py.File(out) as f:
        assert f.attrs["protocol_file"] == "../q.yaml"
        assert str(tmp_path) not in f.attrs["protocol_file"] and str(tmp_path) not in f.attrs["material_file"]
        assert len(f.attrs["protocol_sha256"]) == 64
