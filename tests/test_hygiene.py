"""API hygiene (issue 13, items 3, 10, 11, 12): bounded sizes, huge ints, strict
types, singular families, huge boxes, caller's arrays, value equality, reprs,
pickling and deep copies."""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle
import warnings
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from mpmath import mp, mpf

import ivexpm
from ivexpm import Envelope, Interval, IntervalMatrix, MacPherson, _core, expm, simulate
from ivexpm._validate import count, flag, real
from ivexpm.cli import POINTS_LIMIT, main
from ivexpm.inputs import SNAP, Sine, Step, check_road
from ivexpm.reproduce import SAMPLES_LIMIT, run
from ivexpm.sampling import N_RANDOM_LIMIT, _uniform, sample
from ivexpm.tight import (
    SPLITS_LIMIT,
    TAYLOR_LEVELS_LIMIT,
    TAYLOR_PIECES_LIMIT,
    affine_family,
    centre_radius,
    enclose,
    function_family,
)

A = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
HUGE = (2**70, 10**400)


def bits(x: Any) -> Any:
    return np.asarray(x, dtype=np.float64).view(np.uint64)


def same_bounds(a: Envelope, b: Envelope) -> bool:
    return np.array_equal(bits(a.lo), bits(b.lo)) and np.array_equal(bits(a.hi), bits(b.hi))


# --- size-like arguments: integers only, each with an upper bound ---------------------


@pytest.mark.parametrize("value", [3, np.int64(3), np.uint8(3), np.int32(3), np.array(3)])
def test_count_accepts_python_and_numpy_integers(value: Any) -> None:
    assert count(value, "order", 10) == 3 and type(count(value, "order", 10)) is int


@pytest.mark.parametrize("value", [True, np.True_, 2.0, np.float64(2.0), "2", None, 1j])
def test_count_refuses_bools_floats_and_others_with_type_error(value: Any) -> None:
    with pytest.raises(TypeError, match="order must be an integer"):
        count(value, "order", 10)


@pytest.mark.parametrize(
    "value, message",
    [
        (11, "at most 10, got 11"),
        (2**70, "at most 10, got 1180591620717411303424"),
        (10**400, "at most 10, got an integer of 401 digits"),
        (10**5000, "at most 10, got an integer of 5001 digits"),  # str() refuses it
        (-1, "non-negative, got -1"),
        (-(10**400), "non-negative, got a negative integer of 401 digits"),
    ],
    ids=["11", "2**70", "10**400", "10**5000", "-1", "-10**400"],
)
def test_count_refuses_out_of_range_with_value_error_naming_value_and_bound(
    value: int, message: str
) -> None:
    with pytest.raises(ValueError) as exc:
        count(value, "order", 10)
    assert str(exc.value) == f"order must be {message}"


def test_expm_order_and_squarings_have_the_core_limits() -> None:
    with pytest.raises(ValueError, match=f"order must be at most {_core.MAX_ORDER}, got 4097"):
        expm(A, order=_core.MAX_ORDER + 1)
    for value in HUGE:
        with pytest.raises(ValueError, match="order must be at most"):
            expm(A, order=value)
        with pytest.raises(ValueError, match="squarings must be at most"):
            expm(A, squarings=value)
    with pytest.raises(ValueError, match="order must be non-negative"):
        expm(A, order=-(10**400))
    # The limits themselves are accepted (and fast), numpy integers too.
    E = expm(A, order=_core.MAX_ORDER)
    assert E.contains([[math.exp(-8), 0.0], [(math.exp(2) - math.exp(-8)) / 10, math.exp(2)]])
    assert expm(A, order=np.int64(30), squarings=np.uint8(4)) == expm(A, order=30, squarings=4)


@pytest.mark.parametrize(
    "name, limit",
    [
        ("splits", SPLITS_LIMIT),
        ("taylor_levels", TAYLOR_LEVELS_LIMIT),
        ("taylor_pieces", TAYLOR_PIECES_LIMIT),
    ],
)
def test_simulate_size_arguments_have_limits(name: str, limit: int) -> None:
    m = MacPherson.paper()  # a point model: nothing slow happens before the fix either
    for value in (limit + 1, *HUGE):
        with pytest.raises(ValueError, match=f"{name} must be at most {limit}"):
            simulate(m, [0.0, 0.5], x0=SNAP, **{name: value})
        fam = function_family(lambda p: [[-p[0]]], [1.0], [2.0])
        with pytest.raises(ValueError, match=f"{name} must be at most {limit}"):
            enclose(fam, np.array([1.0]), np.eye(1), **{name: value})
    with pytest.raises(TypeError, match=f"{name} must be an integer"):
        simulate(m, [0.0, 0.5], x0=SNAP, **{name: np.float64(1.0)})


def words(doc: str | None) -> str:
    return " ".join((doc or "").split())


def test_limits_are_documented_with_their_values() -> None:
    doc = words(simulate.__doc__)
    for name, value in (
        ("SPLITS_LIMIT", SPLITS_LIMIT),
        ("TAYLOR_LEVELS_LIMIT", TAYLOR_LEVELS_LIMIT),
        ("TAYLOR_PIECES_LIMIT", TAYLOR_PIECES_LIMIT),
    ):
        assert f"{name}` ({value})" in doc
    assert f"MAX_ORDER`` ({_core.MAX_ORDER})" in words(expm.__doc__)
    assert f"MAX_SQUARINGS`` ({_core.MAX_SQUARINGS};" in words(expm.__doc__)
    assert f"N_RANDOM_LIMIT` ({N_RANDOM_LIMIT:_})" in words(sample.__doc__)


def test_simulate_accepts_numpy_integer_sizes() -> None:
    m = MacPherson.paper_uncertain()
    t = [0.0, 0.5, 1.0]
    env = simulate(m, t, x0=SNAP, splits=np.int64(1), taylor_levels=np.int32(1))
    assert same_bounds(env, simulate(m, t, x0=SNAP, splits=1, taylor_levels=1))


def test_sample_n_random_has_a_limit_and_strict_types() -> None:
    m = MacPherson.paper_uncertain()
    for value in (N_RANDOM_LIMIT + 1, *HUGE):
        with pytest.raises(ValueError, match=f"n_random must be at most {N_RANDOM_LIMIT}"):
            sample(m, [0.0, 1.0], x0=SNAP, n_random=value)
    with pytest.raises(ValueError, match="n_random must be non-negative"):
        sample(m, [0.0, 1.0], x0=SNAP, n_random=-1)
    with pytest.raises(TypeError, match="n_random must be an integer"):
        sample(m, [0.0, 1.0], x0=SNAP, n_random=2.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="vertices must be True or False"):
        sample(m, [0.0, 1.0], x0=SNAP, vertices="no")  # type: ignore[arg-type]
    s = sample(m, [0.0, 1.0], x0=SNAP, n_random=np.int64(3))
    assert s.trajectories.shape == (2**5 + 3, 2, 4)


def test_reproduce_run_samples_have_a_limit() -> None:
    with pytest.raises(ValueError, match=f"n_random must be at most {SAMPLES_LIMIT}"):
        run(np.array([0.0, 1.0]), n_random=SAMPLES_LIMIT + 1)


@pytest.mark.parametrize(
    "args",
    [
        ["--samples", str(SAMPLES_LIMIT + 1)],
        ["--samples", str(10**400)],
        ["--points", str(POINTS_LIMIT + 1)],
        ["--points", str(10**400)],
    ],
)
def test_cli_sizes_have_limits(args: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", *args])
    assert exc.value.code == 2
    assert f"{args[0]} must be at most" in capsys.readouterr().err


# --- huge Python ints: ValueError naming the argument, never OverflowError --------------


@pytest.mark.parametrize(
    "make, pattern",
    [
        (lambda: expm(A, 10**400), "t = an integer of 401 digits is too large"),
        (lambda: expm(A, -(10**400)), "t = a negative integer of 401 digits"),
        (lambda: expm(A, order=2**70), "order must be at most 4096"),
        (lambda: Step(10**400), "height = an integer"),
        (lambda: Sine(0.02, 10**400), "omega = an integer"),
        (lambda: MacPherson(ks=10**400), "ks = an integer"),
        (lambda: MacPherson(kt=(1.0, 10**400)), "kt = an integer"),
        (lambda: MacPherson(lA=10**400), "lA = an integer"),
        (lambda: real(-(10**400), "x"), "x = a negative integer"),
    ],
)
def test_huge_ints_give_value_errors(make: Any, pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        make()


def test_real_is_strict_about_types() -> None:
    assert real(np.float32(0.5), "x") == 0.5 and real(3, "x") == 3.0
    for bad in (True, np.False_, "1", 1j, None):
        with pytest.raises(TypeError, match="x must be a real number"):
            real(bad, "x")


# --- strict flags and inputs ------------------------------------------------------------


@pytest.mark.parametrize("name", ["second_order", "tube", "progress"])
@pytest.mark.parametrize("value", ["no", 0, 1.0, [], "False"])
def test_simulate_flags_accept_only_bools(name: str, value: Any) -> None:
    with pytest.raises(TypeError, match=f"{name} must be True or False, got"):
        simulate(MacPherson.paper(), [0.0, 0.5], x0=SNAP, **{name: value})


def test_simulate_flags_accept_numpy_bools_and_none() -> None:
    m = MacPherson.paper_uncertain()
    t = [0.0, 0.5]
    ref = simulate(m, t, x0=SNAP, second_order=False)
    assert same_bounds(simulate(m, t, x0=SNAP, second_order=np.False_), ref)
    assert same_bounds(simulate(m, t, x0=SNAP, second_order=None), simulate(m, t, x0=SNAP))
    assert simulate(m, t, x0=SNAP, tube=np.True_).tube
    assert flag(np.True_, "x") is True


@pytest.mark.parametrize("road", ["sine", 0.02, Sine, (0.02, 10.0)])
def test_a_road_that_is_not_an_input_is_a_type_error(road: Any) -> None:
    pattern = r"road must be None, an ivexpm.inputs.Step or Sine, or an object with a dynamics"
    with pytest.raises(TypeError, match=pattern):
        simulate(MacPherson.paper(), [0.0, 0.5], road=road)
    with pytest.raises(TypeError, match=pattern):
        sample(MacPherson.paper(), [0.0, 0.5], road=road)


def test_any_object_with_dynamics_is_a_road() -> None:
    class Ramp:
        """u = w_0 with w_0' = w_1, w_1' = 0: the ramp 0.01 t (the Input protocol)."""

        def dynamics(self) -> tuple[np.ndarray, np.ndarray]:
            return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 0.01])

    assert check_road(None) is None
    road = Ramp()
    assert check_road(road) is road
    env = simulate(MacPherson.paper(), [0.0, 0.5, 1.0], road=road)
    assert env.bounded and env.hi[-1, 0] > 0


# --- families: real arrays only, entries that are numbers, singular functions ----------


@pytest.mark.parametrize(
    "args, pattern",
    [
        (([[1j]], [[[1.0]]], [0.0], [1.0]), "A0 must be real, got complex"),
        ((np.array([[1.0 + 0j]]), [[[1.0]]], [0.0], [1.0]), "A0 must be real, got complex"),
        (([[1.0]], [np.array([[1.0 + 2j]])], [0.0], [1.0]), r"terms\[0\] must be real"),
        (([["a"]], [[[1.0]]], [0.0], [1.0]), "A0 must hold real numbers"),
        (([[1.0]], [np.array([["1.5"]])], [0.0], [1.0]), r"terms\[0\] must hold real"),
        ((np.array([[object()]]), [[[1.0]]], [0.0], [1.0]), "A0 must hold real numbers"),
        (([[1.0]], [[[1.0]]], [0j], [1.0]), "lo must be real"),
        (([[1.0]], [[[1.0]]], [0.0], ["1"]), "hi must"),
        (([[1.0]], "terms", [0.0], [1.0]), "terms must be a sequence"),
    ],
)
def test_affine_family_refuses_complex_string_and_object_arrays(
    args: tuple[Any, ...], pattern: str
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning on the way either
        with pytest.raises(TypeError, match=pattern):
            affine_family(*args)


def test_affine_family_refuses_non_finite_matrices() -> None:
    with pytest.raises(ValueError, match=r"terms\[0\]\[0, 1\] = inf is not finite"):
        affine_family(np.zeros((2, 2)), [[[0.0, np.inf], [0.0, 0.0]]], [0.0], [1.0])
    with pytest.raises(ValueError, match=r"A0\[1, 0\] = nan is not finite"):
        affine_family([[0.0, 0.0], [np.nan, 0.0]], [np.eye(2)], [0.0], [1.0])


@pytest.mark.parametrize("cell", ["1.5", None, 1j, True, [1.0], object()])
def test_function_family_refuses_cells_that_are_not_numbers(cell: Any) -> None:
    with pytest.raises(TypeError, match=r"f\(box\)\[0, 1\] is a .*not a number"):
        function_family(lambda p: [[-p[0], cell], [0.0, -1.0]], [1.0], [2.0])


def test_function_family_refuses_ints_beyond_the_floats() -> None:
    with pytest.raises(ValueError, match=r"f\(box\)\[0, 0\] = an integer of 401 digits"):
        function_family(lambda p: [[10**400]], [1.0], [2.0])


def test_function_family_accepts_numeric_constants_and_encloses_them() -> None:
    big = 2**53 + 1  # not a float: enclosed, not rounded
    quarter = np.longdouble(1) / np.longdouble(3)
    fam = function_family(lambda p: [[-p[0], big], [np.int64(0), quarter]], [1.0], [2.0])
    box = fam.box
    assert Fraction(box.lo[0, 1]) <= big <= Fraction(box.hi[0, 1])
    assert box.lo[1, 1] <= quarter <= box.hi[1, 1] and box.lo[1, 1] < box.hi[1, 1]


def test_a_singular_function_family_names_f() -> None:
    with pytest.raises(ValueError, match=r"f is singular on the box: f\(box\)\[0, 0\]"):
        function_family(lambda p: [[-1 / p[0]]], [-1.0], [1.0])
    # Bounded on the box, but undefined at its centre: 0 / [0, 0] is empty.
    with pytest.raises(ValueError, match="f could not be evaluated .* singular"):
        function_family(lambda p: [[0 / p[0] - 1.0]], [-1.0], [1.0])
    # A function that is fine on the box is unaffected.
    fam = function_family(lambda p: [[-1 / p[0]]], [1.0], [2.0])
    lo, hi = enclose(fam, np.array([1.0]), np.eye(1))
    assert lo[0, 0, 0] <= math.exp(-1 / 1.5) <= hi[0, 0, 0]


def test_function_family_box_errors_name_the_entry() -> None:
    with pytest.raises(ValueError, match=r"lo <= hi: lo\[1\] = 2.0 > hi\[1\] = 1.0"):
        function_family(lambda p: [[-p[0]]], [0.0, 2.0], [1.0, 1.0])
    with pytest.raises(ValueError, match=r"finite: hi\[0\] = inf"):
        function_family(lambda p: [[-p[0]]], [0.0], [np.inf])
    with pytest.raises(TypeError, match="lo must be real"):
        function_family(lambda p: [[-p[0]]], [1j], [1.0])


# --- boxes whose centre would overflow -----------------------------------------------


@pytest.mark.parametrize(
    "lo, hi",
    [
        (1e308, 1.7e308),
        (-1.7e308, 1.7e308),
        (-1.7e308, -1e308),
        (5e-324, 5e-324),
        (-5e-324, 5e-324),
        (5e-324, 1.5e-323),
        (0.1, 0.7),
        (-0.0, 0.0),
    ],
)
def test_centre_radius_covers_the_box_without_overflow(lo: float, hi: float) -> None:
    c, r = centre_radius(np.array([lo]), np.array([hi]))
    assert np.isfinite(c).all() and np.isfinite(r).all()
    c0, r0 = Fraction(c[0]), Fraction(r[0])
    assert Fraction(lo) <= c0 <= Fraction(hi)
    assert c0 - r0 <= Fraction(lo) and Fraction(hi) <= c0 + r0


def test_centre_is_the_old_centre_where_that_was_finite() -> None:
    rng = np.random.default_rng(13)
    lo = rng.normal(size=1000) * 10.0 ** rng.integers(-300, 300, 1000)
    hi = lo + np.abs(rng.normal(size=1000)) * 10.0 ** rng.integers(-300, 300, 1000)
    ok = np.isfinite(hi)
    c, r = centre_radius(lo[ok], hi[ok])
    assert np.array_equal(bits(c), bits(0.5 * (lo[ok] + hi[ok])))
    assert np.array_equal(bits(r), bits(np.nextafter(np.maximum(hi[ok] - c, c - lo[ok]), np.inf)))


def scalar_exp_range(lo: float, hi: float, t: float) -> tuple[mpf, mpf]:
    """exp(a t) for a = p 1e-308 - 2 at p = lo and p = hi (monotone in p), 40 digits."""
    with mp.workdps(40):
        return tuple(mp.exp((mpf(p) * mpf(1e-308) - 2) * t) for p in (lo, hi))  # type: ignore[return-value]


# Radii near 1e308 overflow when squared inside the second-order terms: those
# bounds become infinite, and are intersected away, but numpy warns.
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@pytest.mark.parametrize("make", ["function", "affine"])
def test_a_huge_parameter_box_works(make: str) -> None:
    lo, hi = 1e308, 1.7e308
    if make == "function":
        fam = function_family(lambda p: [[p[0] * 1e-308 - 2.0]], [lo], [hi])
    else:
        fam = affine_family([[-2.0]], [[[1e-308]]], [lo], [hi])
    times = np.array([0.5, 1.0, 3.0])
    low, high = enclose(fam, times, np.eye(1))
    assert np.isfinite(low).all() and np.isfinite(high).all()
    for k, t in enumerate(times):
        a, b = scalar_exp_range(lo, hi, float(t))
        assert mpf(low[k, 0, 0]) <= a and b <= mpf(high[k, 0, 0])
        assert high[k, 0, 0] - low[k, 0, 0] < 1.01 * float(b - a) + 1e-15


def test_a_huge_model_box_has_a_finite_nominal() -> None:
    m = MacPherson(ms=(1e308, 1.7e308))
    assert 1e308 <= m.nominal.ms <= 1.7e308


def test_samples_of_a_huge_box_stay_inside_it() -> None:
    lo = np.array([1e308, -1.7e308, -1.7e308, 5e-324, 2.0])
    hi = np.array([1.7e308, 1.7e308, -1e308, 5e-324, 2.0])
    u = np.random.default_rng(1).random((1000, lo.size))
    x = _uniform(lo, hi, u)
    assert np.isfinite(x).all() and (lo <= x).all() and (x <= hi).all()
    assert x[:, 1].min() < -1e308 and x[:, 1].max() > 1e308  # spread over the box
    assert (x[:, 3] == 5e-324).all() and (x[:, 4] == 2.0).all()


# --- the caller's arrays stay the caller's -------------------------------------------


def test_interval_matrix_leaves_the_callers_arrays_writable_and_its_own_unchanged() -> None:
    lo = np.array([[1.0, 2.0]])
    hi = np.array([[3.0, 4.0]])
    M = IntervalMatrix(lo, hi)
    P = IntervalMatrix(lo)
    view = lo[:, :]  # a view of the caller's memory
    V = IntervalMatrix(view)
    lo[0, 0] = -5.0  # the caller can still write
    hi[0, 1] = 9.0
    assert lo.flags.writeable and hi.flags.writeable and view.flags.writeable
    assert M.lo[0, 0] == 1.0 and M.hi[0, 1] == 4.0 and P.hi[0, 0] == 1.0 and V.lo[0, 0] == 1.0
    assert not (M.lo.flags.writeable or M.hi.flags.writeable or P.lo.flags.writeable)
    with pytest.raises(ValueError):
        M.lo[0, 0] = 0.0


def test_interval_matrix_copies_memory_shared_through_other_objects() -> None:
    buf = bytearray(np.array([1.0, 2.0]).tobytes())
    M = IntervalMatrix(memoryview(buf).cast("d"))
    buf[:8] = np.array([7.0]).tobytes()
    assert M.lo.tolist() == [1.0, 2.0]

    class Wrapper:
        def __init__(self, a: np.ndarray) -> None:
            self.a = a

        def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
            return self.a

    a = np.array([[1.0]])
    W = IntervalMatrix(Wrapper(a))
    a[0, 0] = 3.0
    assert W.lo[0, 0] == 1.0 and a.flags.writeable


def test_converted_arrays_and_core_results_are_not_copied_again() -> None:
    ints = np.array([[1, 2]])
    assert not np.shares_memory(IntervalMatrix(ints).lo, ints)
    # Results wrap the arrays the core made, frozen in place, not copies of them.
    lo, hi = np.zeros((1, 1)), np.ones((1, 1))
    F = IntervalMatrix._trusted(lo, hi)
    assert F.lo is lo and F.hi is hi and not lo.flags.writeable


# --- value equality, hashing, pickling, copies and reprs ------------------------------

MODELS = [
    MacPherson(),
    MacPherson.paper_uncertain(),
    MacPherson.paper_active(uncertain=True),
    MacPherson(ks=Interval(20_000.0), c_sky=-0.0, lA=0.7, theta0=-0.1),
    MacPherson(ms=(1e308, 1.7e308), cp=5e-324),
]


@pytest.mark.parametrize("m", MODELS, ids=repr)
def test_models_have_value_equality_hash_and_round_trips(m: MacPherson) -> None:
    again = MacPherson(**m.parameters)
    assert m == again and hash(m) == hash(again) and not (m != again)
    for other in (pickle.loads(pickle.dumps(m)), copy.deepcopy(m), copy.copy(m)):
        assert other == m and hash(other) == hash(m)
    rebuilt = eval(repr(m), {"MacPherson": MacPherson, "Interval": Interval})
    assert rebuilt == m and repr(rebuilt) == repr(m)
    assert len({m, again, rebuilt}) == 1


def test_models_differ_when_a_parameter_does() -> None:
    base = MacPherson.paper_uncertain()
    assert base != MacPherson.paper()
    assert base != base.replace(ks=(19_960.0, 20_040.000000000004))
    assert MacPherson(ks=20_000.0) != MacPherson(ks=(20_000.0, 20_000.0))
    assert MacPherson(lB=0.36) != MacPherson()
    assert MacPherson() != "MacPherson()" and MacPherson() == MacPherson.paper()
    assert repr(MacPherson()) == "MacPherson()"


def envelopes() -> list[Envelope]:
    m = MacPherson.paper_uncertain()
    t = [0.0, 0.5, 1.0]
    plain = simulate(m, t, x0=SNAP)
    tube = simulate(m, t, x0=SNAP, tube=True, method="scaling_squaring")
    nan = dataclasses.replace(plain, nominal=np.full_like(plain.nominal, np.nan))
    return [plain, tube, nan]


@pytest.mark.parametrize("env", envelopes(), ids=["plain", "tube", "nan"])
def test_envelopes_compare_by_value_and_round_trip(env: Envelope) -> None:
    for other in (copy.deepcopy(env), pickle.loads(pickle.dumps(env)), copy.copy(env)):
        assert other == env and not (other != env)
    with pytest.raises(TypeError):
        hash(env)
    r = repr(env)
    assert r.startswith("<Envelope: 3 times in [0, 1]")
    assert r.endswith(f"tube={env.tube}, inner={env.inner_lo is not None}>")


def test_envelopes_differ_when_a_field_does() -> None:
    env, tube, _ = envelopes()
    hi = env.hi.copy()
    hi[1, 2] = np.nextafter(hi[1, 2], np.inf)
    assert env != dataclasses.replace(env, hi=hi)
    assert env.inner_lo is not None
    assert env != dataclasses.replace(env, inner_lo=env.inner_lo - 1.0)
    assert env != dataclasses.replace(env, method="taylor")
    assert env != dataclasses.replace(env, states=("a", "b", "c", "d"))
    assert tube.segment_lo is not None
    assert tube != dataclasses.replace(tube, segment_lo=tube.segment_lo - 1.0)
    # One segment bound without the other is no tube: refused.
    with pytest.raises(ValueError, match="must be given together"):
        dataclasses.replace(tube, segment_lo=None)
    assert env != tube and env != "envelope"


def test_an_empty_envelope_has_a_repr() -> None:
    empty = Envelope(np.empty(0), np.empty((0, 1)), np.empty((0, 1)), np.empty((0, 1)), ("x",), "")
    assert repr(empty).startswith("<Envelope: 0 times,")


SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e308, 0.1, 1 / 3, -np.inf]


def special_matrices() -> list[IntervalMatrix]:
    rng = np.random.default_rng(12)
    values = np.array(SPECIAL)
    out = [
        IntervalMatrix([[1.0, 2.0]], [[3.0, 4.0]]),  # 1 x 2, once read back as (1, 2, 2)
        IntervalMatrix([[-np.inf, -0.0]], [[np.inf, 0.0]]),
        IntervalMatrix(np.array([-0.0, 5e-324, 1e308])),  # a point vector
        IntervalMatrix(np.zeros((0, 3))),
    ]
    for shape in ((3, 3), (2, 2, 2), (6, 6)):
        lo = rng.choice(values, size=shape)
        hi = np.where(rng.random(shape) < 0.5, lo, np.nextafter(lo, np.inf))
        hi = np.where(np.isneginf(lo), np.where(rng.random(shape) < 0.5, np.inf, 1.0), hi)
        out.append(IntervalMatrix(lo, hi))
    return out


def same_bits(a: IntervalMatrix, b: IntervalMatrix) -> bool:
    return (
        a.shape == b.shape
        and np.array_equal(bits(a.lo), bits(b.lo))
        and np.array_equal(bits(a.hi), bits(b.hi))
    )


@pytest.mark.parametrize("M", special_matrices(), ids=lambda M: str(M.shape))
def test_interval_matrices_round_trip_by_repr_pickle_and_copies_to_the_bit(
    M: IntervalMatrix,
) -> None:
    scope = {"IntervalMatrix": IntervalMatrix, "array": np.array, "inf": np.inf}
    rebuilt = eval(repr(M), scope)
    assert same_bits(rebuilt, M) and rebuilt == M and repr(rebuilt) == repr(M)
    for other in (
        pickle.loads(pickle.dumps(M)),
        pickle.loads(pickle.dumps(M, protocol=2)),
        copy.deepcopy(M),
        copy.copy(M),
    ):
        assert same_bits(other, M)
        assert not other.lo.flags.writeable and not other.hi.flags.writeable


def test_large_interval_matrices_have_a_summary_repr() -> None:
    r = repr(IntervalMatrix(-np.ones((7, 7)), np.full((7, 7), np.inf)))
    assert r == "<IntervalMatrix of shape (7, 7), bounds in [-1.0, inf]>"
    with pytest.raises(SyntaxError):
        eval(r)


def test_results_and_state_spaces_round_trip() -> None:
    E = expm(A, [0.5, 1.0])
    for other in (pickle.loads(pickle.dumps(E)), copy.deepcopy(E)):
        assert same_bits(other, E) and not other.lo.flags.writeable
    ss = MacPherson.paper_uncertain().state_space()
    for other in (pickle.loads(pickle.dumps(ss)), copy.deepcopy(ss)):
        assert other == ss and not other.A.hi.flags.writeable
    assert ivexpm.MacPherson.paper_uncertain().state_space() == ss


def _package_imports() -> dict[str, set[str]]:
    """Each module of the package and the package modules it imports, at its top
    level or inside a function (a deferred import is still a dependency)."""
    import ast
    import pathlib

    root = pathlib.Path(ivexpm.__file__).parent
    names = {f.stem for f in root.glob("*.py")}
    graph: dict[str, set[str]] = {}
    for name in names:
        deps: set[str] = set()
        for node in ast.walk(ast.parse((root / f"{name}.py").read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module == "ivexpm":
                deps |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("ivexpm."):
                deps.add(node.module.split(".")[1])  # type: ignore[union-attr]
            elif isinstance(node, ast.Import):
                deps |= {a.name.split(".")[1] for a in node.names if a.name.startswith("ivexpm.")}
        graph[name] = (deps & names) - {name, "__init__"}
    return graph


def test_the_package_has_no_import_cycle() -> None:
    graph = _package_imports()
    assert graph["tight"] and "exponential" in graph  # the walk sees the modules
    done: set[str] = set()

    def visit(name: str, path: tuple[str, ...]) -> None:
        assert name not in path, "import cycle: " + " -> ".join((*path, name))
        if name not in done:
            for dep in sorted(graph[name]):
                visit(dep, (*path, name))
            done.add(name)

    for name in sorted(graph):
        visit(name, ())


def test_the_core_imports_nothing_of_the_package() -> None:
    # The core sits below the package: it may use the standard library and
    # numpy, but a call back into ivexpm would be a cycle across the languages.
    import pathlib
    import re

    sources = sorted((pathlib.Path(__file__).parent.parent / "rust").rglob("*.rs"))
    assert sources
    for path in sources:
        # import("ivexpm..."), import(py, "ivexpm...") and PyOnceLock's import(py, "ivexpm...", ..)
        found = re.search(r'import\([^)]*"ivexpm', path.read_text(encoding="utf-8"))
        assert found is None, f"{path.name} imports the package"
