"""The run figure shows the disturbances: push intervals shaded, the push force, support motion, measured - true.

Not pixel tests: the artists the figure code draws are checked against the run's own numbers.
"""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.patches import Rectangle

import uneven
from uneven.reports import plots
from uneven.reports.outputs import disturbance_columns

# push-recovery pushes at 0.5 s; here 30 N for 10 ms (five 2-ms samples) instead of its impulse over one period
PUSH = ["duration=0.7", "disturbance[0].impulse_x=0", "disturbance[0].force_x=30", "disturbance[0].duration=0.01"]


def _panels(fig):
    """Visible axes that carry a title, by their title's letter: '(a)' ... (twin axes have no title)."""
    return {ax.get_title().split(" ")[0]: ax for ax in fig.axes if ax.get_visible() and ax.get_title()}


def _spans(ax):
    return sorted(
        (p.get_x(), p.get_x() + p.get_width())
        for p in ax.patches
        if isinstance(p, Rectangle) and p.get_facecolor()[:3] == pytest.approx(_push_rgb())
    )


def _push_rgb():
    from matplotlib.colors import to_rgb

    return to_rgb(plots.PUSH_SPAN["color"])


# one pytest-xdist worker builds the module-scoped fixture once for all the module's tests (--dist loadgroup)
pytestmark = pytest.mark.xdist_group("disturbance_figures")


@pytest.fixture(scope="module")
def pushed():
    return uneven.run("push-recovery", overrides=PUSH, raise_on_failure=False)


@pytest.mark.slow
def test_undisturbed_run_has_the_four_panels_only():
    result = uneven.run("rotating-surface", overrides=["duration=0.1"])
    assert plots.disturbance_traces(result) is None
    fig = plots.figure(result)
    assert sorted(_panels(fig)) == ["(a)", "(b)", "(c)", "(d)"]
    assert all(not _spans(ax) for ax in fig.axes)


@pytest.mark.slow
def test_push_interval_shaded_on_every_panel_and_force_drawn(pushed):
    push = pushed.setup.pushes[0]
    assert (push.start, push.stop) == pytest.approx((0.5, 0.51))
    fig = plots.figure(pushed)
    panels = _panels(fig)
    assert sorted(panels) == ["(a)", "(b)", "(c)", "(d)", "(e)"]  # a push alone: no measured-minus-true panel
    for name, ax in panels.items():
        assert _spans(ax) == [pytest.approx((push.start, push.stop), abs=1e-12)], name
    labels = [h.get_label() for h in panels["(a)"].get_legend().legend_handles]
    assert "push (30, 0) N, 0.5-0.51 s" in labels
    (line,) = [ln for ln in panels["(e)"].get_lines() if ln.get_label() == "$f_x$"]
    t, f = line.get_xdata(), line.get_ydata()
    on = (t >= push.start - 1e-12) & (t < push.stop - 1e-12)
    assert on.sum() == 5  # the samples at 0.500 ... 0.508 s of a 2-ms period
    assert np.all(f[on] == 30.0) and np.all(f[~on] == 0.0)


@pytest.mark.slow
def test_two_pushes_give_two_spans(pushed):
    result = uneven.run(
        "push-recovery",
        overrides=[
            *PUSH,
            "disturbance[1].type=push",
            "disturbance[1].link=arm",
            "disturbance[1].force_z=-5",
            "disturbance[1].start=0.2",
            "disturbance[1].duration=0.05",
        ],
        raise_on_failure=False,
    )
    fig = plots.figure(result)
    for ax in _panels(fig).values():
        assert _spans(ax) == [pytest.approx((0.2, 0.25), abs=1e-12), pytest.approx((0.5, 0.51), abs=1e-12)]
    (fz,) = [ln for ln in _panels(fig)["(e)"].get_lines() if ln.get_label() == "$f_z$"]
    t = fz.get_xdata()
    assert np.all(fz.get_ydata()[(t >= 0.2 - 1e-12) & (t < 0.25 - 1e-12)] == -5.0)


def test_measured_minus_true_drawn_where_noise_acts():
    overrides = [
        "duration=0.2",
        "disturbance[0].type=sensor-noise",
        "disturbance[0].std_phi_deg=0.05",
        "disturbance[0].std_com_x=1e-4",
        "disturbance[0].seed=4",
    ]
    result = uneven.run("rotating-surface", overrides=overrides, raise_on_failure=False)
    cols, values = disturbance_columns(result)
    column = {c[0]: values[:, i] for i, c in enumerate(cols)}
    fig = plots.figure(result)
    panels = _panels(fig)
    assert sorted(panels) == ["(a)", "(b)", "(c)", "(d)", "(e)"]
    assert "measured minus true" in panels["(e)"].get_title()
    lines = {ln.get_label(): ln for ax in fig.axes for ln in ax.get_lines()}
    np.testing.assert_allclose(lines[r"$\phi$"].get_ydata(), np.degrees(column["meas_err_phi"]), rtol=1e-14)
    np.testing.assert_allclose(lines["$x_g$"].get_ydata(), column["meas_err_x_g"] * 1e3, rtol=1e-14)
    assert np.std(column["meas_err_phi"]) > 0.0
    # noise on phi and the CoM only: joint angles are measured exactly, so they are not drawn
    assert not any(label.startswith(r"$\theta$") for label in lines)


def test_support_motion_panel_draws_the_displacement_and_tilt():
    """The panel from given traces (the support-motion columns of timeseries.csv): mm and deg on two axes."""
    result = uneven.run("rotating-surface", overrides=["duration=0.1"])
    traj = result.trajectory
    s_x = 0.01 * np.sin(2 * np.pi * 2.0 * traj.t)
    tilt = np.radians(2.0) * np.sin(2 * np.pi * 1.0 * traj.t)
    traces = plots.DisturbanceTraces(support={"support_x": s_x, "support_tilt": tilt})
    fig = plots.time_histories(traj, ["ankle", "hip", "shoulder"], "t", disturbance=traces)
    panels = _panels(fig)
    assert panels["(e)"].get_title() == "(e) support motion"
    lines = {ln.get_label(): ln for ax in fig.axes for ln in ax.get_lines()}
    np.testing.assert_allclose(lines["floor displacement $s_x$"].get_ydata(), s_x * 1e3, rtol=1e-14)
    np.testing.assert_allclose(lines["deck tilt $s_{tilt}$"].get_ydata(), np.degrees(tilt), rtol=1e-14)
    assert len(panels) == 5 and sum(not ax.get_visible() for ax in fig.axes) == 1  # the empty sixth cell hidden


@pytest.mark.slow
def test_moving_floor_and_tilting_deck_figures_draw_the_support_motion_of_the_run():
    """Real runs: the panel's curves are the run's support_x / support_tilt columns, the targets move with them."""
    for name, column, label, factor in (
        ("moving-floor", "support_x", "floor displacement $s_x$", 1e3),
        ("tilting-deck", "support_tilt", "deck tilt $s_{tilt}$", 180.0 / np.pi),
    ):
        result = uneven.run(name, overrides=["duration=1.4"], raise_on_failure=False)
        cols, values = disturbance_columns(result)
        column_values = values[:, [c[0] for c in cols].index(column)]
        assert np.ptp(column_values) > 0.0
        fig = plots.figure(result)
        panels = _panels(fig)
        assert panels["(e)"].get_title() == "(e) support motion"
        lines = {ln.get_label(): ln for ax in fig.axes for ln in ax.get_lines()}
        np.testing.assert_allclose(lines[label].get_ydata(), column_values * factor, rtol=1e-14)
        if name == "moving-floor":  # the CoM target is relative to the floor
            target = lines["target $x_{gd} + s_x$ (on the moving floor)"].get_ydata()
            np.testing.assert_allclose(target, column_values * 1e3, rtol=1e-14, atol=1e-15)
        else:  # heel down on the deck
            flat = lines[r"heel down on the deck $\phi_{flat} + s_{tilt}$"].get_ydata()
            np.testing.assert_allclose(flat, np.degrees(np.radians(120.0) + column_values), rtol=1e-14)
