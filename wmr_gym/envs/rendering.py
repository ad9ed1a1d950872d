"""Matplotlib drawing of a tracking episode: reference, trail, robot, point B."""

from __future__ import annotations

from collections.abc import Sequence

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

    def draw(self, reference_xy: NDArray[np.float64], trail: Sequence[NDArray[np.float64]],
             pose: NDArray[np.float64], reference_pose: NDArray[np.float64],
             point_b: float | None = None, robot_radius: float = 0.2) -> NDArray[np.uint8]:
        """Render one frame and return it as ``uint8`` ``(H, W, 3)``."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        ax = self.ax
        ax.clear()
        ax.plot(reference_xy[:, 0], reference_xy[:, 1], "--", color="0.6", lw=1, label="reference")
        tr = np.asarray(trail)
        if len(tr):
            ax.plot(tr[:, 0], tr[:, 1], color="tab:blue", lw=1.5, label="robot")
        x, y, th = pose
        ax.add_patch(_circle((x, y), robot_radius, "tab:blue"))
        ax.arrow(x, y, 1.5 * robot_radius * np.cos(th), 1.5 * robot_radius * np.sin(th),
                 width=0.02, color="k", length_includes_head=True)
        ax.plot(reference_pose[0], reference_pose[1], "o", color="tab:red", ms=5,
                label="reference now")
        if point_b is not None:
            ax.plot(x + point_b * np.cos(th), y + point_b * np.sin(th), "s", color="tab:green",
                    ms=5, label="point B")
        pts = np.vstack([reference_xy[:, :2], pose[None, :2]] + ([tr[:, :2]] if len(tr) else []))
        lo, hi = pts.min(0) - 0.5, pts.max(0) + 0.5
        centre, half = (lo + hi) / 2, (hi - lo).max() / 2
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(loc="upper right", fontsize=7)
        canvas = FigureCanvasAgg(self.fig)
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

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
