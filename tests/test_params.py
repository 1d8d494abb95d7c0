"""The parameter set: flat-vector round trip, bounds, TOML files."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pushrecovery.errors import PushRecoveryError
from pushrecovery.params import BOUNDS, ModelParams, bounds_of, default_params, load_params, write_params


def test_every_parameter_has_bounds_and_a_default_inside_them():
    p = default_params()
    for name in ModelParams.names():
        b = BOUNDS[name]
        assert b.lo <= getattr(p, name) <= b.hi, name
        assert b.unit and b.doc


def test_vector_round_trip():
    p = default_params()
    names = ("T", "a1", "a_VEL", "kp_hip")
    x = p.as_vector(names) * 1.1
    q = p.from_vector(x, names)
    np.testing.assert_allclose(q.as_vector(names), x)
    assert q.a2 == p.a2  # others untouched
    lo, hi = bounds_of(names)
    assert (lo < hi).all()


def test_out_of_bounds_value_is_refused():
    with pytest.raises(PushRecoveryError, match=r"parameter T = 5.0 s is out of range"):
        ModelParams(T=5.0)


def test_a_parameter_out_of_range_names_the_unit_of_its_bounds(tmp_path):
    """The bounds carry the unit as the value does; a dimensionless ('-') one has none."""
    f = tmp_path / "p.toml"
    f.write_text("[params]\nT = 100.0\n")
    with pytest.raises(PushRecoveryError) as exc:
        load_params(f)
    assert str(exc.value) == "parameter T = 100.0 s is out of range: must be between 0.1 and 1.5 s"
    with pytest.raises(PushRecoveryError, match=r"^parameter kd_hip = 500.0 N·m·s/rad .* between 0 and 400 N·m·s/rad$"):
        ModelParams(kd_hip=500.0)
    with pytest.raises(PushRecoveryError) as exc:
        ModelParams(S=2.0)
    assert str(exc.value) == "parameter S = 2.0 is out of range: must be between 0 and 1"


def test_toml_round_trip(tmp_path):
    p = dataclasses.replace(default_params(), T=0.42, a_PUSH=1.1)
    f = tmp_path / "p.toml"
    write_params(p, f, header="test set")
    assert load_params(f) == p


def test_toml_partial_and_unknown_key(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[params]\nT = 0.6\n")
    assert load_params(f).T == 0.6 and load_params(f).a1 == default_params().a1
    f.write_text("[params]\nthreshold = 0.6\n")
    with pytest.raises(PushRecoveryError, match="unknown key 'threshold'"):
        load_params(f)


def test_a_table_beside_params_must_be_a_scenario_table(tmp_path):
    """A scenario file's other tables are passed over; any other table is a mistake."""
    from pushrecovery.api import _SECTIONS
    from pushrecovery.params import SCENARIO_TABLES

    assert set(SCENARIO_TABLES) == (set(_SECTIONS) | {"controller"}) - {"params"}
    f = tmp_path / "p.toml"
    f.write_text('controller = "recovery"\n[params]\nT = 0.6\n[body]\nheight = 1.8\n')
    assert load_params(f).T == 0.6
    f.write_text("[params]\nT = 0.6\n[extra]\nx = 1\n")
    with pytest.raises(
        PushRecoveryError, match="unknown key 'extra' in the parameter file .*holds a \\[params\\] table"
    ):
        load_params(f)


def test_shipped_defaults_are_the_calibrated_file():
    from pushrecovery.params import CALIBRATED_FILE, params_argument, uncalibrated_params

    assert uncalibrated_params() == ModelParams() == params_argument("uncalibrated")
    assert params_argument(None) == default_params()
    if not CALIBRATED_FILE.is_file():
        assert default_params() == ModelParams()
        return
    assert default_params() == load_params(CALIBRATED_FILE, base=ModelParams())
    header = [ln for ln in CALIBRATED_FILE.read_text().splitlines() if ln.startswith("#")]
    text = "\n".join(header)
    for needed in ("pushrecovery calibrate", "seed", "calibration subjects", "held-out subjects"):
        assert needed in text, needed
    assert 0.8 <= default_params().a_PUSH <= 1.25  # a physical push


def test_write_params_writes_what_load_params_reads_numpy_scalars_and_all(tmp_path):
    import numpy as np

    from pushrecovery.errors import PushRecoveryError
    from pushrecovery.params import default_params, load_params, write_params

    p = dataclasses.replace(default_params(), T=np.float64(0.6), a1=np.float32(0.4))
    write_params(p, tmp_path / "p.toml", header="run\x07 1\nsecond line")
    q = load_params(tmp_path / "p.toml")
    assert q.T == 0.6 and q.a1 == float(np.float32(0.4)) and q.as_vector().tolist() == p.as_vector().tolist()
    with pytest.raises(PushRecoveryError, match="cannot write parameter file .*: Is a directory"):
        write_params(p, tmp_path)


def test_the_vector_api_and_loader_name_bad_arguments():
    p = default_params()
    with pytest.raises(PushRecoveryError, match="from_vector: 2 values for 1 parameter names"):
        p.from_vector([1.0, 2.0], ("T",))
    with pytest.raises(PushRecoveryError, match="unknown parameter 'TT'"):
        p.as_vector(("TT",))
    with pytest.raises(PushRecoveryError, match="no gains for joint 'neck'"):
        p.gains("neck")
    with pytest.raises(PushRecoveryError, match="load_params needs a file path, got None"):
        load_params(None)
    assert p.from_vector(p.as_vector(("T", "a1")), ("T", "a1")) == p
