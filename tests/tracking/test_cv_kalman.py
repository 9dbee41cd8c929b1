"""The constant-velocity Kalman filter ``cv_kalman`` and the strategy registries (7.1)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.helpers import batch
from victimfusion import parse_message
from victimfusion.config import (
    ConfigDeprecationWarning,
    config_from_mapping,
    load_config,
    profile_mapping,
)
from victimfusion.errors import ConfigError
from victimfusion.tracking.assignment import ASSIGNMENT
from victimfusion.tracking.position import POSITION, CvKalman, CvKalmanSettings
from victimfusion.tracking.probability import PROBABILITY
from victimfusion.tracking.tracker import FeatureTracker


def config(face_position: dict | str, **face) -> object:
    data = profile_mapping("thesis")
    data["feature_types"]["face"]["position"] = face_position
    data["feature_types"]["face"].update(face)
    return config_from_mapping(data, "<test>")


def tracker(face_position: dict | str, **face) -> FeatureTracker:
    return FeatureTracker("face", config(face_position, **face).feature_types["face"])


def feed(t: FeatureTracker, stamp: float, features: list, fov=None):
    return t.handle(parse_message(batch(stamp, "face", features, fov=fov)))


# ------------------------------------------------------------------ the equations by hand
def test_predict_and_update_against_a_computation_by_hand():
    q, sigma, v0, dt, z = 0.1, 0.1, 1.0, 0.5, 0.3
    t = tracker(
        {"method": "cv_kalman", "acceleration_psd": q, "static_acceleration_psd": q,
         "measurement_sigma": sigma, "initial_velocity_sigma": v0, "max_coast": 10.0}
    )
    feed(t, 0.0, [((0.0, 0.0, 0.0), 0.1)])
    P0 = t.table.extra["covariance"][0]
    assert np.diag(P0) == pytest.approx([0.01, 0.01, 0.01, 1.0, 1.0, 1.0])
    feed(t, dt, [((z, 0.0, 0.0), 0.1)])
    # By hand, per axis, the 2 x 2 block (p, v):
    #   P^- = F P F^T + Q:  Ppp = 0.01 + dt^2 * 1 + q dt^3/3,  Ppv = dt * 1 + q dt^2/2,
    #                       Pvv = 1 + q dt
    ppp = 0.01 + 0.25 + 0.1 * 0.125 / 3.0  # 0.2641667
    ppv = 0.5 + 0.1 * 0.25 / 2.0  # 0.5125
    pvv = 1.0 + 0.1 * 0.5  # 1.05
    s = ppp + sigma**2  # S = H P^- H^T + R
    kp, kv = ppp / s, ppv / s  # K = P^- H^T S^-1
    x = t.table.extra["filter_position"][0]
    v = t.table.extra["velocity"][0]
    assert x == pytest.approx([kp * z, 0.0, 0.0], abs=1e-12)  # x = x^- + K (z - H x^-)
    assert v == pytest.approx([kv * z, 0.0, 0.0], abs=1e-12)
    P = t.table.extra["covariance"][0]
    # P = (I - K H) P^-
    assert P[0, 0] == pytest.approx((1.0 - kp) * ppp, rel=1e-12)
    assert P[0, 3] == pytest.approx((1.0 - kp) * ppv, rel=1e-12)
    assert P[3, 3] == pytest.approx(pvv - kv * ppv, rel=1e-12)
    # the other axes saw z = 0: same covariance, state 0
    assert P[1, 1] == pytest.approx(P[0, 0]) and P[2, 5] == pytest.approx(P[0, 3])
    assert np.allclose(P, P.T)
    # numbers written out: Kp = 0.963526, Kv = 1.869301
    assert kp == pytest.approx(0.963526, abs=1e-6) and kv == pytest.approx(1.869301, abs=1e-6)


def test_a_static_track_predicts_without_process_noise():
    t = tracker({"method": "cv_kalman", "measurement_sigma": 0.05})
    feed(t, 0.0, [((0.0, 0.0, 0.0), 0.1)])
    feed(t, 0.5, [((0.0, 0.0, 0.0), 0.1)])
    assert t.table.extra["moving"][0] == 0.0
    before = t.table.extra["covariance"][0].copy()
    t.position.predict_to(t.table, 1.0)  # 0.5 s without a feature
    after = t.table.extra["covariance"][0]
    dt = 0.5
    # P_pp grows only by the velocity's own uncertainty: F P F^T, Q = 0 while static
    expected = before[0, 0] + 2 * dt * before[0, 3] + dt**2 * before[3, 3]
    assert after[0, 0] == pytest.approx(expected, rel=1e-12)
    assert after[3, 3] == pytest.approx(before[3, 3], rel=1e-12)


def test_predict_alone_is_f_p_ft_plus_q():
    est = CvKalman(CvKalmanSettings(acceleration_psd=2.0, measurement_sigma=0.2))
    t = FeatureTracker("face", config("cv_kalman").feature_types["face"]).table
    est.attach(t)
    t.append(
        number=np.array([1]), position=np.zeros((1, 3)), radius=np.array([0.1]),
        n_features=np.array([1]), n_visible=np.array([1]), probability=np.array([0.5]),
        log_odds=np.array([0.0]), kalman_variance=np.ones((1, 4)),
        text=np.array([None], dtype=object), first_stamp=np.zeros(1), last_stamp=np.zeros(1),
    )
    est.init(t, np.array([0]), np.zeros((1, 3)), np.array([0.1]), 0.0)
    t.extra["velocity"][0] = [1.0, -2.0, 0.5]
    P = np.diag([0.04, 0.04, 0.04, 0.3, 0.3, 0.3])
    P[0, 3] = P[3, 0] = 0.01
    t.extra["covariance"][0] = P
    t.extra["moving"][0] = 1.0  # a moving track: q = acceleration_psd
    dt = 0.25
    est.predict(t, np.array([0]), np.array([dt]))
    F = np.eye(6)
    F[:3, 3:] = dt * np.eye(3)
    Q = 2.0 * np.block(
        [[dt**3 / 3 * np.eye(3), dt**2 / 2 * np.eye(3)], [dt**2 / 2 * np.eye(3), dt * np.eye(3)]]
    )
    assert t.extra["covariance"][0] == pytest.approx(F @ P @ F.T + Q, abs=1e-15)
    assert t.extra["filter_position"][0] == pytest.approx([0.25, -0.5, 0.125])


# ------------------------------------------------------------------ static targets
@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(0.05, 2.0),  # dt
            st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05),
        ),
        min_size=2,
        max_size=25,
    )
)
def test_without_velocity_noise_a_static_target_gives_the_mean(steps):
    """q = 0 and initial velocity sigma 0: the filter is the running mean (eq. 4.10)."""
    cv = tracker({"method": "cv_kalman", "acceleration_psd": 0.0, "initial_velocity_sigma": 0.0,
                  "measurement_sigma": 0.05})
    mean = tracker("mean")
    stamp, centre = 0.0, np.array([2.0, 1.0, 0.5])
    for dt, dx, dy, dz in steps:
        stamp += dt
        f = [(tuple(centre + [dx, dy, dz]), 0.1)]
        feed(cv, stamp, f)
        feed(mean, stamp, f)
    assert len(cv.table) == len(mean.table) == 1
    assert cv.table.extra["filter_position"][0] == pytest.approx(mean.table.position[0], abs=1e-9)
    assert cv.table.position[0] == pytest.approx(mean.table.position[0], abs=1e-9)
    assert cv.table.extra["velocity"][0] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)


@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(0.1, 1.0), min_size=3, max_size=20))
def test_a_static_target_without_noise_stays_put_with_any_velocity_prior(dts):
    t = tracker({"method": "cv_kalman", "acceleration_psd": 0.0})
    stamp = 0.0
    for dt in dts:
        stamp += dt
        feed(t, stamp, [((1.0, 2.0, 0.3), 0.1)])
    assert len(t.table) == 1
    assert t.table.position[0] == pytest.approx([1.0, 2.0, 0.3], abs=1e-9)
    assert np.abs(t.table.extra["velocity"][0]).max() < 1e-9


# ------------------------------------------------------------------ moving targets
def walker_features(n: int, rate_hz: float = 3.0, speed: float = 0.5, noise: float = 0.02):
    rng = np.random.default_rng(3)
    for k in range(n):
        stamp = k / rate_hz
        p = np.array([1.0 + speed * stamp, 0.5, 1.2]) + rng.normal(0.0, noise, 3)
        yield stamp, [(tuple(p), 0.07)]


def test_a_walker_keeps_one_track_with_cv_kalman_and_breaks_into_many_with_mean():
    cv, mean = tracker("cv_kalman"), tracker("mean")
    for stamp, f in walker_features(30):
        feed(cv, stamp, f)
        feed(mean, stamp, f)
    assert len(cv.table) == 1
    assert cv.table.n_features[0] == 30
    assert len(mean.table) >= 5  # a chain of tracks along the path
    assert cv.table.extra["moving"][0] == 1.0
    assert cv.table.extra["velocity"][0] == pytest.approx([0.5, 0.0, 0.0], abs=0.1)
    # the published position is the filter's while it moves
    assert cv.table.position[0] == pytest.approx([1.0 + 0.5 * 29 / 3.0, 0.5, 1.2], abs=0.1)


def test_positions_are_predicted_to_a_later_stamp_up_to_the_coast_limit():
    t = tracker({"method": "cv_kalman", "max_coast": 1.0})
    for stamp, f in walker_features(30, noise=0.0):
        feed(t, stamp, f)
    last = 29 / 3.0
    now = t.table.position[0].copy()
    ahead = t.positions_at(np.array([0]), last + 0.5)[0]
    assert ahead[0] - now[0] == pytest.approx(0.25, abs=0.03)  # v dt
    far = t.positions_at(np.array([0]), last + 30.0)[0]
    assert far[0] - now[0] == pytest.approx(0.5, abs=0.05)  # stops after max_coast
    assert np.array_equal(t.table.position[0], now)  # a pure read
    cov = t.position_covariance()
    assert cov.shape == (1, 3, 3) and np.all(np.linalg.eigvalsh(cov[0]) > 0)


def test_the_gate_folds_in_the_predicted_uncertainty():
    """A feature beyond eq. 4.9's reach of the last place is taken when the prediction allows it."""
    t = tracker({"method": "cv_kalman", "initial_velocity_sigma": 1.0})
    feed(t, 0.0, [((0.0, 0.0, 0.0), 0.07)])
    # 0.3 m away after 0.5 s: eq. 4.9 scores 0.3 / 0.14 = 2.1 > 1.5, the gate with
    # G = 0.14^2 + P_pp^- (about 0.26) scores about 0.56
    r = feed(t, 0.5, [((0.3, 0.0, 0.0), 0.07)])
    assert r.assigned == {0: 1}
    m = tracker("mean")
    feed(m, 0.0, [((0.0, 0.0, 0.0), 0.07)])
    assert feed(m, 0.5, [((0.3, 0.0, 0.0), 0.07)]).created == (2,)


# ------------------------------------------------------------------ registry and config
def test_the_accepted_names_come_from_the_registries():
    assert POSITION.names() == ("static", "mean", "kalman", "cv_kalman")
    assert PROBABILITY.names() == ("static", "detection_rate", "sensor")
    assert ASSIGNMENT.names() == ("greedy", "global")
    with pytest.raises(ConfigError) as exc:
        config({"method": "cv_kalmann"})
    assert 'position.method = "cv_kalmann"' in str(exc.value)
    assert "accepted: static, mean, kalman, cv_kalman" in str(exc.value)
    with pytest.raises(ConfigError, match=r'probability = "sensors": unknown probability'):
        config("mean", probability="sensors")


@pytest.mark.parametrize(
    ("position", "fragment"),
    [
        ({"method": "cv_kalman", "acceleration_psd": True}, "acceleration_psd = true"),
        ({"method": "cv_kalman", "max_coast": "long"}, "max_coast"),
        ({"method": "cv_kalman", "acceleration_psd": -1.0}, "acceleration_psd = -1.0"),
        ({"method": "kalman", "measurement_variance": False}, "measurement_variance = false"),
        # a parameter of another method
        ({"method": "mean", "measurement_variance": 0.1}, "measurement_variance: unknown key"),
    ],
)
def test_bad_parameters_are_named_config_errors(position, fragment):
    with pytest.raises(ConfigError) as exc:
        config(position)
    assert fragment in str(exc.value)
    assert "feature_types.face.position" in str(exc.value)


def test_a_bare_name_is_short_for_the_method_with_its_defaults():
    cfg = config("cv_kalman", assignment="global")
    ft = cfg.feature_types["face"]
    assert ft.position == CvKalmanSettings()
    assert ft.position_method == "cv_kalman" and ft.assignment.method == "global"


def test_old_flat_keys_warn_once_and_give_the_new_form(tmp_path):
    old = tmp_path / "old.yaml"
    old.write_text(
        "feature_types:\n  face:\n    position_method: kalman\n"
        "    kalman_measurement_variance: 0.02\n    probability_clamp: [0.05, 0.97]\n"
    )
    new = tmp_path / "new.yaml"
    new.write_text(
        "feature_types:\n  face:\n"
        "    position: {method: kalman, measurement_variance: 0.02}\n"
        "    probability: {method: sensor, clamp: [0.05, 0.97]}\n"
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        cfg_old = load_config(old)
    messages = [str(w.message) for w in caught if w.category is ConfigDeprecationWarning]
    assert len(messages) == 3  # one per old key
    assert any(
        "feature_types.face.position_method is deprecated; write position: "
        "{method: kalman, measurement_variance: 0.02}" in m for m in messages
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the new form reads without a warning
        cfg_new = load_config(new)
    assert cfg_old.model_dump() == cfg_new.model_dump()
    face = cfg_new.feature_types["face"]
    assert face.position.measurement_variance == 0.02
    assert face.probability.clamp == (0.05, 0.97)


def test_a_user_method_replaces_the_base_methods_parameters():
    from victimfusion.config import _merge

    base = {"feature_types": {"face": {"position": {"method": "kalman",
                                                    "measurement_variance": 0.5}}}}
    other = _merge(base, {"feature_types": {"face": {"position": {"method": "mean"}}}})
    assert other["feature_types"]["face"]["position"] == {"method": "mean"}
    same = _merge(base, {"feature_types": {"face": {"position": {"measurement_variance": 0.1}}}})
    assert same["feature_types"]["face"]["position"] == {"method": "kalman",
                                                         "measurement_variance": 0.1}


def test_verification_types_stay_static():
    cfg = load_config()
    v = cfg.feature_types["verified_victim"]
    assert v.position.method == "static" and v.probability.method == "static"
    assert not math.isnan(cfg.feature_types["face"].new_track_score)
