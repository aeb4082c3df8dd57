"""The report's figures say what they show: the transient window is marked and named, angle
axes carry their scale in the unit (no exponent or offset on the ticks), the torque figure has a
panel on the steady part alone, the switching figure shows sat beside tanh; and importing
hexarot.plotting leaves matplotlib's backend alone.

The runs here are synthetic (:func:`_result`), so every expected number is known exactly.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings

import matplotlib

matplotlib.use("Agg")  # this test process only; the library itself chooses no backend
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from hexarot.closed_loop import ClosedLoopResult  # noqa: E402
from hexarot.errors import InvalidInputError  # noqa: E402
from hexarot.plotting import (  # noqa: E402
    angle_unit,
    plot_compare,
    plot_errors,
    plot_mass_sweep,
    plot_switching,
    plot_torques,
    save_scenario_figures,
    transient_label,
)

DT = 1e-3
T = np.arange(0.0, 4.0 + DT / 2, DT)
TRANSIENT = 1.5  # not 1.0, so that a hard-coded window would show


def _result(error=None, tau=None, t=T, status="ok", failure_time=None) -> ClosedLoopResult:
    """A run whose pose error is ``error`` (desired = 0) and whose torques are ``tau``."""
    n = len(t)
    z = np.zeros((n, 6))
    return ClosedLoopResult(
        t=t, pose=z.copy() if error is None else np.asarray(error, float), pose_rate=z,
        desired=z, desired_rate=z, motor_angles=z, motor_rates=z,
        tau=z.copy() if tau is None else np.asarray(tau, float),
        closure_residual=np.full(n, np.nan), S=z, controller="smc", rate=1000.0, dt=DT,
        integrator="rk4", platform_mass=6.0, status=status, failure_time=failure_time)


def _circle_like_error() -> np.ndarray:
    """Positions of mm, angles of 1e-5-1e-4 rad: the circle's magnitudes, for which
    matplotlib's default ticks read "0.0001" on one axis and "1e-5" on the next."""
    e = np.zeros((len(T), 6))
    e[:, 0] = 6e-6 * np.sin(2 * T)
    e[:, 1] = -4.6e-3 * np.exp(-10 * T)
    e[:, 2] = -1.2e-3 * np.exp(-10 * T)
    e[:, 3] = 1.2e-4 * np.sin(3 * T)
    e[:, 4] = 7.8e-5 * np.cos(5 * T)
    e[:, 5] = 4.1e-5 * np.sin(7 * T) + 1e-5
    return e


def _span_x(ax) -> list[tuple[float, float]]:
    """x-ranges of the axvspan rectangles of ``ax`` (x in data, y spanning the axes)."""
    out = []
    for p in ax.patches:
        if isinstance(p, Rectangle) and p.get_transform().contains_branch_seperately(
                ax.transData) == (True, False):
            out.append((p.get_x(), p.get_x() + p.get_width()))
    return out


def _legend_texts(fig) -> list[str]:
    legends = list(fig.legends) + [a.get_legend() for a in fig.axes if a.get_legend()]
    return [t.get_text() for leg in legends for t in leg.get_texts()]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_transient_label_names_the_window():
    assert transient_label(1.5) == "transient (excluded from the metrics): 0-1.5 s"
    assert transient_label(1.0).endswith(": 0-1 s")


def _figures_with_transient():
    err = _circle_like_error()
    tau = np.tile(10 * np.sin(T)[:, None], (1, 6))
    return {
        "position errors": plot_errors(_result(err), (0, 1, 2), TRANSIENT),
        "orientation errors": plot_errors(_result(err), (3, 4, 5), TRANSIENT),
        "mass sweep": plot_mass_sweep({6.0: _result(err), 60.0: _result(2 * err)}, 3,
                                      TRANSIENT),
        "compare": plot_compare({"a": _result(err), "b": _result(err)}, 2, transient=TRANSIENT),
        "torques": plot_torques(_result(err, tau), TRANSIENT),
    }


def test_error_and_torque_figures_mark_and_name_the_transient_window():
    for name, fig in _figures_with_transient().items():
        # the torque figure's zoom panel starts after the window, so carries no span
        axes = fig.axes[:1] if name == "torques" else fig.axes
        for ax in axes:
            # exact: the span is drawn from the window's own numbers
            assert _span_x(ax) == [(0.0, TRANSIENT)], (name, ax.get_ylabel())
        texts = _legend_texts(fig)
        assert texts.count(transient_label(TRANSIENT)) == 1, (name, texts)


def test_span_stops_at_the_data_of_a_run_shorter_than_the_window():
    short = T[T <= 0.3]
    err = _circle_like_error()[:len(short)]
    fig = plot_errors(_result(err, t=short), (0, 1, 2), TRANSIENT)
    # the whole run is transient: shaded to its end, the legend still names the window
    assert all(_span_x(ax) == [(0.0, short[-1])] for ax in fig.axes)
    assert transient_label(TRANSIENT) in _legend_texts(fig)
    # beside a full-length run the span is the whole window again
    fig = plot_mass_sweep({6.0: _result(err, t=short), 15.0: _result(_circle_like_error())}, 0,
                          TRANSIENT)
    assert _span_x(fig.axes[0]) == [(0.0, TRANSIENT)]


def test_no_span_without_a_window():
    fig = plot_errors(_result(_circle_like_error()), (3, 4, 5))
    assert all(_span_x(ax) == [] for ax in fig.axes)
    assert not any("transient" in t for t in _legend_texts(fig))


@pytest.mark.parametrize("peak, unit", [(1.5, "rad"), (0.52, "mrad"), (3.7e-3, "mrad"),
                                        (1.2e-4, "µrad"), (4e-8, "nrad")])
def test_angle_unit_brings_the_peak_into_one_to_a_thousand(peak, unit):
    got, scale = angle_unit(peak)
    assert got == unit
    assert 1.0 <= scale * peak < 1000.0


_PLAIN = re.compile(r"^[\u2212-]?\d+(\.\d+)?$")  # matplotlib writes minus as U+2212


def _check_plain_ticks(fig, axes, unit, scale, errors):
    fig.canvas.draw()
    for ax, e in zip(axes, errors, strict=True):
        labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
        assert labels and all(_PLAIN.match(s) for s in labels), labels
        # no hidden offset or exponent: each label reads its tick's value
        locs = [loc for loc, t in zip(ax.get_yticks(), ax.get_yticklabels(), strict=True)
                if t.get_text()]
        values = [float(s.replace("\u2212", "-")) for s in labels]
        # labels print each tick to the step's decimals: equal to it but for the last bits
        np.testing.assert_allclose(values, locs, atol=1e-9 * max(map(abs, locs)))
        assert ax.yaxis.get_offset_text().get_text() == ""
        assert ax.get_ylabel().endswith(f"({unit})")
        # the curve is the error in that unit: exact up to one rounding of the product, u =
        # 1.1e-16 relative (rtol 1e-15: 9x)
        np.testing.assert_allclose(ax.lines[0].get_ydata(), scale * e, rtol=1e-15)


def test_orientation_axes_share_one_tick_format():
    err = _circle_like_error()
    fig = plot_errors(_result(err), (3, 4, 5), TRANSIENT)
    # one unit for the figure, from its largest angle (1.2e-4 rad -> 120 urad)
    _check_plain_ticks(fig, fig.axes, "µrad", 1e6, [err[:, i] for i in (3, 4, 5)])
    fig = plot_mass_sweep({6.0: _result(err)}, 4, TRANSIENT)
    _check_plain_ticks(fig, fig.axes, "µrad", 1e6, [err[:, 4]])
    fig = plot_compare({"a": _result(100 * err)}, 3, transient=TRANSIENT)
    _check_plain_ticks(fig, fig.axes, "mrad", 1e3, [100 * err[:, 3]])
    # a steady tilt with a small ripple: without the plain formatter, "+500" above the axis
    tilt = np.zeros((len(T), 6))
    tilt[:, 3] = 0.5 + 1e-6 * np.sin(T)
    fig = plot_mass_sweep({60.0: _result(tilt)}, 3, TRANSIENT)
    _check_plain_ticks(fig, fig.axes, "mrad", 1e3, [tilt[:, 3]])


def test_position_axes_stay_in_mm_without_exponent():
    err = _circle_like_error()
    fig = plot_errors(_result(err), (0, 1, 2), TRANSIENT)
    _check_plain_ticks(fig, fig.axes, "mm", 1e3, [err[:, i] for i in (0, 1, 2)])
    # a steady offset with a small ripple (a heavy plant's sag): matplotlib's default ticks
    # would put "+5" above the axis and only the ripple beside it
    sag = np.zeros((len(T), 6))
    sag[:, 2] = 5e-3 + 1e-9 * np.sin(T)
    fig = plot_mass_sweep({60.0: _result(sag)}, 2, TRANSIENT)
    _check_plain_ticks(fig, fig.axes, "mm", 1e3, [sag[:, 2]])


def _spiky_torques() -> np.ndarray:
    """A reaching-phase spike of 150 N m dying out in ~50 ms on top of +-12 N m steady waves."""
    steady = 12.0 * np.sin(np.pi * T[:, None] + np.arange(6)[None, :])
    return steady + 150.0 * np.exp(-T[:, None] / 0.01)


def test_torque_zoom_panel_holds_the_steady_part_not_the_spike():
    tau = _spiky_torques()
    fig = plot_torques(_result(tau=tau), TRANSIENT)
    assert len(fig.axes) == 2
    full, zoom = fig.axes
    after = T >= TRANSIENT
    lo, hi = tau[after].min(), tau[after].max()
    y0, y1 = zoom.get_ylim()
    # contains the steady part; matplotlib's autoscale pads 5 % of the range each side, so
    # anything beyond 10 % of the range would mean the spike (or something else) got in
    assert y0 <= lo and y1 >= hi
    assert y1 - y0 <= 1.1 * (hi - lo) + 1e-9
    assert y1 < tau.max() and tau.max() > 10 * hi  # the spike is off the zoom's scale ...
    assert full.get_ylim()[1] >= tau.max()  # ... and on the full panel's
    assert zoom.get_xlim() == (TRANSIENT, T[-1])


def test_torque_figure_without_window_or_steady_part_is_one_panel():
    tau = _spiky_torques()
    assert len(plot_torques(_result(tau=tau)).axes) == 1
    short = T[T < 0.5]
    assert len(plot_torques(_result(tau=tau[:len(short)], t=short), TRANSIENT).axes) == 1


def _switching_runs():
    """sat and tanh equal after a 50 ms reaching phase (inside the boundary layer both are
    nearly linear), sign chattering at +-300 N m around them."""
    base = 10.0 * np.sin(T)[:, None] * np.ones(6)
    sat = base + 150.0 * np.exp(-T[:, None] / 0.01)
    tanh = sat - 20.0 * np.exp(-T[:, None] / 0.01) + 1e-9
    sign = base + 300.0 * np.where(np.arange(len(T)) % 2 == 0, 1.0, -1.0)[:, None]
    return {"sat": _result(tau=sat), "sign": _result(tau=sign), "tanh": _result(tau=tanh)}


def test_switching_figure_shows_sat_beside_tanh():
    runs = _switching_runs()
    fig = plot_switching(runs, 0, 1.0, "circle")
    pair = [ax for ax in fig.axes if {ln.get_label() for ln in ax.lines} == {"sat", "tanh"}]
    assert len(pair) == 1, [[ln.get_label() for ln in ax.lines] for ax in fig.axes]
    ax = pair[0]
    sat, tanh = (next(ln for ln in ax.lines if ln.get_label() == k) for k in ("sat", "tanh"))
    # told apart by colour and dash, and sat is wider and underneath: it shows around tanh
    # even where the two coincide
    assert sat.get_color() != tanh.get_color()
    assert sat.get_linestyle() == "-" and tanh.get_linestyle() not in ("-", "None")
    assert sat.get_linewidth() >= 2 * tanh.get_linewidth()
    assert sat.get_zorder() < tanh.get_zorder()
    # sign's +-300 N m is not on this axis
    assert ax.get_ylim()[1] < 300.0
    # and a log panel of |tanh - sat|, the difference the eye cannot see above
    logs = [a for a in fig.axes if a.get_yscale() == "log"]
    assert len(logs) == 1
    d = np.abs(runs["tanh"].tau[:, 0] - runs["sat"].tau[:, 0])
    np.testing.assert_allclose(logs[0].lines[0].get_ydata(), d, rtol=1e-12)


def test_switching_figure_names_bad_keys():
    runs = _switching_runs()
    with pytest.raises(InvalidInputError, match="bogus"):
        plot_switching({**runs, "bogus": runs["sat"]})
    with pytest.raises(InvalidInputError, match="include sat"):
        plot_switching({"tanh": runs["tanh"]})
    with pytest.raises(InvalidInputError, match="motor 6"):
        plot_switching(runs, motor=6)


def test_saving_closes_its_figures_and_only_those(tmp_path):
    mine = plt.figure()
    before = set(plt.get_fignums())
    paths = save_scenario_figures(_result(_circle_like_error(), _spiky_torques()), tmp_path,
                                  TRANSIENT)
    assert set(plt.get_fignums()) == before and mine.number in before
    assert [p.name for p in paths] == ["path.png", "position_errors.png",
                                       "orientation_errors.png", "torques.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)


def _python(code: str, env: dict) -> str:
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_import_leaves_the_backend_alone():
    env = {**os.environ, "MPLBACKEND": "template"}
    code = ("import matplotlib; b = matplotlib.get_backend(); r = matplotlib.rcParams['backend']; "
            "import hexarot.plotting; "
            "print(b, matplotlib.get_backend(), r, matplotlib.rcParams['backend'])")
    assert _python(code, env).split() == ["template"] * 4


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="display discovery is X11/Wayland")
def test_headless_library_use_falls_back_to_agg(tmp_path):
    env = {k: v for k, v in os.environ.items()
           if k not in ("MPLBACKEND", "DISPLAY", "WAYLAND_DISPLAY")}
    png = tmp_path / "t.png"
    code = ("import numpy as np, matplotlib; from hexarot.plotting import plot_torque_profile, "
            "save_figure; t = np.linspace(0, 1, 11); "
            "save_figure(plot_torque_profile({'t': t, 'tau': np.ones((11, 6))}), "
            f"{str(png)!r}); print(matplotlib.get_backend())")
    assert _python(code, env) == "agg"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_subset_of_the_figures_is_written_and_an_unknown_name_is_refused(tmp_path):
    res = _result(_circle_like_error(), _spiky_torques())
    paths = save_scenario_figures(res, tmp_path, TRANSIENT, ["torques.png", "path.png"])
    assert [p.name for p in paths] == ["torques.png", "path.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["path.png", "torques.png"]
    with pytest.raises(InvalidInputError, match=r"'speed.png'.*path.png, position_errors.png"):
        save_scenario_figures(res, tmp_path, TRANSIENT, ["speed.png"])


def test_a_run_ending_at_the_transient_has_no_zoom_panel_and_no_warning():
    """A 1 s run with a 1 s window has one steady sample: no zero-width panel (matplotlib
    warned "identical low and high xlims")."""
    t = np.arange(1001) * DT
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = plot_torques(_result(tau=np.ones((len(t), 6)), t=t), t[-1])
    assert len(fig.axes) == 1
