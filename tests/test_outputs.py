"""Outputs y = C x + D u + K x': enclosures against a 40-digit oracle, and errors."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from mpmath import matrix, mp, mpf

from ivexpm import MacPherson, simulate
from ivexpm.inputs import SNAP, Sine
from ivexpm.tight import function_family
from model_oracle import geometry_mp, matrices_mp

TIMES = np.array([0.0, 0.3, 1.1, 2.5])
HARMONIC = Sine(0.02, 10.0)
NAMES = ["body_acc", "susp_travel", "tyre_deflection", "z_s"]


def _exact_outputs(model: MacPherson, values: dict[str, float], road: object, x0: object) -> list:
    """The four outputs at TIMES, in 40 digits: exp(Ã t) x̃0 by mpmath."""
    with mp.workdps(40):
        A, B2 = matrices_mp(model, values)
        g = geometry_mp(model)
        n = 4
        if road is None:
            M = matrix(A)
            x = matrix([mpf(v) for v in (x0 or (0, 0, 0, 0))])
        else:
            W, w0 = road.dynamics()  # type: ignore[attr-defined]
            M = matrix(6, 6)
            for i in range(4):
                for j in range(4):
                    M[i, j] = A[i][j]
                M[i, 4] = B2[i]
            for i in range(2):
                for j in range(2):
                    M[4 + i, 4 + j] = mpf(W[i, j])
            x = matrix([mpf(0)] * 4 + [mpf(v) for v in w0])
        out = []
        for t in TIMES:
            X = mp.expm(M * mpf(t)) * x
            dX = M * X
            zr = X[n] if road is not None else mpf(0)
            out.append(
                [
                    dX[1],
                    g.P * X[2],
                    X[0] + g.L * g.c * X[2] - zr,
                    X[0],
                ]
            )
        return out


def _points(model: MacPherson, n_random: int) -> list[dict[str, float]]:
    box = model.uncertain
    pts = [dict(zip(box, c)) for c in itertools.product(*box.values())]
    rng = np.random.default_rng(7)
    pts += [{k: float(rng.uniform(lo, hi)) for k, (lo, hi) in box.items()} for _ in range(n_random)]
    nominal = {k: float(v) for k, v in model.nominal.parameters.items()}
    return [{**nominal, **p} for p in pts]


@pytest.mark.parametrize("road, x0", [(None, SNAP), (HARMONIC, None)], ids=["snap", "harmonic"])
def test_named_outputs_enclose_exact_values(road: object, x0: object) -> None:
    model = MacPherson(ks=(19_000, 21_000), ms=(490, 510), cp=(1400, 1600))
    env = simulate(model, TIMES, x0=x0, road=road, outputs=NAMES)
    assert env.outputs == tuple(NAMES)
    assert env.states[4:] == ("body_acc", "susp_travel", "tyre_deflection")
    for p in _points(model, 6):
        exact = _exact_outputs(model, p, road, x0)
        for k in range(TIMES.size):
            for i, name in enumerate(NAMES):
                lo, hi = env.state(name)
                assert mpf(lo[k]) <= exact[k][i] <= mpf(hi[k]), (name, k, p)


def test_outputs_keep_the_dependency() -> None:
    # z_s + l_C cos(theta0) theta as an output is much tighter than the sum of
    # the two state bounds, which treats them as independent.
    model = MacPherson(ks=(19_000, 21_000), ms=(490, 510))
    t = np.linspace(0.0, 2.0, 41)
    env = simulate(model, t, x0=SNAP, outputs=["tyre_deflection"], inner=False)
    g = model.output_rows()["tyre_deflection"]
    z_lo, z_hi = env.state("z_s")
    th_lo, th_hi = env.state("theta")
    naive = (z_hi - z_lo) + g[0][2] * (th_hi - th_lo)
    lo, hi = env.state("tyre_deflection")
    assert ((hi - lo) <= naive * (1 + 1e-12)).all()
    assert (hi - lo)[5:].max() < 0.5 * naive[5:].max()


def test_matrix_outputs_match_named_ones() -> None:
    model = MacPherson(ks=(19_800, 20_200))
    row = model.output_rows()["tyre_deflection"]
    C = [row[0]]
    named = simulate(model, TIMES, x0=SNAP, outputs=["tyre_deflection"], inner=False)
    plain = simulate(model, TIMES, x0=SNAP, outputs=(C, [-1.0]), inner=False)
    assert plain.outputs == ("y0",)
    a, b = named.state("tyre_deflection"), plain.state("y0")
    assert np.allclose(a[0], b[0], rtol=1e-6, atol=1e-12)
    assert np.allclose(a[1], b[1], rtol=1e-6, atol=1e-12)


def test_function_family_outputs_and_inner_bounds() -> None:
    # An oscillator x'' = -k x - c x' with the output x + x', from a user family.
    fam = function_family(lambda p: [[0.0, 1.0], [-p[0], -p[1]]], [3.8, 0.8], [4.2, 1.2])
    t = np.linspace(0.0, 3.0, 31)
    env = simulate(fam, t, x0=[1.0, 0.0], outputs=([[1.0, 1.0]], None))
    lo, hi = env.state("y0")
    assert env.inner_lo is not None and env.inner_hi is not None
    i = env.column("y0")
    assert (env.inner_lo[:, i] >= lo).all() and (env.inner_hi[:, i] <= hi).all()
    from scipy.linalg import expm as sexpm

    for k, c in itertools.product((3.8, 4.0, 4.2), (0.8, 1.0, 1.2)):
        A = np.array([[0.0, 1.0], [-k, -c]])
        y = np.array([(sexpm(A * s) @ [1.0, 0.0]).sum() for s in t])
        assert ((lo <= y) & (y <= hi)).all()


@pytest.mark.parametrize("method", ["taylor", "horner", "scaling_squaring"])
def test_outputs_under_the_papers_schemes(method: str) -> None:
    model = MacPherson(ks=(19_960, 20_040))
    env = simulate(model, TIMES, x0=SNAP, method=method, outputs=["susp_travel"])
    lo, hi = env.state("susp_travel")
    p = {**{k: float(v) for k, v in model.nominal.parameters.items()}}
    exact = _exact_outputs(model, p, None, SNAP)
    for k in range(TIMES.size):
        assert mpf(lo[k]) <= exact[k][1] <= mpf(hi[k])


def test_csv_has_the_output_columns(tmp_path: object) -> None:
    env = simulate(MacPherson.paper_uncertain(), TIMES, x0=SNAP, outputs=["susp_travel"])
    path = tmp_path / "env.csv"  # type: ignore[operator]
    env.to_csv(path)
    header = path.read_text().splitlines()[0].split(",")
    assert "susp_travel_lo" in header and "susp_travel_inner_hi" in header


@pytest.mark.parametrize(
    "outputs, error, match",
    [
        ("z_s", TypeError, r"outputs=\['z_s'\]"),
        (["wheel_speed"], ValueError, "unknown output 'wheel_speed'"),
        ([3], TypeError, r"outputs\[0\]"),
        (["z_s", "z_s"], ValueError, "twice"),
        ([], ValueError, "at least one"),
        (([[1.0, 0.0]], None), ValueError, r"C must have shape \(m, 4\)"),
        (([[1.0, 0.0, 0.0, np.nan]], None), ValueError, r"C\[0, 3\] is not finite"),
        (([[1.0, 0.0, 0.0, 0.0]], [1.0, 2.0]), ValueError, r"D must have shape \(1,\)"),
    ],
)
def test_bad_outputs_are_named(outputs: object, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        simulate(MacPherson.paper(), TIMES, x0=SNAP, outputs=outputs)


# -- nominal responses in floating point (for choosing, not bounding) -----------
@pytest.mark.parametrize("road, x0", [(None, SNAP), (HARMONIC, None)])
def test_nominal_responses_follow_the_oracle(road: object, x0: object) -> None:
    from ivexpm.simulation import nominal_responses

    values = [{"ms": 480.0, "cp": 900.0}, {"ms": 580.0, "cp": 3000.0}]
    models = [MacPherson(**v) for v in values]
    names, Y = nominal_responses(models, TIMES, x0=x0, road=road, outputs=NAMES)
    assert names[:4] == ("z_s", "z_s_dot", "theta", "theta_dot") and Y.shape == (2, 4, 7)
    for model, v, y in zip(models, values, Y):
        full = {k: float(x) for k, x in MacPherson.paper().parameters.items()}  # type: ignore[arg-type]
        exact = np.array(_exact_outputs(model, {**full, **v}, road, x0), dtype=float)
        cols = [names.index(name) for name in NAMES]
        scale = np.abs(exact).max(axis=0)
        assert np.abs(y[:, cols] - exact).max(axis=0).max() <= 1e-9 * scale.max()


def test_nominal_responses_name_their_errors() -> None:
    from ivexpm.simulation import nominal_responses

    with pytest.raises(ValueError, match="systems must hold"):
        nominal_responses([], TIMES)
    with pytest.raises(ValueError, match="x0 must have shape"):
        nominal_responses([MacPherson.paper()], TIMES, x0=(0.1, 0.0))


def test_inner_bounds_survive_a_start_that_is_no_float() -> None:
    # y = 0.1 x with x(0) = 3: y(0) = 0.1 * 3 is no float, so its enclosure has
    # a width; y(t) = 0.3 e^{-p t} still has the exact range 0.3 [e^{-p_hi t},
    # e^{-p_lo t}], and the inner bound must lie inside it and not be empty.
    fam = function_family(lambda p: [[-p[0]]], [0.5], [1.5])
    t = np.linspace(0.0, 2.0, 9)
    env = simulate(fam, t, x0=[3.0], outputs=([[0.1]], None))
    assert env.inner_lo is not None and env.inner_hi is not None
    i = env.column("y0")
    ilo, ihi = env.inner_lo[1:, i], env.inner_hi[1:, i]
    assert (ilo < ihi).all()
    with mp.workdps(40):
        for k, s in enumerate(t[1:]):
            c = mpf(0.1) * 3
            low, high = c * mp.exp(-mpf(1.5) * mpf(s)), c * mp.exp(-mpf(0.5) * mpf(s))
            assert low <= mpf(ilo[k]) and mpf(ihi[k]) <= high, k
            assert mpf(env.lo[k + 1, i]) <= low and high <= mpf(env.hi[k + 1, i]), k
    assert np.isfinite(env.tightness()[1:, i]).all()


def test_inner_bounds_of_outputs_with_a_start_that_depends_on_p() -> None:
    # The issue's reproducer (susp_travel after a tilt: y(0) = l'(0) 0.1 is no
    # float) and the body's acceleration after the snap (y(0) depends on p):
    # inner bounds are kept, inside the envelope and the sampled hull's reach.
    model = MacPherson(ks=(19_000, 21_000), ms=(490, 510), cp=(1400, 1600))
    for x0, name in (((0.0, 0.0, 0.1, 0.0), "susp_travel"), (SNAP, "body_acc")):
        env = simulate(model, TIMES, x0=x0, outputs=[name])
        assert env.inner_lo is not None and env.inner_hi is not None
        i = env.column(name)
        ilo, ihi = env.inner_lo[1:, i], env.inner_hi[1:, i]
        assert (ilo < ihi).all(), name
        assert (env.lo[1:, i] <= ilo).all() and (ihi <= env.hi[1:, i]).all()
        # y(0) + Δ loses their link where y(0) depends on p: looser, but finite.
        assert env.tightness()[1:, i].max() < (1.05 if name == "susp_travel" else 3.0), name
        column = NAMES.index(name)
        values = [_exact_outputs(model, p, None, x0) for p in _points(model, 6)]
        for k in range(1, TIMES.size):
            sampled = [mpf(v[k][column]) for v in values]
            # An inner end beyond every sample on the far side would be a miss.
            assert mpf(ilo[k - 1]) <= max(sampled) and min(sampled) <= mpf(ihi[k - 1])


@pytest.mark.parametrize("factor", [1e-10, 1e-30, 1e30])
def test_small_and_large_outputs_are_as_tight_as_the_state(factor: float) -> None:
    # y = factor θ: its width is factor times θ's, with no absolute floor of
    # the enclosure's rounding (6e-15 before, 11 % of 1e-10 θ's width).
    model = MacPherson(ks=(19_000, 21_000), ms=(490, 510))
    C = np.zeros((1, 4))
    C[0, 2] = factor
    env = simulate(model, TIMES, x0=SNAP, outputs=(C, 0.0), inner=False)
    th_lo, th_hi = env.state("theta")
    lo, hi = env.state("y0")
    assert np.allclose((hi - lo)[1:], factor * (th_hi - th_lo)[1:], rtol=1e-9, atol=0)
    for p in _points(model, 2):
        exact = _exact_outputs(model, p, None, SNAP)
        g = geometry_mp(model)
        for k in range(TIMES.size):
            theta = exact[k][1] / g.P
            assert mpf(lo[k]) <= mpf(factor) * theta <= mpf(hi[k]), (k, p)


def test_constant_outputs_are_exact_and_need_no_pieces(monkeypatch: pytest.MonkeyPatch) -> None:
    # C = 0, and D u under a step (u' = 0): Δ' = 0, so y = y(0) exactly, and
    # the refinement has nothing to narrow (it ran all 64 pieces before).
    from ivexpm import refine
    from ivexpm.inputs import Step

    pieces: list[int] = []
    original = refine.refine

    def counting(*args: object, **kwargs: object) -> object:
        out = original(*args, **kwargs)  # type: ignore[arg-type]
        pieces.append(out[-1].pieces)
        return out

    monkeypatch.setattr(refine, "refine", counting)
    model = MacPherson(ks=(19_000, 21_000), ms=(490, 510))
    env = simulate(model, TIMES, x0=SNAP, outputs=(np.zeros((1, 4)), 0.0))
    assert (env.lo[:, 4] == 0).all() and (env.hi[:, 4] == 0).all()
    assert pieces == [1]
    step = simulate(model, TIMES, road=Step(0.05), outputs=(np.zeros((1, 4)), 1.0), inner=False)
    assert (step.lo[:, 4] == 0.05).all() and (step.hi[:, 4] == 0.05).all()
