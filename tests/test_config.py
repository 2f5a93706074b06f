"""Configuration: paper defaults, TOML loading, and errors that name the key."""

import math

import pytest

from proprio_safe.config import ConfigError, ControllerConfig, config_from_dict, load_config


def test_defaults_are_the_papers_tables():
    cfg = ControllerConfig().validate()
    # Table I
    s = cfg.safety
    assert (s.h_thr, s.l_min, s.l_max, s.gamma) == (0.5, 0.5, 1.2, 0.15)
    assert math.isclose(math.degrees(s.theta_thr), 60.0)
    assert math.isclose(math.degrees(s.delta_pitch), 10.0)
    assert math.isclose(math.degrees(s.delta_roll), 10.0)
    assert (s.alpha_global, s.alpha_local) == (1.5, 0.5)
    # Table II
    c = cfg.contact
    assert (c.k_pos, c.k_force, c.sigma_pos, c.p_mid, c.sigma_force, c.f_mid) == (
        0.40,
        0.60,
        1.28,
        0.01,
        0.78,
        5.0,
    )


def test_toml_file_overrides_only_given_keys(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('state_source = "truth"\n[mpc]\nhorizon = 8\n[safety]\ntheta_thr_deg = 45\n')
    cfg = load_config(p)
    assert cfg.state_source == "truth"
    assert cfg.mpc.horizon == 8
    assert cfg.mpc.dt == ControllerConfig().mpc.dt
    assert math.isclose(cfg.safety.theta_thr, math.radians(45))


def test_to_dict_round_trips_through_config_from_dict():
    cfg = ControllerConfig()
    assert config_from_dict(cfg.to_dict()) == cfg


@pytest.mark.parametrize(
    "data, needle",
    [
        ({"mpc": {"horizonn": 3}}, "mpc.horizonn: unknown key"),
        ({"mpc": {"horizon": 2.5}}, "mpc.horizon: expected an integer"),
        ({"contact": {"k_pos": 0.5}}, "must equal 1"),
        ({"safety": {"l_max": 0.1}}, "safety.l_max"),
        ({"estimator": {"mode": "fancy"}}, 'estimator.mode: "fancy" is not one of coupled'),
        ({"mpc": {"q_weights": [1.0, 2.0]}}, "mpc.q_weights: got 2 values, expected 12"),
        ({"mass": float("nan")}, "mass"),
        ({"mpc": {"solve_every_ticks": 30}}, "mpc.solve_every_ticks"),
        ({"swing": 3}, "swing: expected a table"),
    ],
)
def test_bad_values_raise_config_error_naming_the_key(data, needle):
    with pytest.raises(ConfigError, match=None) as info:
        config_from_dict(data, source="my.toml")
    assert needle in str(info.value)
    assert str(info.value).startswith("my.toml: ")


def test_malformed_toml_names_the_file(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[mpc\nhorizon = 3\n")
    with pytest.raises(ConfigError, match="broken.toml: not valid TOML"):
        load_config(p)
