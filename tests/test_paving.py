"""The paving result type: validation, read-only arrays, shares, status, export, plots."""

from __future__ import annotations

import copy
import csv
import doctest
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ivexpm.paving
from ivexpm.paving import FEASIBLE, INFEASIBLE, OUTSIDE, UNDETERMINED, Paving

BOX = [[0.0, 1.0], [0.0, 1.0]]
FEAS = [[[0.0, 0.5], [0.0, 1.0]]]
INFEAS = [[[0.5, 1.0], [0.0, 0.5]]]
UNDET = [[[0.5, 1.0], [0.5, 1.0]]]


def hand(**kw: Any) -> Paving:
    """The unit square: feasible left half, infeasible lower right, undetermined upper right."""
    args: dict[str, Any] = dict(
        names=("x", "y"),
        box=BOX,
        feasible=FEAS,
        infeasible=INFEAS,
        undetermined=UNDET,
        eps=0.5,
        evaluated=3,
    )
    args.update(kw)
    return Paving(**args)


def same(a: Paving, b: Paving) -> bool:
    return (a.names, a.eps, a.evaluated) == (b.names, b.eps, b.evaluated) and all(
        np.array_equal(getattr(a, f), getattr(b, f))
        for f in ("box", "feasible", "infeasible", "undetermined")
    )


def test_docstring_examples() -> None:
    result = doctest.testmod(ivexpm.paving, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_construction_copies_into_read_only_float_arrays() -> None:
    feas = np.array(FEAS)
    p = hand(names=["x", "y"], feasible=feas, evaluated=np.int64(3))
    assert p.names == ("x", "y") and type(p.evaluated) is int and type(p.eps) is float
    for f in ("box", "feasible", "infeasible", "undetermined"):
        arr = getattr(p, f)
        assert arr.dtype == np.float64 and not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0] = 0.0
    feas[0, 0, 0] = 9.0
    assert p.feasible[0, 0, 0] == 0.0
    assert p.feasible.shape == (1, 2, 2)


@pytest.mark.parametrize(
    ("kw", "error", "match"),
    [
        (dict(names="xy"), TypeError, "names"),
        (dict(names=()), ValueError, "names"),
        (dict(names=("x", "")), ValueError, "names"),
        (dict(names=("x", 1)), ValueError, "names"),
        (dict(names=("x", "x")), ValueError, "names must be distinct"),
        (dict(box=[[0, 1]]), ValueError, r"box must have shape \(2, 2\)"),
        (dict(box=[[0, 1], [1, 1]]), ValueError, r"box\[1\]"),
        (dict(box=[[0, np.inf], [0, 1]]), ValueError, r"box\[0\]"),
        (dict(box="square"), TypeError, "box"),
        (dict(feasible=[[0, 0.5], [0, 1]]), ValueError, r"feasible must have shape \(m, 2, 2\)"),
        (dict(infeasible=[[[0.5, 1], [0.6, 0.5]]]), ValueError, r"infeasible\[0, 1\]"),
        (dict(undetermined=[[[0.5, np.nan], [0, 1]]]), ValueError, "undetermined"),
        (dict(undetermined=[[[0.5, np.inf], [0, 1]]]), ValueError, r"undetermined\[0, 0\]"),
        (dict(eps=0.0), ValueError, "eps"),
        (dict(eps=1.5), ValueError, "eps"),
        (dict(eps="0.1"), TypeError, "eps"),
        (dict(evaluated=-1), ValueError, "evaluated"),
        (dict(evaluated=2.0), TypeError, "evaluated"),
        (dict(evaluated=True), TypeError, "evaluated"),
    ],
)
def test_validation_names_the_field(kw: dict[str, Any], error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        hand(**kw)


def test_frozen() -> None:
    p = hand()
    with pytest.raises(AttributeError):
        p.eps = 0.1  # type: ignore[misc]


def test_pickle_and_copies_rebuild_read_only() -> None:
    p = hand()
    for q in (pickle.loads(pickle.dumps(p)), copy.deepcopy(p), copy.copy(p)):
        assert same(p, q)
        assert not q.feasible.flags.writeable and not q.box.flags.writeable


def test_fractions_of_the_hand_example() -> None:
    shares = hand().fractions()
    assert shares == {"feasible": 0.5, "infeasible": 0.25, "undetermined": 0.25}
    assert sum(shares.values()) == 1.0


def test_fractions_are_normalised_by_each_axis_range() -> None:
    p = hand(
        box=[[0, 10], [-1, 1]],
        feasible=[[[0, 5], [-1, 1]]],
        infeasible=[[[5, 10], [-1, 0]]],
        undetermined=[[[5, 10], [0, 1]]],
    )
    assert p.fractions() == {"feasible": 0.5, "infeasible": 0.25, "undetermined": 0.25}


def test_empty_classes() -> None:
    p = hand(infeasible=[], undetermined=np.zeros((0, 2, 2)))
    assert p.infeasible.shape == p.undetermined.shape == (0, 2, 2)
    assert p.fractions() == {"feasible": 0.5, "infeasible": 0.0, "undetermined": 0.0}
    assert p.status_at([[0.7, 0.7], [0.2, 0.2]]).tolist() == [OUTSIDE, FEASIBLE]
    assert "0 infeasible" in repr(p)
    empty = hand(feasible=[], infeasible=[], undetermined=[])
    assert empty.status_at([0.5, 0.5]) == OUTSIDE
    assert same(Paving.from_json(empty.to_json()), empty)


def test_status_at_interior_boundary_and_outside() -> None:
    p = hand()
    points = [
        [0.25, 0.5],  # inside feasible
        [0.75, 0.25],  # inside infeasible
        [0.75, 0.75],  # inside undetermined
        [0.5, 0.25],  # feasible | infeasible face: ambiguous
        [0.75, 0.5],  # infeasible | undetermined face
        [0.5, 0.5],  # the corner of all three
        [0.0, 0.0],  # the design box's corner, one feasible box
        [1.0, 0.25],  # the design box's edge, one infeasible box
        [1.5, 0.5],  # outside the design box
        [-1e-300, 0.5],  # just outside
    ]
    expected = [FEASIBLE, INFEASIBLE, UNDETERMINED] + [UNDETERMINED] * 3
    expected += [FEASIBLE, INFEASIBLE, OUTSIDE, OUTSIDE]
    status = p.status_at(points)
    assert status.dtype == np.int8 and status.tolist() == expected
    one = p.status_at([0.25, 0.5])
    assert one.shape == () and one == FEASIBLE


def test_status_on_a_face_shared_by_one_class_keeps_that_class() -> None:
    p = hand(feasible=[[[0, 0.5], [0, 0.5]], [[0, 0.5], [0.5, 1]]])
    assert p.status_at([0.25, 0.5]) == FEASIBLE


def test_status_in_a_gap_of_an_incomplete_paving_is_outside() -> None:
    p = hand(undetermined=[])
    assert p.status_at([0.75, 0.75]) == OUTSIDE


def test_status_at_many_points_and_boxes_matches_a_loop() -> None:
    # A 40 x 40 grid of cells (1600 boxes, several chunks) against 2000 points.
    rng = np.random.default_rng(7)
    edges = np.linspace(0.0, 1.0, 41)
    cells = np.array(
        [[[edges[a], edges[a + 1]], [edges[b], edges[b + 1]]] for a in range(40) for b in range(40)]
    )
    label = rng.integers(0, 3, len(cells))
    p = hand(
        feasible=cells[label == 0], infeasible=cells[label == 1], undetermined=cells[label == 2]
    )
    pts = rng.uniform(-0.1, 1.1, (2000, 2))
    status = p.status_at(pts)
    codes = np.array([FEASIBLE, INFEASIBLE, UNDETERMINED])
    for k in range(0, 2000, 97):
        x = pts[k]
        inside = ((cells[:, :, 0] <= x) & (x <= cells[:, :, 1])).all(axis=1)
        classes = set(codes[label[inside]].tolist())
        want = OUTSIDE if not classes else classes.pop() if len(classes) == 1 else UNDETERMINED
        assert status[k] == want


def test_status_at_validates_points() -> None:
    p = hand()
    with pytest.raises(ValueError, match=r"points must have shape \(P, 2\)"):
        p.status_at([[0.1, 0.2, 0.3]])
    with pytest.raises(ValueError, match="points"):
        p.status_at([[0.1, np.nan]])
    with pytest.raises(TypeError, match="points"):
        p.status_at("a")


def test_csv_content(tmp_path: Path) -> None:
    path = tmp_path / "paving.csv"
    assert hand().to_csv(path) is None
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["status", "x_lo", "x_hi", "y_lo", "y_hi"]
    assert rows[1:] == [
        ["feasible", "0.0", "0.5", "0.0", "1.0"],
        ["infeasible", "0.5", "1.0", "0.0", "0.5"],
        ["undetermined", "0.5", "1.0", "0.5", "1.0"],
    ]


def test_json_round_trip_is_exact(tmp_path: Path) -> None:
    third = 1.0 / 3.0
    p = hand(feasible=[[[0, third], [0, 1]], [[third, 0.5], [0, 0.1]]], eps=0.1 + 0.2, evaluated=17)
    text = p.to_json()
    q = Paving.from_json(text)
    assert same(p, q) and q.feasible[0, 0, 1] == third and q.eps == 0.1 + 0.2
    assert not q.feasible.flags.writeable
    path = tmp_path / "paving.json"
    assert p.to_json(path) == text
    assert same(Paving.from_json(path), p) and same(Paving.from_json(str(path)), p)


def test_from_json_names_missing_fields() -> None:
    with pytest.raises(ValueError, match="lacks eps, evaluated"):
        Paving.from_json(
            '{"names": ["x"], "box": [[0, 1]], "feasible": [],'
            ' "infeasible": [], "undetermined": []}'
        )


def _paving(d: int) -> Paving:
    box = [[0.0, 1.0]] * d
    half = [[0.0, 0.5]] + [[0.0, 1.0]] * (d - 1)
    other = [[0.5, 1.0]] + [[0.0, 1.0]] * (d - 1)
    return Paving(tuple(f"p{k}" for k in range(d)), box, [half], [], [other], 0.5, 1)


@pytest.mark.parametrize("d", [1, 2, 3, 4])
def test_plot_returns_a_figure(d: int) -> None:
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    fig = _paving(d).plot(slices=3)
    assert isinstance(fig, Figure)
    axs = fig.axes
    assert len(axs) == (1 if d < 3 else 3)
    assert axs[0].get_xlabel() == "p0"
    assert sum(len(c.get_paths()) for c in axs[0].collections) == 2
    labels = [t.get_text() for t in axs[-1].get_legend().get_texts()]
    assert labels == ["feasible 50.0 %", "infeasible 0.0 %", "undetermined 50.0 %"]
    if d >= 2:
        assert axs[0].get_ylabel() == "p1"
    if d >= 3:
        assert [a.get_title() for a in axs] == ["p2 = 0.1667", "p2 = 0.5", "p2 = 0.8333"]


@pytest.mark.parametrize("d", [1, 2, 3])
def test_plot_legend_hides_no_box(d: int) -> None:
    pytest.importorskip("matplotlib")
    # The undetermined half is on the right, where a legend inside the axes would sit.
    fig = _paving(d).plot(slices=2)
    fig.draw_without_rendering()
    (legend,) = [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    box = legend.get_window_extent()
    for ax in fig.axes:
        assert not box.overlaps(ax.get_window_extent()), ax


def test_plot_shows_the_title_and_the_axes_units() -> None:
    pytest.importorskip("matplotlib")
    fig = _paving(3).plot(slices=2, title="every design\nmeets it", units={"p0": "N/m", "p2": "kg"})
    assert fig.get_suptitle() == "every design\nmeets it"
    assert fig.axes[0].get_xlabel() == "p0 [N/m]" and fig.axes[0].get_ylabel() == "p1"
    assert [a.get_title() for a in fig.axes] == ["p2 = 0.25 kg", "p2 = 0.75 kg"]


def test_suspension_design_map_names_requirements_load_and_units(tmp_path: object) -> None:
    pytest.importorskip("matplotlib")
    from ivexpm import suspension_design

    drawn: dict[str, object] = {}
    plot = Paving.plot

    def spy(self: Paving, *args: object, **kwargs: object) -> object:
        drawn.update(kwargs)
        return plot(self, *args, **kwargs)  # type: ignore[arg-type]

    p = Paving(("ks", "cp"), [[1e4, 4e4], [500, 4000]], [[[1e4, 4e4], [500, 4000]]], [], [], 1.0, 1)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Paving, "plot", spy)
        suspension_design.write(p, f"{tmp_path}/out")
    title = str(drawn["title"])
    for words in (
        "ms in [480, 580] kg",
        "|susp_travel| ≤ 0.11 m",
        "|body_acc| ≤ 2.5 m/s²",
        "|z_s| ≤ 0.002 m after 2.5 s",
        "snap",
        "ks ±0.2 %",
    ):
        assert words in title, words
    units = drawn["units"]
    assert units["ks"] == "N/m" and units["cp"] == "N·s/m"  # type: ignore[index]


def test_plot_slices_show_only_boxes_holding_the_slice_value() -> None:
    pytest.importorskip("matplotlib")
    p = Paving(("a", "b", "c"), [[0, 1]] * 3, [[[0, 1], [0, 1], [0, 0.5]]], [], [], 0.5, 1)
    fig = p.plot(axes=(1, 0), slices=2)
    counts = [sum(len(c.get_paths()) for c in a.collections) for a in fig.axes]
    assert counts == [1, 0]
    assert fig.axes[0].get_xlabel() == "b" and fig.axes[0].get_ylabel() == "a"
    assert [a.get_title() for a in fig.axes] == ["c = 0.25", "c = 0.75"]


def test_plot_into_given_axes_and_bad_arguments() -> None:
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.subplots()
    assert _paving(2).plot(ax=ax) is fig
    axs = Figure().subplots(1, 2)
    assert _paving(3).plot(ax=axs, slices=2) is axs[0].figure
    with pytest.raises(ValueError, match="ax must hold 4 Axes"):
        _paving(3).plot(ax=axs)
    with pytest.raises(ValueError, match="axes must be two different"):
        _paving(2).plot(axes=(1, 1))
    with pytest.raises(ValueError, match="axes"):
        _paving(2).plot(axes=(0, 2))
    with pytest.raises(ValueError, match="slices"):
        _paving(3).plot(slices=0)
    with pytest.raises(TypeError, match="title must be a string"):
        _paving(2).plot(title=3)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="units must be a mapping"):
        _paving(2).plot(units="N/m")  # type: ignore[arg-type]
