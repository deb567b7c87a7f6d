"""Matplotlib renderers of the OctArm envs (Agg; one figure per env, artists updated per frame).

Planar tasks draw the X-Z plane of the base frame: the backbone of every section (one colour
each), the tip (black dot), the target (red cross: the desired configuration's tip for
tracking, the tip target for self-motion, the operator's ``x_d`` for teleoperation), a dashed
ghost (the desired configuration for tracking, the goal shape for self-motion) and, for
teleoperation, the master arm's links; reaching adds the obstacles as grey discs. The
spatial (kinematic self-motion) arm is drawn in two orthographic views, front (X-Z) and side
(Y-Z); the spatial dynamic arm (SpatialTracking) in one matplotlib 3-D view with a fixed
camera and the backbone's shadow on the floor.

Frames use blitting: the static background (axes, grid, labels) is drawn once and cached,
each frame restores it and draws only the moving artists (about 100 frames/s at 320x320).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

SIZE_PX = 320
DPI = 100
SECTION_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd")
_PLANAR_VIEW = (("X", "Z"), np.eye(2))
_SPATIAL_VIEWS = ((("X", "Z"), np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])),
                  (("Y", "Z"), np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])))


class _View:
    """The artists of one projection of the scene."""

    def __init__(self, ax, n_sections: int, proj: np.ndarray, with_master: bool) -> None:
        self.ax, self.proj = ax, proj
        self.ghost, = ax.plot([], [], ls="--", color="0.55", lw=1.0)
        self.sections = [ax.plot([], [], color=SECTION_COLORS[i % 4], lw=3.0,
                                 solid_capstyle="round")[0] for i in range(n_sections)]
        self.tip, = ax.plot([], [], "o", color="k", ms=4)
        self.target, = ax.plot([], [], "x", color="crimson", ms=7, mew=1.5)
        self.master = (ax.plot([], [], "-o", color="0.35", lw=1.5, ms=3)[0]
                       if with_master else None)
        self.artists = [self.ghost, *self.sections, self.tip, self.target] + (
            [self.master] if self.master is not None else [])
        for art in self.artists:
            art.set_animated(True)
        self.obstacles: list = []  # reach: grey discs, made on the first frame that has them

    def _update_obstacles(self, obstacles: np.ndarray) -> None:
        """Discs ``(X, Z, radius)`` of the obstacles (planar view only: centred in the plane)."""
        from matplotlib.patches import Circle

        rows = np.asarray(obstacles, dtype=float).reshape(-1, 3)
        while len(self.obstacles) < rows.shape[0]:
            disc = Circle((0.0, 0.0), 0.0, facecolor="0.75", edgecolor="0.3", lw=0.8)
            disc.set_animated(True)
            self.ax.add_patch(disc)
            self.obstacles.append(disc)
            self.artists.insert(0, disc)
        for disc, (x, z, r) in zip(self.obstacles, rows, strict=False):
            disc.center, disc.radius = (x, z), r

    def _p(self, pts: np.ndarray) -> np.ndarray:
        return np.asarray(pts, dtype=float) @ self.proj.T

    def update(self, data: dict[str, Any]) -> None:
        pts = self._p(data["backbone"])
        n = len(self.sections)
        pps = (pts.shape[0] - 1) // n
        for i, line in enumerate(self.sections):
            seg = pts[i * pps:(i + 1) * pps + 1]
            line.set_data(seg[:, 0], seg[:, 1])
        self.tip.set_data(pts[-1:, 0], pts[-1:, 1])
        if data.get("ghost") is not None:
            g = self._p(data["ghost"])
            self.ghost.set_data(g[:, 0], g[:, 1])
        if data.get("target") is not None:
            t = self._p(np.asarray(data["target"])[None])
            self.target.set_data(t[:, 0], t[:, 1])
        if self.master is not None and data.get("master") is not None:
            m = self._p(data["master"])
            self.master.set_data(m[:, 0], m[:, 1])
        if data.get("obstacles") is not None:
            self._update_obstacles(data["obstacles"])


class ArmRenderer:
    """Reusable figure for one env; ``render(data)`` returns an RGB ``uint8`` frame
    (``None`` in human mode, which draws into a pyplot window). Human mode raises a
    RuntimeError at construction when matplotlib cannot open a window."""

    def __init__(self, n_sections: int, reach: float, spatial: bool, human: bool,
                 with_master: bool = False) -> None:
        self.human = human
        self.fig = _new_figure(human)
        views = _SPATIAL_VIEWS if spatial else (_PLANAR_VIEW,)
        # the planar arm stands on its base (Z >= 0 mostly); the spatial one may curl anywhere
        L = reach
        x_lim = (-0.65 * L, 0.65 * L) if spatial else (-0.75 * L, 0.75 * L)
        z_lim = (-0.55 * L, 0.75 * L) if spatial else (-0.35 * L, 1.15 * L)
        boxes = ([(0.12, 0.20, 0.40, 0.62), (0.59, 0.20, 0.40, 0.62)] if spatial
                 else [(0.14, 0.11, 0.82, 0.80)])
        self.views = []
        for ((xl, zl), proj), box in zip(views, boxes, strict=True):
            ax = self.fig.add_axes(box)
            ax.set_xlim(*x_lim)
            ax.set_ylim(*z_lim)
            ax.set_aspect("equal", adjustable="box")
            ax.tick_params(labelsize=6, length=2, pad=1)
            ax.grid(True, lw=0.3, alpha=0.5)
            ax.set_xlabel(f"{xl} [m]", fontsize=7, labelpad=1)
            if not self.views:  # the second spatial view shares the first one's Z label
                ax.set_ylabel(f"{zl} [m]", fontsize=7, labelpad=1)
            ax.axhline(0.0, color="0.3", lw=0.8)
            ax.axvline(0.0, color="0.7", lw=0.5)
            self.views.append(_View(ax, n_sections, proj, with_master))
        self.title = self.fig.text(0.5, 0.955, "", ha="center", va="center", fontsize=7,
                                   animated=True)
        self._background = None

    def render(self, data: dict[str, Any]) -> np.ndarray | None:
        for view in self.views:
            view.update(data)
        return self._frame(data, [(view.ax, view.artists) for view in self.views])

    def _frame(self, data: dict[str, Any], layers: list[tuple[Any, list[Any]]]
               ) -> np.ndarray | None:
        """Blit the moving ``(axes, artists)`` layers and the title over the cached background."""
        self.title.set_text(f"{data.get('title', '')}   t = {data.get('time', 0.0):.2f} s")
        canvas = self.fig.canvas
        if self._background is None:
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.fig.bbox)
        else:
            canvas.restore_region(self._background)
        for ax, artists in layers:
            for art in artists:
                ax.draw_artist(art)
        self.fig.draw_artist(self.title)
        if self.human:
            canvas.blit(self.fig.bbox)
            canvas.flush_events()
            return None
        return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        if self.human and self.fig is not None:
            import matplotlib.pyplot as plt
            plt.close(self.fig)
        self.fig = None


def _new_figure(human: bool) -> Figure:
    """A 320x320 figure: a pyplot window (human; RuntimeError without one) or an Agg canvas."""
    size = SIZE_PX / DPI
    if not human:
        fig = Figure(figsize=(size, size), dpi=DPI)
        FigureCanvasAgg(fig)
        return fig
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(size, size), dpi=DPI)
    problem = _no_window_reason(fig)
    if problem is not None:
        plt.close(fig)
        raise RuntimeError(problem)
    fig.show(warn=False)  # open the window now; frames are blitted into it
    return fig


def _no_window_reason(fig: Figure) -> str | None:
    """Why a pyplot figure cannot be shown in a window (None if it can): its canvas belongs to
    a non-interactive backend (Agg, PDF, SVG, inline ...; e.g. on a machine without a display)."""
    import matplotlib

    canvas = fig.canvas
    if getattr(type(canvas), "required_interactive_framework", None) is not None:
        return None
    return (f"render_mode='human' needs a window, but matplotlib's backend "
            f"{matplotlib.get_backend()!r} is not interactive (no display, or MPLBACKEND=Agg); "
            "use render_mode='rgb_array' to get the frames as arrays (e.g. for videos), or "
            "select an interactive backend (e.g. MPLBACKEND=TkAgg or QtAgg) on a machine with a "
            "display")


class Arm3DRenderer(ArmRenderer):
    """One matplotlib 3-D view of the spatial arm (``render_3d`` cores: SpatialTracking):
    fixed camera (``elev``, ``azim``), the same artists as the planar view (sections, tip,
    target, dashed ghost) plus their shadows on the floor ``Z = z_floor`` for depth; blitted
    over a cached background like :class:`ArmRenderer` (the camera never moves)."""

    ELEV, AZIM = 22.0, -58.0

    def __init__(self, n_sections: int, reach: float, human: bool) -> None:
        self.human = human
        self.fig = _new_figure(human)
        L = reach
        ax = self.fig.add_axes((-0.04, -0.02, 1.06, 0.97), projection="3d")
        ax.view_init(elev=self.ELEV, azim=self.AZIM)
        ax.set_xlim(-0.5 * L, 0.5 * L)
        ax.set_ylim(-0.5 * L, 0.5 * L)
        self.z_floor = -0.25 * L
        ax.set_zlim(self.z_floor, 0.75 * L)
        ax.set_box_aspect((1.0, 1.0, 1.0))
        for name, axis in (("X", ax.xaxis), ("Y", ax.yaxis), ("Z", ax.zaxis)):
            axis.set_label_text(f"{name} [m]", fontsize=6)
        ax.tick_params(labelsize=5, pad=0)
        ax.plot([0.0], [0.0], [0.0], "s", color="0.3", ms=4)  # the base
        self.ax = ax
        self.ghost, = ax.plot([], [], [], ls="--", color="0.55", lw=1.0)
        self.sections = [ax.plot([], [], [], color=SECTION_COLORS[i % 4], lw=3.0,
                                 solid_capstyle="round")[0] for i in range(n_sections)]
        self.shadow, = ax.plot([], [], [], color="0.75", lw=2.0)
        self.tip, = ax.plot([], [], [], "o", color="k", ms=4)
        self.target, = ax.plot([], [], [], "x", color="crimson", ms=7, mew=1.5)
        self.artists = [self.shadow, self.ghost, *self.sections, self.tip, self.target]
        for art in self.artists:
            art.set_animated(True)
        self.title = self.fig.text(0.5, 0.955, "", ha="center", va="center", fontsize=7,
                                   animated=True)
        self._background = None

    def render(self, data: dict[str, Any]) -> np.ndarray | None:
        pts = np.asarray(data["backbone"], dtype=float)
        n = len(self.sections)
        pps = (pts.shape[0] - 1) // n
        for i, line in enumerate(self.sections):
            seg = pts[i * pps:(i + 1) * pps + 1]
            line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
        self.shadow.set_data_3d(pts[:, 0], pts[:, 1], np.full(pts.shape[0], self.z_floor))
        self.tip.set_data_3d(pts[-1:, 0], pts[-1:, 1], pts[-1:, 2])
        if data.get("ghost") is not None:
            g = np.asarray(data["ghost"], dtype=float)
            self.ghost.set_data_3d(g[:, 0], g[:, 1], g[:, 2])
        if data.get("target") is not None:
            t = np.asarray(data["target"], dtype=float)[None]
            self.target.set_data_3d(t[:, 0], t[:, 1], t[:, 2])
        if data.get("obstacles") is not None:
            self._update_spheres(data["obstacles"])
        return self._frame(data, [(self.ax, self.artists)])

    _RING = np.linspace(0.0, 2.0 * np.pi, 33)

    def _update_spheres(self, obstacles: np.ndarray) -> None:
        """Reach: each sphere ``(X, Y, Z, radius)`` as its three great circles (grey)."""
        rows = np.asarray(obstacles, dtype=float).reshape(-1, 4)
        rings = getattr(self, "_rings", [])
        while len(rings) < 3 * rows.shape[0]:
            line, = self.ax.plot([], [], [], color="0.45", lw=0.9)
            line.set_animated(True)
            rings.append(line)
            self.artists.insert(0, line)
        self._rings = rings
        c, s = np.cos(self._RING), np.sin(self._RING)
        z = np.zeros_like(c)
        for i, (x, y, zc, r) in enumerate(rows):
            for line, (a, b, e) in zip(rings[3 * i:3 * i + 3], ((c, s, z), (c, z, s), (z, c, s)),
                                       strict=True):
                line.set_data_3d(x + r * a, y + r * b, zc + r * e)


def make_renderer(core: Any, human: bool) -> ArmRenderer:
    """The renderer of a task core (planar or spatial, with the master for teleoperation)."""
    if getattr(core, "render_3d", False):  # the spatial dynamic arm: one 3-D view
        p = core.nominal_params
        return Arm3DRenderer(p.n_sections, float(np.sum(p.s_max)), human)
    spatial = bool(getattr(core, "kinematic", False))
    if spatial:
        reach, n = float(core.q_max[0] + core.q_max[3]), 2
    else:
        p = core.nominal_params
        reach, n = float(np.sum(p.s_max)), p.n_sections
    return ArmRenderer(n, reach, spatial, human, with_master=core.task == "teleop")


__all__ = ["ArmRenderer", "Arm3DRenderer", "make_renderer", "SIZE_PX"]
