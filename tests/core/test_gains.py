"""Gains and time-domain specs of the error dynamics (5), checked against an independent RK4 integration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ctc.step_response
from ctc.exceptions import InvalidGain
from ctc.gains import (
    WN_MAX,
    WN_MIN,
    DiagonalGains,
    Gains,
    ResponseSpecs,
    gains_from_bandwidth,
    gains_from_overshoot_settling,
    gains_from_rise_time,
    gains_from_wn_zeta,
    normalized_settling_time,
    response_specs,
)
from ctc.step_response import ZETA_MAX, ZETA_MIN

ROUND_TRIP = settings(max_examples=60, deadline=None, derandomize=True)
zetas = st.floats(0.02, 20.0)
times = st.floats(1e-3, 1e3)
freqs = st.floats(1e-2, 1e3)


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b) / np.abs(b)))


# --------------------------------------------------------------------------------------------------------------
# An independent measurement: RK4 on (5) with e(0) = 1, de(0) = 0, crossings refined on the cubic Hermite
# interpolant of (e, de) between steps (interpolation error O(h^4)).


def simulate(kp: float, kd: float, steps_per_unit: int = 500):
    """RK4 of e'' = -kd e' - kp e from (1, 0), until no 2 % crossing can follow (bound independent of ctc)."""
    wn = math.sqrt(kp)
    zeta = kd / (2 * wn)
    h = 1.0 / (wn * steps_per_unit)
    # zeta < 1: |e| <= exp(-zeta wn t) / sqrt(1 - zeta^2), so |e| < 0.02 for ever after t_end.
    t_end = math.log(50 / math.sqrt(1 - zeta**2)) / (zeta * wn) * 1.05 if zeta < 1 else math.inf

    def f(e, de):
        return de, -kd * de - kp * e

    t, e, de = [0.0], [1.0], [0.0]
    while t[-1] < t_end and not (zeta >= 1 and e[-1] < 0.01):  # zeta >= 1: e decreases monotonically to 0
        x, v = e[-1], de[-1]
        k1 = f(x, v)
        k2 = f(x + h / 2 * k1[0], v + h / 2 * k1[1])
        k3 = f(x + h / 2 * k2[0], v + h / 2 * k2[1])
        k4 = f(x + h * k3[0], v + h * k3[1])
        e.append(x + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]))
        de.append(v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))
        t.append(t[-1] + h)
    return np.array(t), np.array(e), np.array(de)


def hermite(t, e, de, i, s):
    """Cubic Hermite interpolant of e on [t_i, t_i+1] at fraction s, and its derivative."""
    h = t[i + 1] - t[i]
    p0, p1, m0, m1 = e[i], e[i + 1], de[i] * h, de[i + 1] * h
    val = (2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * m0 + (-2 * s**3 + 3 * s**2) * p1 + (s**3 - s**2) * m1
    der = (
        (6 * s**2 - 6 * s) * p0 + (3 * s**2 - 4 * s + 1) * m0 + (-6 * s**2 + 6 * s) * p1 + (3 * s**2 - 2 * s) * m1
    ) / h
    return val, der


def refine(g, i, t):
    """The time in [t_i, t_i+1] where g(s) changes sign, by bisection in s."""
    lo, hi = 0.0, 1.0
    sign_lo = g(lo) > 0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if (g(mid) > 0) == sign_lo:
            lo = mid
        else:
            hi = mid
    return t[i] + 0.5 * (lo + hi) * (t[i + 1] - t[i])


def crossing(t, e, de, level, last=False):
    """First (or last) time e crosses level."""
    idx = np.flatnonzero(np.sign(e[:-1] - level) != np.sign(e[1:] - level))
    i = int(idx[-1] if last else idx[0])
    return refine(lambda s: hermite(t, e, de, i, s)[0] - level, i, t)


def measured_specs(kp: float, kd: float) -> dict[str, float]:
    """Overshoot [%], 10-90 % rise time [s] and 2 % settling time [s] measured on the RK4 response y = 1 - e."""
    t, e, de = simulate(kp, kd)
    rise = crossing(t, e, de, 0.1) - crossing(t, e, de, 0.9)
    settle = max(crossing(t, e, de, level, last=True) for level in (0.02, -0.02) if np.any(e < level) or level > 0)
    turns = np.flatnonzero((de[:-1] < 0) & (de[1:] >= 0))  # first minimum of e = first peak of y
    if turns.size == 0:
        overshoot = 0.0
        assert e.min() >= -1e-12
    else:
        i = int(turns[0])
        s = (refine(lambda s: hermite(t, e, de, i, s)[1], i, t) - t[i]) / (t[i + 1] - t[i])
        overshoot = -100.0 * hermite(t, e, de, i, s)[0]
    return {"overshoot_percent": overshoot, "rise_time_s": rise, "settling_time_s": settle}


# The zeta span under-, critically and over-damped responses and both sides of the first settling-time jump
# (a peak of exactly 2 % at zeta = 0.7797).
CASES = [(40.0, 0.05), (40.0, 0.3), (9.0, 0.6901), (40.0, 0.779), (40.0, 0.781), (40.0, 12.6 / (2 * math.sqrt(40)))]
CASES += [(2.5, 1.0), (40.0, 1.5), (100.0, 4.0)]


@pytest.mark.parametrize(("kp", "zeta"), CASES)
def test_response_specs_match_an_rk4_measurement(kp, zeta):
    """Overshoot, rise and settling time of response_specs equal those measured on an RK4 run of (5) to 1e-9."""
    kd = 2 * zeta * math.sqrt(kp)
    specs = response_specs(kp, kd)
    got = measured_specs(kp, kd)
    assert got["rise_time_s"] == pytest.approx(specs.rise_time_s[0], rel=1e-9)
    assert got["settling_time_s"] == pytest.approx(specs.settling_time_s[0], rel=1e-9)
    assert got["overshoot_percent"] == pytest.approx(specs.overshoot_percent[0], rel=1e-9, abs=1e-9)


def test_spec_functions_meet_their_specs_on_rk4():
    """Gains from (overshoot, t_s) and (t_r, zeta) give exactly those specs on an RK4 run (1e-9 relative)."""
    g = gains_from_overshoot_settling([10.0, 0.0, 1.5], [2.0, 0.5, 3.0])
    for j, (os_pct, ts) in enumerate([(10.0, 2.0), (0.0, 0.5), (1.5, 3.0)]):
        got = measured_specs(g.kp[j], g.kd[j])
        assert got["overshoot_percent"] == pytest.approx(os_pct, rel=1e-9, abs=1e-9)
        assert got["settling_time_s"] == pytest.approx(ts, rel=1e-9)
    g = gains_from_rise_time([0.3, 0.3], [0.5, 2.0])
    for j in range(2):
        assert measured_specs(g.kp[j], g.kd[j])["rise_time_s"] == pytest.approx(0.3, rel=1e-9)


@pytest.mark.parametrize("zeta", [0.1, 0.5, 1 / math.sqrt(2), 1.0, 3.0])
def test_bandwidth_is_the_half_power_frequency(zeta):
    """|H(j w)| = 1/sqrt(2) at the bandwidth asked of gains_from_bandwidth (and reported), above it below only."""
    bw = 3.0
    g = gains_from_bandwidth(bw, zeta)
    wn = math.sqrt(g.kp[0])
    assert g.kd[0] / (2 * wn) == pytest.approx(zeta, rel=1e-14)
    assert response_specs(g.kp, g.kd).bandwidth_rad_s[0] == pytest.approx(bw, rel=1e-12)

    def mag(w):
        s = 1j * np.asarray(w)
        return np.abs(wn**2 / (s**2 + 2 * zeta * wn * s + wn**2))

    assert mag(bw) == pytest.approx(1 / math.sqrt(2), rel=1e-12)
    w = np.linspace(0, 3 * bw, 3001)
    assert np.all(mag(w[w < 0.999 * bw]) > 1 / math.sqrt(2))
    assert np.all(mag(w[w > 1.001 * bw]) < 1 / math.sqrt(2))


# --------------------------------------------------------------------------------------------------------------
# The paper's numbers (errata item 1)


def test_paper_gains_from_wn_zeta():
    """Eq. (6) with wn = 5.6 rad/s, zeta = 1 gives kp = 31.36, kd = 11.2, not the printed 40 and 12.6."""
    g = gains_from_wn_zeta(5.6, 1.0)
    assert g.kp == pytest.approx([31.36], rel=1e-14)
    assert g.kd == pytest.approx([11.2], rel=1e-14)
    g = gains_from_wn_zeta(6.3246, 1.0)
    assert g.kp[0] == pytest.approx(40.0, abs=1e-3) and g.kd[0] == pytest.approx(12.65, abs=1e-3)


def test_paper_gains_back_to_wn_zeta():
    """The printed kp = 40, kd = 12.6 mean wn = sqrt(40) and zeta = 12.6/(2 sqrt 40) = 0.996; bandwidth != 5.6."""
    specs = response_specs([40.0, 40.0], [12.6, 12.6])
    assert specs.wn == pytest.approx([math.sqrt(40)] * 2, rel=1e-15)
    assert specs.zeta == pytest.approx([0.99612] * 2, abs=1e-5)
    gains = Gains.from_values(40.0, 12.6, 2)
    assert gains.wn == pytest.approx(specs.wn) and gains.zeta == pytest.approx(specs.zeta)
    # at zeta = 1 the -3 dB bandwidth is sqrt(sqrt(2) - 1) wn = 0.644 wn
    assert response_specs(31.36, 11.2).bandwidth_rad_s[0] == pytest.approx(5.6 * math.sqrt(math.sqrt(2) - 1), rel=1e-12)


# --------------------------------------------------------------------------------------------------------------
# Round trips specs -> gains -> specs


@ROUND_TRIP
@given(wn=freqs, zeta=zetas)
def test_round_trip_wn_zeta(wn, zeta):
    """wn, zeta -> kp, kd -> wn, zeta within 1e-12 relative."""
    specs = gains_from_wn_zeta(wn, zeta).specs()
    assert rel(specs.wn, wn) < 1e-12 and rel(specs.zeta, zeta) < 1e-12


@ROUND_TRIP
@given(os_pct=st.one_of(st.just(0.0), st.floats(1e-3, 95.0)), ts=times)
def test_round_trip_overshoot_settling(os_pct, ts):
    """Overshoot [%], 2 % settling time -> kp, kd -> the same overshoot and settling time within 1e-9 relative."""
    specs = gains_from_overshoot_settling(os_pct, ts).specs()
    assert rel(specs.settling_time_s, ts) < 1e-9
    assert specs.overshoot_percent[0] == pytest.approx(os_pct, rel=1e-9, abs=0.0)


@ROUND_TRIP
@given(tr=times, zeta=zetas)
def test_round_trip_rise_time(tr, zeta):
    """10-90 % rise time, zeta -> kp, kd -> the same rise time and zeta within 1e-9 relative."""
    specs = gains_from_rise_time(tr, zeta).specs()
    assert rel(specs.rise_time_s, tr) < 1e-9 and rel(specs.zeta, zeta) < 1e-12


@ROUND_TRIP
@given(bw=freqs, zeta=zetas)
def test_round_trip_bandwidth(bw, zeta):
    """-3 dB bandwidth, zeta -> kp, kd -> the same bandwidth and zeta within 1e-9 relative."""
    specs = gains_from_bandwidth(bw, zeta).specs()
    assert rel(specs.bandwidth_rad_s, bw) < 1e-9 and rel(specs.zeta, zeta) < 1e-12


def test_vectors_broadcast_per_joint():
    """A scalar spec is shared by every joint; vectors give one value per joint."""
    g = gains_from_wn_zeta([5.0, 6.0, 7.0], 1.0)
    assert g.kp == pytest.approx([25.0, 36.0, 49.0]) and g.kd == pytest.approx([10.0, 12.0, 14.0])
    assert g.to_gains().is_diagonal and g.to_gains().nv == 3
    assert gains_from_wn_zeta(5.0, 1.0).to_gains(nv=2).kp == pytest.approx(25.0 * np.eye(2))


def test_settling_time_jumps_where_a_peak_is_2_percent():
    """w_n t_s jumps at zeta* = -ln 0.02/sqrt(pi^2 + ln^2 0.02) (a peak of 2 %); 4/zeta is 40 % off there."""
    z_star = -math.log(0.02) / math.sqrt(math.pi**2 + math.log(0.02) ** 2)
    below, above = normalized_settling_time(z_star - 1e-9), normalized_settling_time(z_star + 1e-9)
    wd = math.sqrt(1 - z_star**2)
    assert below == pytest.approx(math.pi / wd, rel=1e-3)  # just below: the crossing sits at the first peak
    assert above < below - 1.0
    assert 4 / z_star == pytest.approx(5.13, abs=0.01) and abs(4 / z_star - above) / above > 0.3  # 4/zeta: 40 % off


# --------------------------------------------------------------------------------------------------------------
# Refused specs


@pytest.mark.parametrize(
    ("call", "name", "value"),
    [
        (lambda: gains_from_wn_zeta(0.0, 1.0), "wn", 0.0),
        (lambda: gains_from_wn_zeta([5.0, -1.0], 1.0), "wn", -1.0),
        (lambda: gains_from_wn_zeta(math.inf, 1.0), "wn", math.inf),
        (lambda: gains_from_wn_zeta(5.0, 0.0), "zeta", 0.0),
        (lambda: gains_from_wn_zeta(5.0, -0.5), "zeta", -0.5),
        (lambda: gains_from_wn_zeta(5.0, math.nan), "zeta", None),
        (lambda: gains_from_overshoot_settling(100.0, 1.0), "overshoot_percent", 100.0),
        (lambda: gains_from_overshoot_settling(-1.0, 1.0), "overshoot_percent", -1.0),
        (lambda: gains_from_overshoot_settling(5.0, 0.0), "settling_time_s", 0.0),
        (lambda: gains_from_rise_time(-0.1, 1.0), "rise_time_s", -0.1),
        (lambda: gains_from_bandwidth(math.nan, 1.0), "bandwidth_rad_s", None),
        (lambda: gains_from_wn_zeta([1.0, 2.0], [1.0, 1.0, 1.0]), "zeta", [1.0, 1.0, 1.0]),
        (lambda: gains_from_wn_zeta([[1.0]], 1.0), "wn", [[1.0]]),
        (lambda: gains_from_wn_zeta("fast", 1.0), "wn", "fast"),
        (lambda: response_specs(40.0, 0.0), "kd", 0.0),
        (lambda: response_specs(-40.0, 12.6), "kp", -40.0),
    ],
)
def test_impossible_specs_name_the_spec(call, name, value):
    """Each impossible spec raises InvalidGain naming that spec and carrying the offending value."""
    with pytest.raises(InvalidGain) as exc:
        call()
    assert exc.value.name == name and str(exc.value).startswith(f"invalid {name} = ")
    if value is None:
        assert math.isnan(exc.value.value)
    else:
        assert exc.value.value == value
    assert isinstance(exc.value, ValueError)


@pytest.mark.parametrize(
    ("call", "name", "words"),
    [
        (lambda: gains_from_wn_zeta(1.0, 1e-30), "zeta", "expected 1e-09 <= zeta <= 1e+09"),
        (lambda: gains_from_wn_zeta(1.0, 1e10), "zeta", "expected 1e-09 <= zeta <= 1e+09"),
        (lambda: gains_from_rise_time(0.2, [0.7, 1e-12]), "zeta", "joint 1: expected 1e-09 <= zeta"),
        (lambda: gains_from_bandwidth(5.0, 1e300), "zeta", "<= zeta <= 1e+09"),
        (lambda: gains_from_wn_zeta(1e200, 1.0), "wn", "expected 1e-100 <= wn <= 1e+100 [rad/s]"),
        (lambda: gains_from_wn_zeta(1e-300, 1.0), "wn", "expected 1e-100 <= wn <= 1e+100 [rad/s]"),
        (lambda: response_specs(1e-300, 1e-300), "kp", "expected 1e-200 <= kp <= 1e+200 [1/s²]"),
        (lambda: response_specs(1.0, 1e-300), "kd", "expected 2e-09 <= kd <= 2e+09 [1/s] (1e-09 <= zeta <= 1e+09)"),
        (lambda: response_specs(4.0, 1e300), "kd", "expected 4e-09 <= kd <= 4e+09 [1/s]"),
        (lambda: gains_from_overshoot_settling(99.99999999, 1.0), "overshoot_percent", "<= 99.9999996858 [%]"),
        (lambda: gains_from_overshoot_settling(5.0, 1e-300), "settling_time_s", "<= settling_time_s <= "),
        (lambda: gains_from_rise_time(1e300, 1.0), "rise_time_s", "3.35791e-100 <= rise_time_s <= 3.35791e+100"),
        (lambda: gains_from_bandwidth(1e-300, 1.0), "bandwidth_rad_s", "6.43594e-101 <= bandwidth_rad_s <= "),
    ],
)
def test_specs_outside_the_exact_range_are_refused_naming_it(call, name, words):
    """A spec needing ζ outside [1e-9, 1e9] or ω_n outside [1e-100, 1e100] rad/s raises InvalidGain with its range."""
    with pytest.raises(InvalidGain) as exc:
        call()
    assert exc.value.name == name and words in str(exc.value), str(exc.value)


@pytest.mark.parametrize("zeta", [ZETA_MIN, ZETA_MAX])
def test_specs_at_the_ends_of_the_range_are_right(zeta):
    """At ζ = 1e-9 the settling time is ln(50)/ζ within half a period (2π); at ζ = 1e9 it is 2ζ ln 50 to 1e-12."""
    specs = gains_from_wn_zeta(1.0, zeta).specs()
    if zeta < 1:
        assert abs(specs.settling_time_s[0] - math.log(50) / zeta) < 2 * math.pi
    else:
        assert specs.settling_time_s[0] == pytest.approx(2 * zeta * math.log(50), rel=1e-12)
    assert all(math.isfinite(v[0]) and v[0] >= 0 for v in specs.as_dict().values())


SPEC_FUNCTIONS = [gains_from_wn_zeta, gains_from_overshoot_settling, gains_from_rise_time, gains_from_bandwidth]
SPEC_FUNCTIONS += [response_specs]
#: Any double (NaN, ±inf, negative, subnormal), or one log-uniform over the doubles or over ζ's range and beyond.
any_float = st.one_of(
    st.floats(), st.floats(-330.0, 308.0).map(lambda e: 10.0**e), st.floats(-12.0, 12.0).map(lambda e: 10.0**e)
)
#: Evaluations of the step response for one joint's spec -> gains -> specs: up to two rise-time solves (measured
#: ≤ 169 evaluations each over 1e-9 ≤ ζ ≤ 1e9) and two settling-time solves (≤ 87 each).
MAX_EVALUATIONS = 520


@settings(max_examples=400, deadline=None, derandomize=True)
@given(which=st.sampled_from(SPEC_FUNCTIONS), a=any_float, b=any_float)
def test_any_spec_returns_or_refuses_after_bounded_work(which, a, b):
    """Any pair of floats gives specs or InvalidGain, after at most 520 evaluations of the step response."""
    count = [0]
    evaluate = ctc.step_response.one_minus_y

    def counted(wn_t: float, zeta: float) -> float:
        count[0] += 1
        if count[0] > MAX_EVALUATIONS:
            raise AssertionError(f"{which.__name__}({a!r}, {b!r}): over {MAX_EVALUATIONS} evaluations")
        return evaluate(wn_t, zeta)

    with pytest.MonkeyPatch.context() as m:
        m.setattr(ctc.step_response, "one_minus_y", counted)
        try:
            result = which(a, b)
        except InvalidGain:
            return
        specs = result if isinstance(result, ResponseSpecs) else result.specs()
    values = specs.as_dict()
    assert all(math.isfinite(v[0]) for v in values.values()), values
    assert WN_MIN <= values["wn"][0] <= WN_MAX and ZETA_MIN <= values["zeta"][0] <= ZETA_MAX


# --------------------------------------------------------------------------------------------------------------
# Gains matrices


def test_from_values_scalar_vector_matrix():
    """A scalar is kp*I, a vector is diag(kp), a matrix is kept; the arrays are read-only."""
    full = np.array([[40.0, 5.0], [5.0, 30.0]])
    g = Gains.from_values(40.0, [12.0, 11.0], 2)
    assert np.array_equal(g.kp, 40.0 * np.eye(2)) and np.array_equal(g.kd, np.diag([12.0, 11.0]))
    assert g.is_diagonal and g.as_dict() == {"kp": [40.0, 40.0], "kd": [12.0, 11.0]}
    with pytest.raises(ValueError):
        g.kp[0, 0] = 1.0
    c = Gains.from_values(full, 12.0, 2)
    assert not c.is_diagonal and c.as_dict() == {"kp": full.tolist(), "kd": [[12.0, 0.0], [0.0, 12.0]]}
    with pytest.raises(InvalidGain, match="diagonal gains only") as exc:
        _ = c.wn
    assert exc.value.name == "kp"


@pytest.mark.parametrize(
    ("kp", "kd", "name", "words"),
    [
        ([40.0, 40.0, 40.0], 12.0, "kp", "shape (2,) or (2, 2) for nv = 2, got (3,)"),
        (40.0, np.ones((2, 3)), "kd", "got (2, 3)"),
        (40.0, [12.0, math.nan], "kd", "finite"),
        ([40.0, 0.0], 12.0, "kp", "joint 1: diagonal entry must be > 0"),
        (40.0, [-1.0, 12.0], "kd", "joint 0: diagonal entry must be > 0"),
        ([[40.0, 1.0], [0.0, 40.0]], 12.0, "kp", "symmetric"),
        ([[1.0, 2.0], [2.0, 1.0]], 12.0, "kp", "expected a positive definite matrix, got smallest eigenvalue -1"),
        (40.0, "high", "kd", "expected a number"),
    ],
)
def test_gains_validation_names_gain_and_value(kp, kd, name, words):
    """Bad gains raise InvalidGain with the gain's name, the offending value and expected vs got."""
    with pytest.raises(InvalidGain) as exc:
        Gains.from_values(kp, kd, 2)
    assert exc.value.name == name
    assert words in str(exc.value)
    assert str(exc.value).startswith(f"invalid {name} = ")


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["diagonal", "symmetric", "any"]))
def test_a_gain_matrix_is_accepted_exactly_when_it_is_finite_symmetric_and_positive_definite(seed, shape):
    """A gain matrix is accepted (read-only) iff finite, symmetric, with a positive diagonal and eigenvalues.

    Diagonal, symmetric and arbitrary matrices with NaN, inf, zeros and negative entries; the definition is
    computed here.
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 5))
    k = rng.choice([-1.0, 0.0, 0.5, 3.0, 40.0, np.nan, np.inf], size=(n, n), p=[0.1, 0.2, 0.2, 0.2, 0.2, 0.05, 0.05])
    if shape == "diagonal":
        k = np.diag(np.diag(k))
    elif shape == "symmetric":
        k = np.triu(k) + np.triu(k, 1).T
    finite = bool(np.all(np.isfinite(k)))
    good = finite and np.all(np.diag(k) > 0) and np.array_equal(k, k.T) and np.linalg.eigvalsh(k)[0] > 0
    if good:
        g = Gains(k, np.eye(n))
        assert np.array_equal(g.kp, k) and not g.kp.flags.writeable
    else:
        with pytest.raises(InvalidGain):
            Gains(k, np.eye(n))


def test_direct_constructor_validates_too():
    """Gains(kp, kd) refuses a non-square kp and a kd of another size."""
    with pytest.raises(InvalidGain, match="square"):
        Gains(np.ones(2), np.eye(2))
    with pytest.raises(InvalidGain, match=r"expected shape \(2, 2\), got \(3, 3\)"):
        Gains(np.eye(2), np.eye(3))


def test_diagonal_gains_specs_equal_gains_specs():
    """DiagonalGains.to_gains().response_specs() equals response_specs of the vectors."""
    d = DiagonalGains(np.array([40.0, 30.0]), np.array([12.6, 9.0]))
    a, b = d.to_gains().response_specs(), d.specs()
    assert a.as_dict() == b.as_dict()
