"""conf/ is the one source: params.yaml is its composition; bad values stop before any work."""

import copy

import pytest
import yaml

from hdvmass.config import REPO_ROOT, compose_params, generate_config, load_params
from hdvmass.errors import ConfigError
from hdvmass.io.generate import plan_all
from hdvmass.physics.vehicle import VehicleParams


def test_params_yaml_is_the_composition_of_conf():
    committed = load_params(REPO_ROOT / "params.yaml")
    assert committed == compose_params(), "params.yaml is stale: run `hdvmass compose-params`"


@pytest.mark.parametrize("profile", ["smoke", "quick", "thesis"])
def test_profiles_compose_and_validate(profile):
    cfg = generate_config(compose_params([f"profile={profile}"]))
    assert {"supervisor", "estimator", "truck_test", "bus_train", "bus_test"} <= set(cfg.datasets)


def test_dvc_reads_no_conf_and_hydra_is_enabled():
    dvc_yaml = (REPO_ROOT / "dvc.yaml").read_text()
    for stage in yaml.safe_load(dvc_yaml)["stages"].values():
        assert all(not str(d).startswith("conf") for d in stage.get("deps", [])), stage
    config = (REPO_ROOT / ".dvc" / "config").read_text()
    assert "[hydra]" in config and "enabled = true" in config
    assert "${hydra:" not in "".join(p.read_text() for p in (REPO_ROOT / "conf").rglob("*.yaml"))


@pytest.fixture
def smoke_params():
    return compose_params(["profile=smoke"])


def error_of(params) -> str:
    with pytest.raises(ConfigError) as exc:
        plan_all(generate_config(params))
    return str(exc.value)


def test_negative_mass_names_key_and_range(smoke_params):
    p = copy.deepcopy(smoke_params)
    p["datasets"]["supervisor"]["mass_kg"] = -5000
    msg = error_of(p)
    assert "datasets.supervisor.mass_kg" in msg and "-5000" in msg and "greater than 0" in msg
    p = copy.deepcopy(smoke_params)
    p["vehicles"]["truck"]["body"]["mass_unladen_kg"] = -1.0
    msg = error_of(p)
    assert "body.mass_unladen_kg" in msg and "-1.0" in msg


def test_implausible_mass_names_range(smoke_params):
    p = copy.deepcopy(smoke_params)
    p["datasets"]["supervisor"]["mass_kg"] = 40000
    msg = error_of(p)
    assert "40000" in msg and "6300..14400" in msg


def test_gear_that_does_not_exist(smoke_params):
    p = copy.deepcopy(smoke_params)
    p["datasets"]["estimator"]["gear"] = 12
    msg = error_of(p)
    assert "gear = 12" in msg and "1..8" in msg


def test_pedal_outside_range(smoke_params):
    p = copy.deepcopy(smoke_params)
    p["datasets"]["estimator"]["final_pedals_pct"] = [0, 50, 120]
    msg = error_of(p)
    assert "final_pedals_pct" in msg and "120" in msg and "0..100" in msg


def test_unknown_vehicle_name(smoke_params):
    p = copy.deepcopy(smoke_params)
    p["datasets"]["bus_test"]["vehicle"] = "tractor"
    msg = error_of(p)
    assert "'tractor'" in msg and "city_bus" in msg and "truck" in msg


def test_unknown_effect_and_key_are_refused(smoke_params):
    p = copy.deepcopy(smoke_params)
    p["effects"]["warp_drive"] = True
    assert "warp_drive" in error_of(p)
    p = copy.deepcopy(smoke_params)
    p["datasets"]["supervisor"]["n_runz"] = 3
    assert "n_runz" in error_of(p)


def test_every_vehicle_parameter_has_a_source():
    for path in (REPO_ROOT / "conf" / "vehicle").glob("*.yaml"):
        raw = yaml.safe_load(path.read_text())
        params = VehicleParams.from_dict(raw)
        assert len(params.parameter_keys()) > 40
        for s in _leaves(raw["sources"]):
            assert isinstance(s, str) and len(s) > 15, (path.name, s)
        # take one source away: refused, naming the parameter
        broken = copy.deepcopy(raw)
        del broken["sources"]["tyres"]["wheel_radius_m"]
        with pytest.raises(ConfigError, match="tyres.wheel_radius_m"):
            VehicleParams.from_dict(broken)


def _leaves(tree):
    for v in tree.values():
        if isinstance(v, dict):
            yield from _leaves(v)
        else:
            yield v


COMPOSE_REFUSALS = [
    ("profile=nosuch", "Could not find 'profile/nosuch'; Available options in 'profile': quick, smoke, thesis"),
    ("train_estimator.truck.cel=gru", "Key 'cel' is not in struct (a key that is not in conf/ is added with +key"),
    ("train_estimator.truck.cell=rnn", "train_estimator.truck.cell = 'rnn' is invalid"),
    ("train_estimator.bus.lr_initial=abc", "train_estimator.bus.lr_initial = 'abc' is invalid"),
    # a key shared by every network is named as it is written, not under the block it was copied into
    ("train_estimator.n_threads=0", "error: train_estimator.n_threads = 0 is invalid: must be an integer >= 1"),
    ("train_estimator.calibration.coverage=2", "error: train_estimator.calibration.coverage = 2: expected a probability"),
    ("train_estimator.calibration.k_std=true", "error: train_estimator.calibration.k_std = True: expected a number"),
    ("datasets.bus_test.sample_rate_hz=30", "datasets.bus_test.sample_rate_hz = 30: must divide the simulator's 100 Hz"),
    ("datasets.bus_test.masses_kg=[]", "datasets.bus_test.masses_kg = []: expected a non-empty list"),
    ("sim.dt_s=abc", "sim.dt_s = 'abc': expected a number of seconds"),
    ("preprocess.criteria.gear=9", "preprocess.criteria.gear = 9: vehicle 'truck' of dataset 'supervisor' has gears 1..8"),
    ("preprocess.criteria.no_braking=no", "preprocess.criteria.no_braking = 'no': expected true or false"),
    ("+preprocess.criteria.foo=1", "preprocess.criteria: unknown key(s) ['foo']"),
    ("preprocess.truck.sequence_s=7.3", "preprocess.truck.sequence_s = 7.3 at rate_hz = 5: gives 36.5 samples"),
    ("~preprocess.truck.features", "preprocess.truck: required key(s) ['features'] missing"),
    ("rls.forgetting=1.5", "rls.forgetting = 1.5: expected a forgetting factor 0 < lambda <= 1"),
    ("rls.supervisor_sequence_s=0", "rls.supervisor_sequence_s = 0: expected seconds > 0"),
    ("rls.regularisation=abc", "rls.regularisation = 'abc': expected a number > 0"),
    ("supervisor.target_precision=1.5", "supervisor.target_precision = 1.5: expected a precision 0 < p <= 1"),
    ("supervisor.variants.thesis.inputs=[speed_mps,nosuch]", "['nosuch'] are not labelled columns"),
    ("supervisor.unseen_dataset=x", "supervisor.unseen_dataset = 'x': not labelled"),
]


@pytest.mark.parametrize("override,expected", COMPOSE_REFUSALS, ids=[o for o, _ in COMPOSE_REFUSALS])
def test_compose_params_refuses_a_bad_value_before_writing(tmp_path, capsys, override, expected):
    # the stages' own checks run on the composition: a bad value stops here, not ten minutes into dvc repro
    from hdvmass.cli import main

    out = tmp_path / "params.yaml"
    out.write_text("previous\n")
    assert main(["compose-params", "profile=smoke", override, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and len(err.splitlines()) == 1, err
    assert expected in err, err
    assert out.read_text() == "previous\n"


def test_compose_params_output_path_errors_and_success(tmp_path, capsys):
    from hdvmass.cli import main

    assert main(["compose-params", "profile=smoke", "--out", str(tmp_path)]) == 2
    assert "is a folder; expected a file path" in capsys.readouterr().err
    assert main(["compose-params", "profile=smoke", "--out", str(tmp_path / "no" / "p.yaml")]) == 2
    assert "does not exist; expected an existing folder" in capsys.readouterr().err
    ro = tmp_path / "ro.yaml"
    ro.write_text("kept\n")
    ro.chmod(0o444)
    assert main(["compose-params", "profile=smoke", "--out", str(ro)]) == 2
    assert "the existing file is read-only" in capsys.readouterr().err and ro.read_text() == "kept\n"
    out = tmp_path / "p.yaml"
    assert main(["compose-params", "profile=smoke", "--out", str(out)]) == 0
    assert f"wrote {out.resolve()}" in capsys.readouterr().out
    assert load_params(out) == compose_params(["profile=smoke"])


@pytest.mark.parametrize("text,expected", [("seed: [1, 2\n", "line 2, column 1: invalid YAML"),
                                           ("- 1\n- 2\n", "expected a mapping at the top level")])
def test_a_broken_params_file_is_one_line(tmp_path, text, expected):
    path = tmp_path / "params.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=expected.replace("[", r"\[")):
        load_params(path)
    with pytest.raises(ConfigError, match="is a folder"):
        load_params(tmp_path)


@pytest.mark.parametrize("profile", ["smoke", "quick", "thesis"])
def test_every_profile_passes_every_stage_check(profile):
    from hdvmass.params_check import check_params

    check_params(compose_params([f"profile={profile}"]))


def _misspelt_readers():
    from hdvmass.io.preprocess import criteria_from_params
    from hdvmass.learning.net_config import ESTIMATOR_NET, NetConfig
    from hdvmass.learning.sweep_rows import apply_row
    from hdvmass.learning.train_config import TrainConfig
    from hdvmass.sensor.calibrate import CalibrationDesign

    return [
        ("NetConfig", lambda: NetConfig.from_dict({**ESTIMATOR_NET.to_dict(), "hiden_units": 8}), "hiden_units",
         "hidden_units"),
        ("TrainConfig", lambda: TrainConfig.from_dict({"max_epoch": 3}), "max_epoch", "max_epochs"),
        ("train_estimator.calibration", lambda: CalibrationDesign.from_params({"n_log": 3}), "n_log", "n_logs"),
        ("preprocess.criteria", lambda: criteria_from_params({"gearr": 8}), "gearr", "gear"),
        ("sweep row", lambda: apply_row({"cell": "lstm"}, {"cels": 12}), "cels", "hidden_units"),
    ]


@pytest.mark.parametrize("index", range(5))
def test_a_misspelt_key_is_refused_with_the_keys_allowed(index):
    # a misspelt option must never fall back to its default without a word: one line naming it and the real keys
    where, call, bad, real = _misspelt_readers()[index]
    with pytest.raises(ConfigError) as exc:
        call()
    msg = str(exc.value)
    assert msg.startswith(where) and f"unknown key(s) ['{bad}']" in msg, msg
    allowed = msg.split("allowed keys are ", 1)[1]
    assert f"'{real}'" in allowed and f"'{bad}'" not in allowed, msg
