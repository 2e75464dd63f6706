"""The MacPherson model: parameters, linearization, enclosures, stability, skyhook."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from mpmath import mp, mpf

from ivexpm import Interval, MacPherson
from ivexpm.models import DEFAULTS, PHYSICAL
from ivexpm.tight import function_family
from model_oracle import matrices_mp

# --- rigorous constants -------------------------------------------------------


@pytest.mark.parametrize("x", [0.0, 1e-8, 0.1, -0.3, 0.5, 1.0, math.radians(85), 2.5, -3.1, 7.9])
def test_sin_cos_enclose_40_digit_values(x: float) -> None:
    with mp.workdps(40):
        for f, ref in ((Interval.sin, mp.sin), (Interval.cos, mp.cos)):
            r = f(Interval(x))
            exact = ref(mpf(x))
            assert mpf(r.lo) <= exact <= mpf(r.hi)
            assert r.wid <= 1e-15  # a few float steps at most


def test_sin_cos_of_an_exact_sum_and_of_wide_and_huge_intervals() -> None:
    a, b = math.radians(75), math.radians(10)
    with mp.workdps(40):
        exact = mp.sin(mpf(a) + mpf(b))  # not sin(a + b rounded)
        r = (Interval(a) + b).sin()
        assert mpf(r.lo) <= exact <= mpf(r.hi)
        # Intervals that hold extremes, and large arguments: sampled values inside.
        for lo, hi in ((0.5, 2.0), (-4.0, 4.0), (3.0, 3.3), (1e6, 1e6 + 0.5), (100.0, 100.0)):
            s, c = Interval(lo, hi).sin(), Interval(lo, hi).cos()
            for k in range(11):
                y = mpf(lo) + (mpf(hi) - mpf(lo)) * k / 10
                assert mpf(s.lo) <= mp.sin(y) <= mpf(s.hi), (lo, hi, k)
                assert mpf(c.lo) <= mp.cos(y) <= mpf(c.hi), (lo, hi, k)
            assert -1.0 <= s.lo and s.hi <= 1.0
        assert Interval(0.5, 2.0).sin().hi == 1.0  # sin reaches 1 at pi/2 inside


# --- monotone enclosures ----------------------------------------------------------


def test_monotone_enclosure_is_the_exact_hull() -> None:
    # f(m, k) = m / (m + k) over [1, 2] x [3, 4]: the hull is [1/5, 2/5] exactly.
    box = function_family(lambda p: [[p[0] / (p[0] + p[1])]], [1, 3], [2, 4]).box
    r = Interval(box.lo[0, 0], box.hi[0, 0])
    assert Fraction(r.lo) <= Fraction(1, 5) <= Fraction(r.hi)
    assert Fraction(r.lo) <= Fraction(2, 5) <= Fraction(r.hi)
    assert r.wid <= 0.2 + 1e-15


def test_monotone_enclosure_keeps_non_monotone_parameters() -> None:
    # x (1 - x) on [0, 1] is not monotone; the enclosure still contains 1/4.
    box = function_family(lambda p: [[p[0] * (1.0 - p[0])]], [0.0], [1.0]).box
    r = Interval(box.lo[0, 0], box.hi[0, 0])
    assert r.contains(0.25) and r.contains(0.0)


# --- parameters --------------------------------------------------------------------


def test_defaults_and_attributes() -> None:
    m = MacPherson.paper()
    for name, value in DEFAULTS.items():
        assert getattr(m, name) == value
    assert m.uncertain == {}


def test_paper_uncertain_box() -> None:
    m = MacPherson.paper_uncertain()
    expected = {
        "ms": (498.5, 501.5),
        "mu": (24.975, 25.025),
        "ks": (19960.0, 20040.0),
        "kt": (199200.0, 200800.0),
        "cp": (1990.0, 2010.0),
    }
    assert m.uncertain.keys() == expected.keys()
    for name, bounds in expected.items():
        assert m.uncertain[name] == pytest.approx(bounds, rel=1e-15)
    assert isinstance(m.ms, Interval)


def test_paper_active() -> None:
    assert MacPherson.paper_active().c_sky == 800.0
    assert MacPherson.paper_active(uncertain=True).uncertain == {"c_sky": (784.0, 816.0)}


def test_parameters_accept_tuples_and_intervals() -> None:
    a = MacPherson(ks=(1.0, 2.0))
    b = MacPherson(ks=Interval(1.0, 2.0))
    assert a.ks == b.ks == Interval(1.0, 2.0)
    assert a.replace(ks=3.0).ks == 3.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"ms": -1.0}, "ms must be positive"),
        ({"mu": 0.0}, "mu must be positive"),
        ({"ks": (0.0, 1.0)}, "ks must be positive"),
        ({"kt": (2.0, 1.0)}, "kt: lower bound 2.0 exceeds upper bound 1.0"),
        ({"cp": float("nan")}, "cp must not be NaN"),
        ({"c_sky": (math.nan, 1.0)}, "c_sky must not be NaN"),
        ({"cp": -1.0}, "cp must be non-negative"),
        ({"ms": math.inf}, "ms must be finite"),
        ({"spring": 1.0}, "unknown parameter 'spring'"),
        ({"lC": 0.0}, "lC must be positive"),
        ({"alpha": 4.0}, "alpha must lie in"),
        ({"theta0": 2.0}, "theta0 must lie in"),
        ({"ks": (1.0, 2.0, 3.0)}, "ks must be a float or a"),
    ],
)
def test_bad_parameters_raise_value_error_naming_them(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        MacPherson(**kwargs)


def test_wrong_types_raise_type_error() -> None:
    with pytest.raises(TypeError, match="ms must be a real number"):
        MacPherson(ms="heavy")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="lA is geometry"):
        MacPherson(lA=(0.6, 0.7))


def test_models_are_immutable() -> None:
    with pytest.raises(AttributeError):
        MacPherson().ms = 1.0  # type: ignore[misc]


# --- the linearization ---------------------------------------------------------------


def _jacobian(model: MacPherson) -> tuple[np.ndarray, np.ndarray]:
    """Central differences of the nonlinear model at equilibrium: (A, [B1 B2 B3])."""
    n = np.zeros(4)
    A = np.zeros((4, 4))
    for j in range(4):
        h = 1e-7 * (1.0 if j in (0, 2) else 10.0)
        e = np.zeros(4)
        e[j] = h
        A[:, j] = (model.rhs(n + e) - model.rhs(n - e)) / (2 * h)
    B = np.zeros((4, 3))
    for j, (name, h) in enumerate((("f_a", 1e-2), ("z_r", 1e-7), ("f_d", 1e-2))):
        B[:, j] = (model.rhs(n, **{name: h}) - model.rhs(n, **{name: -h})) / (2 * h)
    return A, B


GEOMETRIES = [
    {},
    {"theta0": 0.0},
    {"theta0": -0.2, "alpha": 1.1, "lA": 0.5, "lB": 0.25, "lC": 0.4},
    {"c_sky": 800.0},
]


@pytest.mark.parametrize("changes", GEOMETRIES)
def test_linearization_matches_finite_differences(changes: dict) -> None:
    model = MacPherson(**changes)
    ss = model.state_space()
    fd_A, fd_B = _jacobian(model)
    for ours, fd in ((ss.A.mid, fd_A), (np.hstack([ss.B1.mid, ss.B2.mid, ss.B3.mid]), fd_B)):
        scale = np.abs(fd).max(axis=1, keepdims=True)
        assert np.all(np.abs(ours - fd) <= 1e-6 * scale)


def test_passive_column_of_body_velocity_is_zero() -> None:
    A = MacPherson.paper_uncertain().state_space().A
    assert np.all(A.lo[[1, 3], 1] == 0.0) and np.all(A.hi[[1, 3], 1] == 0.0)


def test_theta0_zero_removes_a21() -> None:
    A = MacPherson(theta0=0.0).state_space().A
    assert A.lo[1, 0] == A.hi[1, 0] == 0.0


def test_point_model_is_point_valued_up_to_rounding() -> None:
    ss = MacPherson.paper().state_space()
    for M in (ss.A, ss.B1, ss.B2, ss.B3):
        assert np.all(M.wid <= 1e-13 * np.abs(M.mid))


@pytest.mark.parametrize(
    "model",
    [
        MacPherson.paper(),
        MacPherson.paper_uncertain(),
        MacPherson.paper_active(uncertain=True),
        MacPherson(ks=(18e3, 22e3), kt=(1.8e5, 2.2e5), ms=(450, 550), mu=(20, 30), cp=(1e3, 3e3)),
    ],
)
def test_sampled_parameters_lie_inside_the_interval_matrices(model: MacPherson) -> None:
    ss = model.state_space()
    rng = np.random.default_rng(7)
    box = model.uncertain
    points = list(model.vertices()) + [
        {n: rng.uniform(lo, hi) for n, (lo, hi) in box.items()} for _ in range(30)
    ]
    for point in points:
        values = {n: (point[n] if n in point else getattr(model, n)) for n in PHYSICAL}
        A, B2 = matrices_mp(model, values)
        for i in range(4):
            assert mpf(ss.B2.lo[i, 0]) <= B2[i] <= mpf(ss.B2.hi[i, 0])
            for j in range(4):
                assert mpf(ss.A.lo[i, j]) <= A[i][j] <= mpf(ss.A.hi[i, j]), (i, j, point)


def test_enclosure_is_the_vertex_hull_on_the_paper_box() -> None:
    # No needless widening: each entry's width is the spread over the vertices,
    # up to rounding.
    model = MacPherson.paper_uncertain()
    A = model.state_space().A
    mats = np.array([model.point_matrices(v)[0] for v in model.vertices()])
    spread = mats.max(axis=0) - mats.min(axis=0)
    rows = [1, 3]
    assert np.all(A.wid[rows] <= spread[rows] * (1 + 1e-9) + 1e-12 * np.abs(A.mid[rows]))


# --- dynamics ---------------------------------------------------------------------------


def test_passive_system_is_stable_over_the_box() -> None:
    model = MacPherson.paper_uncertain()
    for vertex in model.vertices():
        A, _ = model.point_matrices(vertex)
        assert np.linalg.eigvals(A).real.max() < -1.0


def test_skyhook_damps_the_body_mode() -> None:
    def body_decay(model: MacPherson) -> float:
        ev = np.linalg.eigvals(model.point_matrices()[0])
        body = ev[np.argmin(np.abs(ev.imag))]  # the slow, body mode
        return -float(body.real)

    assert body_decay(MacPherson.paper_active()) > 1.3 * body_decay(MacPherson.paper())
