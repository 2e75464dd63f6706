"""API hygiene (issue 13, items 3, 10, 11, 12): bounded sizes, huge ints, strict
types, singular families, huge boxes, caller's arrays, value equality, reprs,
pickling and deep copies."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from ivexpm import Envelope, IntervalMatrix, MacPherson, _core, expm, simulate
from ivexpm._validate import count, flag, real
from ivexpm.cli import POINTS_LIMIT, main
from ivexpm.inputs import SNAP, Sine, Step, check_road
from ivexpm.reproduce import SAMPLES_LIMIT, run
from ivexpm.sampling import N_RANDOM_LIMIT, sample
from ivexpm.tight import (
    SPLITS_LIMIT,
    TAYLOR_LEVELS_LIMIT,
    TAYLOR_PIECES_LIMIT,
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
