"""Matplotlib drawing of a tracking episode: reference, trail, robot, point B."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["TrackingRenderer"]


class TrackingRenderer:
    """Draws frames of one robot tracking a reference.

    Parameters
    ----------
    size : int
        Frame width and height [px].
    """

    def __init__(self, size: int = 480) -> None:
        from matplotlib.figure import Figure

        self.size = size
        self.fig = Figure(figsize=(size / 100, size / 100), dpi=100)
        self.ax = self.fig.add_axes((0.13, 0.11, 0.84, 0.86))  # room for both axis labels
        self._window = None
        self._artists: dict[str, Any] | None = None
        self._legend_key: tuple[bool, bool] | None = None

    def _make_artists(self, robot_radius: float) -> dict[str, Any]:
        """The frame's artists, made once and moved by each :meth:`draw` (clearing
        the axes and drawing them anew took half of a frame's time); in the order
        they are drawn (patches, then lines, each in the order added)."""
        from matplotlib.patches import FancyArrow

        ax = self.ax
        artists = {
            "reference": ax.plot([], [], "--", color="0.6", lw=1, label="reference")[0],
            "trail": ax.plot([], [], color="tab:blue", lw=1.5, label="robot")[0],
            "robot": ax.add_patch(_circle((0.0, 0.0), robot_radius, "tab:blue")),
            "heading": ax.add_patch(FancyArrow(0.0, 0.0, 1.0, 0.0, width=0.02, color="k",
                                               length_includes_head=True)),
            "reference now": ax.plot([], [], "o", color="tab:red", ms=5,
                                     label="reference now")[0],
            "point B": ax.plot([], [], "s", color="tab:green", ms=5, label="point B")[0],
        }
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        return artists

    def draw(self, reference_xy: NDArray[np.float64], trail: Sequence[NDArray[np.float64]],
             pose: NDArray[np.float64], reference_pose: NDArray[np.float64],
             point_b: float | None = None, robot_radius: float = 0.2) -> NDArray[np.uint8]:
        """Render one frame and return it as ``uint8`` ``(H, W, 3)``."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        if self._artists is None:
            self._artists = self._make_artists(robot_radius)
        a = self._artists
        a["reference"].set_data(reference_xy[:, 0], reference_xy[:, 1])
        tr = np.asarray(trail)
        a["trail"].set_data(tr[:, 0] if len(tr) else [], tr[:, 1] if len(tr) else [])
        x, y, th = pose
        a["robot"].set_center((x, y))
        a["robot"].set_radius(robot_radius)
        a["heading"].set_data(x=x, y=y, dx=1.5 * robot_radius * np.cos(th),
                              dy=1.5 * robot_radius * np.sin(th))
        a["reference now"].set_data([reference_pose[0]], [reference_pose[1]])
        if point_b is None:
            a["point B"].set_data([], [])
        else:
            a["point B"].set_data([x + point_b * np.cos(th)], [y + point_b * np.sin(th)])
        self._legend(a, len(tr) > 0, point_b is not None)
        pts = np.vstack([reference_xy[:, :2], pose[None, :2]] + ([tr[:, :2]] if len(tr) else []))
        lo, hi = pts.min(0) - 0.5, pts.max(0) + 0.5
        centre, half = (lo + hi) / 2, (hi - lo).max() / 2
        self.ax.set_xlim(centre[0] - half, centre[0] + half)
        self.ax.set_ylim(centre[1] - half, centre[1] + half)
        canvas = FigureCanvasAgg(self.fig)
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def _legend(self, artists: dict[str, Any], trail: bool, point_b: bool) -> None:
        """The legend of the ``artists`` that show something (made anew when that changes)."""
        if self._legend_key == (trail, point_b):
            return
        shown = ["reference", *(["trail"] if trail else []), "reference now",
                 *(["point B"] if point_b else [])]
        self.ax.legend(handles=[artists[name] for name in shown], loc="upper right",
                       fontsize=7)
        self._legend_key = (trail, point_b)

    def show(self, frame: NDArray[np.uint8], fps: float) -> None:
        """Display a frame in a window (``render_mode="human"``)."""
        import matplotlib.pyplot as plt

        if self._window is None:
            plt.ion()
            fig = plt.figure("wmr_gym")
            self._window = (fig, fig.add_axes((0, 0, 1, 1)))
            self._window[1].axis("off")
            self._image = self._window[1].imshow(frame)
        else:
            self._image.set_data(frame)
        plt.pause(1.0 / fps)

    def close(self) -> None:
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None


def _circle(centre: tuple[float, float], radius: float, color: str):
    from matplotlib.patches import Circle

    return Circle(centre, radius, fill=False, color=color, lw=2)
