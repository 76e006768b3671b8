"""uneven.plots: figures that say what ran, targets, readable torques, snapshots at the events, the API."""

from __future__ import annotations

import subprocess
import sys

import matplotlib.colors
import numpy as np
import pytest

import uneven
from uneven.reports import plots

# one pytest-xdist worker builds the module-scoped fixture once for all the module's tests (--dist loadgroup)
pytestmark = pytest.mark.xdist_group("plots")


@pytest.fixture(scope="module")
def jointed():
    return uneven.run("jointed-toe")


@pytest.fixture(scope="module")
def rotating():
    return uneven.run("rotating-surface", overrides=["controller.kdx=150"])


def test_run_title_names_scenario_controller_plant_and_every_override():
    sc = uneven.load_scenario("jointed-toe", ["plant=mujoco", "contact.model=real", "controller.kpx=50"])
    assert plots.run_title(sc.resolved, sc.overrides) == (
        "jointed-toe: controller com-knee, plant mujoco (real contact), "
        "--set plant=mujoco, --set contact.model=real, --set controller.kpx=50"
    )


def test_robust_limits_clip_an_initial_spike_only():
    t = np.linspace(0.0, 3.0, 1501)
    smooth = np.sin(3 * t)[:, None]
    lo, hi, clipped = plots.robust_limits(t, smooth)
    assert not clipped and lo <= smooth.min() and hi >= smooth.max()
    spiky = smooth.copy()
    spiky[:3] = 50.0
    lo, hi, clipped = plots.robust_limits(t, spiky)
    assert clipped and hi < 2.0 and lo <= -0.99


def test_figure_title_targets_and_readable_torques(rotating):
    fig = plots.figure(rotating)
    assert fig._suptitle.get_text() == (
        "rotating-surface: controller inertial-coupling, plant pinocchio, --set controller.kdx=150"
    )
    ax_a, ax_b, _, ax_d = fig.axes[:4]
    assert "target $x_{gd}$" in [line.get_label() for line in ax_a.get_lines()]
    assert "target $\\phi_d$" in [line.get_label() for line in ax_b.get_lines()]
    tau = rotating.trajectory.tau
    lo, hi = ax_d.get_ylim()
    assert tau.max() > hi  # the t = 0 spike is clipped ...
    late = tau[rotating.trajectory.t > 0.5]
    assert lo <= late.min() and late.max() <= hi  # ... and the rest fits
    assert hi - lo < 0.5 * (tau.max() - tau.min())
    assert "clipped" in ax_d.get_title()


def test_snapshots_include_every_event_with_distinct_link_colours(jointed):
    strike = jointed.trajectory.events[0].time
    rows = plots.snapshot_rows(jointed.trajectory.t, [strike], 7)
    assert len(rows) == 7 and rows[0] == 0 and rows[-1] == len(jointed.trajectory.t) - 1
    assert int(np.searchsorted(jointed.trajectory.t, strike)) in rows
    fig = plots.snapshots(jointed)
    titles = [ax.get_title() for ax in fig.axes]
    assert sum("heel strike" in t for t in titles) == 1
    legend = fig.legends[0]
    labels = [t.get_text() for t in legend.get_texts()]
    links = [link.name for link in jointed.scenario.robot.links]
    assert labels[: len(links)] == links and "CoM" in labels
    colours = {matplotlib.colors.to_hex(h.get_color()) for h in legend.legend_handles[: len(links)]}
    assert len(colours) == len(links)
    assert fig._suptitle.get_text().startswith("jointed-toe: controller com-knee, plant pinocchio")


@pytest.mark.slow
def test_real_contact_snapshots_draw_the_step(tmp_path):
    result = uneven.run("jointed-toe", overrides=["plant=mujoco", "contact.model=real", "duration=0.2"])
    fig = plots.snapshots(result, tmp_path / "s.png", count=3)
    h = result.scenario.resolved["contact"]["step_height"]
    ground = fig.axes[0].get_lines()[0].get_xydata()
    assert np.isclose(ground[:, 1].min(), -h) and np.isclose(ground[:, 1].max(), 0.0)
    assert (tmp_path / "s.png").stat().st_size > 0


@pytest.mark.slow
def test_animation_and_viewer_from_a_result(tmp_path):
    result = uneven.run("rotating-surface", overrides=["duration=0.2"])
    assert plots.animation(result, tmp_path / "a.gif", fps=10) == 3
    assert (tmp_path / "a.gif").read_bytes()[:6] == b"GIF89a"
    plots.viewer(result, tmp_path / "v.html")
    assert "window.unevenViewer" in (tmp_path / "v.html").read_text()
    with pytest.raises(ValueError, match="suffix must be .gif or .mp4"):
        plots.animation(result, tmp_path / "a.avi")


@pytest.mark.slow
def test_importing_plots_keeps_the_users_backend():
    code = "import matplotlib; matplotlib.use('svg'); import uneven.plots; print(matplotlib.get_backend())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "svg", out.stderr


def test_snapshots_at_chosen_times(jointed):
    fig = plots.snapshots(jointed, times=[0.0, 0.8, 2.5])
    titles = [ax.get_title() for ax in fig.axes]
    assert [t.split("\n")[0] for t in titles] == ["t = 0.000 s", "t = 0.800 s", "t = 2.500 s"]
