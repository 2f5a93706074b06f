"""Figures whose parts must not collide: colour bars, their labels and the plot area."""

from __future__ import annotations

import numpy as np


def _cliff_result(cbf: bool, x_end: float) -> dict:
    t = np.linspace(0.0, 20.0, 201)
    x = np.where(t < 10.0, 2.5, 0.9 + (x_end - 0.9) * (t - 10.0) / 10.0)
    y = np.where(t < 10.0, -3.0 + 0.45 * t, -0.2)
    return {
        "fell": not cbf,
        "cliff": {
            "cbf": cbf,
            "phases": {"approach_s": 10.0, "turn_s": 15.0, "left_s": 16.0, "end_s": 20.0},
            "trajectory": np.stack([t, x, y], axis=1).tolist(),
            "hazards": [[12.0, 2.38, -0.2, 0.0, 1.97, -0.2, 0.7],
                        [13.0, 2.36, -0.2, 0.0, 1.95, -0.2, 0.7]] if cbf else [],
        },
    }


def test_cliff_top_view_colour_bars_and_their_labels_overlap_nothing():
    import matplotlib.pyplot as plt

    from proprio_safe.sim.scene import load_scene
    from proprio_safe.viz.safety_plots import cliff_top_view_figure

    fig = cliff_top_view_figure({"with_cbf": _cliff_result(True, 1.8),
                                 "without_cbf": _cliff_result(False, 2.2)}, load_scene("cliff"))
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        main, *bars = fig.axes
        assert len(bars) == 2  # terrain height and hazard time
        # Each bar's full extent: the bar, its tick labels and its axis label.
        boxes = [b.get_tightbbox(renderer) for b in bars]
        assert not boxes[0].overlaps(boxes[1]), (boxes[0], boxes[1])
        plot_area = main.get_window_extent(renderer)
        for box in boxes:
            assert not box.overlaps(plot_area)
    finally:
        plt.close(fig)
