"""The overview figure (quad_sitl.plots): what a user opens after ``quad-sitl sim --plot``."""

import pytest

from quad_sitl import plots, scenario, sim


@pytest.fixture(scope="module")
def figure():
    sc = scenario.load("paper")
    trace = sim.run(sc, duration_s=2.0)
    fig = plots.overview_figure(trace.data, [e.t_s for e in sc.events], title="paper: test")
    fig.canvas.draw()
    yield fig
    import matplotlib.pyplot as plt

    plt.close(fig)


def _labels(ax):
    out = [ax.xaxis.label, ax.yaxis.label, ax.title]
    if hasattr(ax, "zaxis"):
        out.append(ax.zaxis.label)
    return [t for t in out if t.get_text()]


def test_no_axis_label_or_title_lands_on_another_panel(figure):
    """The 3-D panel's "Z [m]" used to land on the tracking-error panel's tick labels."""
    r = figure.canvas.get_renderer()
    panels = [ax.get_tightbbox(r) for ax in figure.axes]
    labels = [(i, t.get_text(), t.get_window_extent(r))
              for i, ax in enumerate(figure.axes) for t in _labels(ax)]
    assert any(text == "Z [m]" for _, text, _ in labels)
    clashes = [(text, figure.axes[j].get_title()) for i, text, box in labels
               for j, panel in enumerate(panels) if i != j and box.overlaps(panel)]
    assert not clashes, clashes


def test_overview_writes_a_png(tmp_path):
    sc = scenario.load("paper")
    trace = sim.run(sc, duration_s=1.0)
    path = plots.overview(trace.data, [], tmp_path / "o.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
