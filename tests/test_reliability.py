"""What the README's reliability section promises, one test per promise (issue 13).

Exact inputs are enclosed, the results do not depend on the caller's rounding
mode, a fork-start pool finishes after the parent used the threads, Ctrl-C
stops a long batch, and the tight method neither crashes nor lets one time's
result depend on the others.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import multiprocessing
import os
import subprocess
import sys
import warnings
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest
from mpmath import mp, mpf

import ivexpm
from ivexpm import Interval, IntervalMatrix, expm
from ivexpm.inputs import SNAP
from oracle import expm_mp

MAX = float(np.finfo(np.float64).max)


def holds(iv: Interval, exact: Fraction) -> bool:
    return Fraction(iv.lo) <= exact <= Fraction(iv.hi)


# -- item 1: exact inputs are enclosed, outward ---------------------------------
@pytest.mark.parametrize(
    "value, exact",
    [
        (2**53 + 1, Fraction(2**53 + 1)),
        (-(2**60) - 3, Fraction(-(2**60) - 3)),
        (np.int64(2**62 + 1), Fraction(2**62 + 1)),
        (np.uint64(2**64 - 1), Fraction(2**64 - 1)),
        (Fraction(1, 3), Fraction(1, 3)),
        (Fraction(-2, 7), Fraction(-2, 7)),
        (Decimal("0.1"), Fraction(1, 10)),
        ("0.1", Fraction(1, 10)),
        ("-2.5e-3", Fraction(-25, 10000)),
        ("1/3", Fraction(1, 3)),
        (np.float32(0.1), Fraction(float(np.float32(0.1)))),
    ],
)
def test_exact_scalars_are_enclosed(value: object, exact: Fraction) -> None:
    iv = Interval(value)  # type: ignore[arg-type]
    assert holds(iv, exact)
    assert iv.contains(value) if not isinstance(value, str) else True
    # The tightest enclosure: at most one float step on each side.
    assert iv.hi <= np.nextafter(np.nextafter(iv.lo, np.inf), np.inf)


def test_longdouble_scalars_are_enclosed() -> None:
    third = np.longdouble(1) / np.longdouble(3)
    iv = Interval(third)
    num, den = third.as_integer_ratio()
    assert holds(iv, Fraction(num, den))


def test_interval_literals_and_huge_numbers() -> None:
    iv = Interval("[0.1, 0.2]")
    assert holds(iv, Fraction(1, 10)) and holds(iv, Fraction(2, 10))
    assert Interval(10**400) == Interval(MAX, float("inf"))
    assert Interval(-(10**400)) == Interval(float("-inf"), -MAX)
    assert Interval(Fraction(1, 10**400)) == Interval(0.0, 5e-324)
    assert Interval(1) + 10**400 == Interval(MAX, float("inf"))
    assert holds(Interval(1) + Fraction(1, 3), Fraction(4, 3))
    with pytest.raises(ValueError, match="not a decimal number"):
        Interval("0.1.2")
    with pytest.raises(TypeError, match="lo must be a real number"):
        Interval([1.0])  # type: ignore[arg-type]


def test_exact_arrays_are_enclosed() -> None:
    big = 2**53 + 1
    for arr in (
        np.array([[big, 1]], dtype=object),
        np.array([[big, 1]], dtype=np.int64),
        np.array([[Fraction(1, 3), Decimal("0.1")]], dtype=object),
    ):
        M = IntervalMatrix(arr)
        for index, v in np.ndenumerate(arr):
            exact = Fraction(v) if not isinstance(v, Decimal) else Fraction(str(v))
            assert Fraction(M.lo[index]) <= exact <= Fraction(M.hi[index]), (arr.dtype, v)
    third = np.full((1, 2), np.longdouble(1) / 3)
    M = IntervalMatrix(third)
    num, den = third[0, 0].as_integer_ratio()
    assert Fraction(M.lo[0, 0]) <= Fraction(num, den) <= Fraction(M.hi[0, 0])
    # A point matrix given with an exact entry stays enclosed through expm.
    E = expm(np.array([[Fraction(-1, 3)]], dtype=object))
    mp.dps = 40
    assert mpf(E.lo[0, 0]) <= mp.exp(mpf(-1) / 3) <= mpf(E.hi[0, 0])


# -- item 2: a fork-start pool finishes after the parent used the threads --------
def _child_job(seed: int) -> float:
    model = ivexpm.MacPherson.paper_uncertain()
    batch = IntervalMatrix.from_midrad(np.random.default_rng(seed).normal(size=(2000, 4, 4)), 1e-6)
    expm(batch, [0.5, 1.0])  # a parallel path in the child too
    return float(ivexpm.simulate(model, [0.0, 0.5], x0=SNAP).hi.sum())


@pytest.mark.skipif(
    "fork" not in multiprocessing.get_all_start_methods(), reason="no fork on this platform"
)
def test_fork_pool_finishes_after_parent_used_threads() -> None:
    # The parent uses the thread pool first: a batch large enough to run in
    # parallel, and the tight method's threads.
    batch = IntervalMatrix.from_midrad(np.random.default_rng(0).normal(size=(4000, 4, 4)), 1e-6)
    expm(batch, [0.5, 1.0])
    expected = _child_job(0)
    with warnings.catch_warnings():
        # Python 3.12+ warns that fork and threads do not mix: the point here.
        warnings.simplefilter("ignore", DeprecationWarning)
        pool = multiprocessing.get_context("fork").Pool(2)
    try:
        results = pool.map_async(_child_job, [0, 1]).get(timeout=300)
    finally:
        pool.terminate()
        pool.join()
    assert results[0] == expected and results[1] == expected


# -- item 3: Ctrl-C stops a long core call -------------------------------------------
INTERRUPTED = """
import os, signal, threading, traceback
import numpy as np
import ivexpm
# A process started in the background by a non-interactive shell inherits
# SIGINT ignored, and Python then installs no KeyboardInterrupt handler: the
# test needs the handler an interactive Python has.
signal.signal(signal.SIGINT, signal.default_int_handler)
rng = np.random.default_rng(0)
A = ivexpm.IntervalMatrix.from_midrad({matrix}, 1e-3)
threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
try:
    {call}
    print("finished")
except KeyboardInterrupt as exc:
    frames = traceback.extract_tb(exc.__traceback__)
    print("interrupted in", os.path.basename(frames[-1].filename))
print(ivexpm.expm(-np.eye(2))[0, 0].contains(0.36787944117144233))  # still usable
"""


@pytest.mark.parametrize(
    "matrix, call, where, limit",
    [
        # One matrix whose exponential takes about 8 s on 2 cores (28
        # midpoint-radius products of about 0.3 s each): without an interrupt
        # inside and between its products the child prints "finished" or
        # outlives the limit.
        ("rng.normal(size=(800, 800))", "ivexpm.expm(A, 10.0)", "exponential.py", 60),
        # A batch of about 3 s: the library is still usable after an interrupt.
        (
            "5 * rng.normal(size=(20000, 8, 8))",
            "ivexpm.expm(A, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])",
            "_schemes.py",
            120,
        ),
        # The tightest product of two 1000 x 1000 interval matrices, which runs
        # for over a minute (700 x 700: 25 s) and stops in a second or two. A
        # KeyboardInterrupt raised only once the product has ended comes from
        # the same frame, so here the limit is what tells the two apart.
        # (Entry-wise operations are interruptible in the same way, but their
        # work is a fraction of the call's copying: benches/interrupt.py.)
        ("rng.normal(size=(1000, 1000))", "A @ A", "matrix.py", 30),
    ],
    ids=["one_large_matrix", "batch", "matmul"],
)
def test_interrupt_stops_a_long_call(matrix: str, call: str, where: str, limit: int) -> None:
    # The child sends itself SIGINT while the call runs. The KeyboardInterrupt
    # must come out of the core call (its innermost frame is in ivexpm), and
    # the library must still work afterwards.
    script = INTERRUPTED.format(matrix=matrix, call=call)
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=limit, check=False
    )
    assert f"interrupted in {where}\nTrue" in out.stdout, out.stdout + out.stderr


# -- items 4, 5, 6, 9: the tight method -------------------------------------------
TRIANGULAR = np.array(
    [[-3.0, -13.4, 8.5, 1.2], [0, -2.3, 8.4, -30.1], [0, 0, -4.7, 25.7], [0, 0, 0, -2.6]]
)


def _encloses_samples(M: IntervalMatrix, t: float, E: IntervalMatrix, count: int = 4) -> None:
    rng = np.random.default_rng(1)
    for _ in range(count):
        P = M.lo + rng.random(M.shape) * (M.hi - M.lo)
        exact = expm_mp(P.tolist(), t)
        for (i, j), _ in np.ndenumerate(np.zeros(M.shape)):
            assert mpf(E.lo[i, j]) <= exact[i][j] <= mpf(E.hi[i, j]), (i, j)


def test_tight_survives_radii_of_a_few_floats() -> None:
    r = np.zeros((4, 4))
    r[3, 0] = 1e-9
    M = IntervalMatrix(TRIANGULAR - r, TRIANGULAR + r)
    E = expm(M, 1.0, method="tight")
    _encloses_samples(M, 1.0, E)
    rng = np.random.default_rng(7)
    for _ in range(40):
        n = int(rng.integers(2, 5))
        A = rng.normal(size=(n, n)) * rng.choice([1.0, 5.0, 20.0]) - 3 * np.eye(n)
        rad = np.abs(rng.normal(size=(n, n))) * 1e-9 * (rng.random((n, n)) < 0.5)
        M = IntervalMatrix(A - rad, A + rad)
        E = expm(M, [0.5, 1.0], method="tight")
        assert np.isfinite(E.lo).all() or np.isinf(E.lo).any()  # returns, never NaN
        assert not np.isnan(E.lo).any() and not np.isnan(E.hi).any()


def test_tight_caps_its_work_on_large_matrices() -> None:
    rng = np.random.default_rng(0)
    A = IntervalMatrix.from_midrad(rng.normal(size=(64, 64)) - 16 * np.eye(64), 1e-3)
    with pytest.warns(UserWarning, match='method="tight" takes at most'):
        E = expm(A, 1.0, method="tight")
    assert E == expm(A, 1.0, method="scaling_squaring")
    system = (A, IntervalMatrix(np.ones((64, 1))))
    with pytest.warns(UserWarning, match='method="tight" takes at most'):
        env = ivexpm.simulate(system, [0.0, 0.5], x0=np.ones(64))
    assert env.method == "scaling_squaring"


def test_tight_with_no_times() -> None:
    A = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
    for method in (*ivexpm.METHODS, "tight"):
        assert expm(A, [], method=method).shape == (0, 2, 2)
        assert expm(IntervalMatrix(np.zeros((3, 2, 2))), [], method=method).shape == (0, 3, 2, 2)


def test_tight_result_does_not_depend_on_other_times() -> None:
    A = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
    alone = expm(A, [1.0], method="tight")[0]
    for batch in ([1.0, -1.0], [-1.0, 1.0], [2.0, 0.0, 1.0, 0.5], [1.0, 1.0]):
        E = expm(A, batch, method="tight")
        for k, t in enumerate(batch):
            if t == 1.0:
                assert E[k] == alone, batch
    # Negative times are exp((-A) |t|), and enclose the exact hull.
    mp.dps = 40
    E = expm(A, -1.0, method="tight")
    e2 = mp.exp(-2)
    for a in (-9, -7, -8.5):
        assert mpf(E.lo[0, 0]) <= mp.exp(-a) <= mpf(E.hi[0, 0])
        assert mpf(E.lo[1, 0]) <= (e2 - mp.exp(-a)) / (2 - a) <= mpf(E.hi[1, 0])


# -- item 7: results do not depend on the caller's rounding mode ---------------------
_LIBM = ctypes.util.find_library("m")
MODES = {"downward": 0x400, "upward": 0x800, "toward_zero": 0xC00}


@pytest.mark.skipif(
    _LIBM is None or not sys.platform.startswith("linux") or os.uname().machine != "x86_64",
    reason="the mode constants here are x86-64 glibc's",
)
@pytest.mark.parametrize("mode", sorted(MODES))
def test_results_do_not_depend_on_the_rounding_mode(mode: str) -> None:
    libm = ctypes.CDLL(_LIBM)
    model = ivexpm.MacPherson.paper_uncertain()
    times = np.linspace(0.0, 1.0, 11)
    eye = -np.eye(9)
    A = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])

    def run() -> list[object]:
        return [
            expm(eye),
            expm(A, [0.5, 1.0], method="tight"),
            ivexpm.simulate(model, times, x0=SNAP, method="scaling_squaring"),
            ivexpm.simulate(model, times, x0=SNAP),
            Interval(1) / 3,
            Interval(2).sqrt(),
            IntervalMatrix([[0.1, 0.7]], [[0.3, 0.9]]).wid,
        ]

    nearest = run()
    libm.fesetround(MODES[mode])
    try:
        directed = run()
        assert libm.fegetround() == MODES[mode]  # the caller's mode is given back
    finally:
        libm.fesetround(0)
    for a, b in zip(nearest, directed):
        if isinstance(a, np.ndarray):
            assert np.array_equal(a, b)  # type: ignore[arg-type]
        elif isinstance(a, ivexpm.Envelope):
            assert isinstance(b, ivexpm.Envelope)
            assert np.array_equal(a.lo, b.lo) and np.array_equal(a.hi, b.hi)
        else:
            assert a == b


# -- item 8: balancing reaches triangular matrices ---------------------------------
@pytest.mark.parametrize("lower", [0.0, 1e-30])
def test_large_off_diagonal_entries_are_balanced(lower: float) -> None:
    A = np.array([[-1.0, 1e12], [lower, -2.0]])
    E = expm(A)
    with mp.workdps(80):
        exact = mp.expm(mp.matrix([[mpf(v) for v in row] for row in A.tolist()]))
        if lower == 0.0:  # the closed form agrees
            assert abs(exact[0, 1] - mpf(1e12) * (mp.exp(-1) - mp.exp(-2))) < 1e-30
        for (i, j), _ in np.ndenumerate(A):
            assert mpf(E.lo[i, j]) <= exact[i, j] <= mpf(E.hi[i, j])
    # Widths at rounding level of each entry's magnitude, not 1e124.
    assert E.wid[0, 1] <= 1e-12 * 2.4e11 * (1 if lower == 0 else 1e4)
    assert E.wid[0, 0] <= 1e-12 and E.wid[1, 1] <= 1e-12


# -- item 12, beyond the models: every result type compares by value -----------------
def test_results_compare_by_value_and_envelopes_are_read_only() -> None:
    import copy

    from ivexpm.sampling import sample

    A = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
    _, info = expm(A, [0.5, 1.0], method="horner", return_info=True)
    assert info == copy.deepcopy(info)
    model = ivexpm.MacPherson(ks=(19_000.0, 21_000.0))
    mc = sample(model, [0.0, 0.5], x0=SNAP, n_random=3)
    assert mc == copy.deepcopy(mc)
    env = ivexpm.simulate(model, [0.0, 0.5], x0=SNAP, tube=True)
    for bounds in (env.lo, env.hi, env.times, env.nominal, env.segment_lo):
        with pytest.raises(ValueError, match="read-only"):
            bounds[0] = 0.0  # type: ignore[index]
    caller = np.zeros((1, 1))
    mine = ivexpm.Envelope(np.zeros(1), caller, caller + 1, caller, ("x",), "tight")
    caller[0, 0] = 5.0  # the caller's array stays its own
    assert mine.lo[0, 0] == 0.0


def test_envelope_queries_name_their_argument() -> None:
    env = ivexpm.Envelope(
        np.array([0.0, 1.0]),
        np.zeros((2, 1)),
        np.ones((2, 1)),
        np.full((2, 1), 0.5),
        ("x",),
        "tight",
    )
    with pytest.raises(TypeError, match="t must be a real number"):
        env.bounds_at("a")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="trajectories must be real"):
        env.contains([[1j], [2.0]])


# -- issue 21, item 14: an overflowing box gives inf bounds, and no numpy warning ----
def test_an_overflowing_box_gives_inf_without_warnings() -> None:
    from ivexpm.inputs import Sine

    A = IntervalMatrix([[-9e200, 0], [1, 2]], [[-7, 0], [1, 2e200]])
    model = ivexpm.MacPherson(ks=(1.0, 1e200), cp=(1.0, 1e200))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning would raise here
        E = expm(A, [0.5, 1.0], method="tight")
        env = ivexpm.simulate(model, [0.0, 0.5, 1.0], road=Sine(0.02, 10.0), max_pieces=1)
    for lo, hi in ((E.lo, E.hi), (env.lo, env.hi)):
        assert not (np.isnan(lo).any() or np.isnan(hi).any())
    assert np.isinf(E.hi).any() and np.isinf(env.hi[-1]).all()
