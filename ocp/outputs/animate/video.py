"""A video or GIF of a :class:`~ocp.outputs.animate.scene.Scene`, for papers: fixed camera, one frame per sample.

It draws what the HTML viewer draws (links with their joints, the node frames, the object's
equivalent ellipsoid, the connections, the contact-force arrows, the pedestals and the arms'
names, the time and the phase; arms always as sticks, never their meshes), with
matplotlib's 3-D axes and its animation writers: ``.gif`` through Pillow (always available with
matplotlib), ``.mp4`` through ffmpeg where it is installed.  matplotlib is imported lazily and
only a ``Figure`` is made (no pyplot state, rcParams untouched), as in :mod:`ocp.outputs.plots`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ocp.errors import OcpError
from ocp.results.nominal import atomic_path
from ocp.outputs.animate.scene import Scene

__all__ = ["write_video", "writer_for", "frame_rate"]

_COLORS = ("tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:cyan")
# Fixed cameras (elevation, azimuth in degrees): a motion in the x-z plane is faced from -y.
_CAMERA_SPACE, _CAMERA_FACE_ON = (25.0, -55.0), (8.0, -90.0)


def frame_rate(scene: Scene) -> float:
    """Frames per second (1/s) that play the scene's samples in task time."""
    span = float(scene.t[-1] - scene.t[0])
    return max(1.0, (len(scene.t) - 1) / span) if span > 0 else 1.0


def writer_for(path, fps: float = 1.0):
    """The matplotlib animation writer for ``path``'s suffix, at ``fps`` frames per second.

    Raises
    ------
    OcpError
        Another suffix than ``.gif``/``.mp4``, or ``.mp4`` without ffmpeg.
    """
    from matplotlib import animation

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise OcpError(f"--video {path}: writing MP4 needs ffmpeg, which is not installed; "
                           "install it or ask for a .gif")
        return animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    raise OcpError(f"--video {path}: expected a .gif or .mp4 file, got {suffix or 'no suffix'!r}")


def _ellipsoid(T: np.ndarray, axes: np.ndarray, n: int = 14):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n // 2 + 1))
    unit = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)])
    pts = np.einsum("ij,jkl->ikl", T[:3, :3] @ axes, unit) + T[:3, 3, None, None]
    return pts[0], pts[1], pts[2]


def _axes_limits(ax, scene: Scene) -> None:
    lo, hi = scene.extent()
    c, half = 0.5 * (lo + hi), 0.55 * scene.size()
    ax.set_xlim(c[0] - half, c[0] + half)
    ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_zlim(c[2] - half, c[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    if scene.face_on:  # the depth axis carries nothing
        ax.set_yticks([])
        ax.set_ylabel("")


def write_video(scene: Scene, path, dpi: int = 100) -> Path:
    """Write ``scene`` as a GIF or MP4 at ``path``: one frame per sample, played in task time.

    Raises
    ------
    OcpError
        Another suffix than ``.gif``/``.mp4``, or ``.mp4`` without ffmpeg.
    """
    from matplotlib.animation import FuncAnimation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = Path(path)
    writer = writer_for(path, frame_rate(scene))
    fig = Figure(figsize=(6.4, 5.4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    _axes_limits(ax, scene)
    size = scene.size()
    ax.view_init(*(_CAMERA_FACE_ON if scene.face_on else _CAMERA_SPACE))
    scale = scene.force_scale()
    ghost = len(scene.layers) > 1
    lines = []
    for layer in scene.layers:
        alpha = 0.3 if ghost and layer.name == "nominal" else 1.0
        arms = {a: ax.plot([], [], [], "-o", color=_COLORS[i % len(_COLORS)], lw=3, ms=4, alpha=alpha)[0]
                for i, a in enumerate(layer.links)}
        conns = {c: ax.plot([], [], [], "-", color="0.35", lw=1, alpha=alpha)[0] for c in scene.contacts}
        lines.append((layer, arms, conns, alpha))
    # the pedestals from each base down to the floor, and the arms' names, as in the HTML view
    lo, hi = scene.extent()
    for i, (a, T) in enumerate(scene.bases.items()):
        x, y, z = T[:3, 3]
        if z > scene.floor:
            ax.plot([x, x], [y, y], [scene.floor, z], color="0.55", lw=6, solid_capstyle="butt")
        out = np.array([x, y]) - 0.5 * (lo + hi)[:2]  # beside the base, away from the scene's centre
        out = out / np.linalg.norm(out) if np.linalg.norm(out) > 1e-9 else np.array([0.0, -1.0])
        ax.text(x + 0.12 * size * out[0], y + 0.12 * size * out[1], z + 0.04 * size, a,
                color=_COLORS[i % len(_COLORS)], fontsize=8, fontweight="bold", ha="center")
    title = fig.suptitle("", fontsize=10)
    fig.text(0.02, 0.02, f"arrows: contact forces on the object, {0.1 / scale:.3g} N per 0.1 m"
             if scale else "no contact forces", fontsize=8)
    transient = []

    def draw(k):
        for artist in transient:
            artist.remove()
        transient.clear()
        for layer, arms, conns, alpha in lines:
            for a, line in arms.items():
                p = layer.links[a][k]
                line.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
                T = layer.tool[a][k]
                for j, col in enumerate(("r", "g", "b")):
                    e = T[:3, 3] + 0.08 * size * T[:3, j]
                    transient.extend(ax.plot(*zip(T[:3, 3], e), color=col, lw=1, alpha=alpha))
            o = layer.nodes[scene.object_name][k]
            for c, line in conns.items():
                n = layer.nodes[c][k]
                line.set_data_3d(*zip(o[:3, 3], n[:3, 3]))
            transient.append(ax.plot_wireframe(*_ellipsoid(o, scene.object_axes), color="tab:orange",
                                               lw=0.5, alpha=0.5 * alpha))
        base = scene.layers[0]
        for c, f in scene.forces.items():
            if scale and np.linalg.norm(f[k]) > 0:
                n = base.nodes[c][k][:3, 3]
                transient.append(ax.quiver(*n, *(scale * f[k]), color="crimson", lw=1.5,
                                           arrow_length_ratio=0.25))
        title.set_text(f"{scene.name}: t = {scene.t[k]:.3f} s, phase {scene.phase[k]}"
                       + ("\nsimulation solid, nominal as ghost" if ghost else ""))
        return []

    anim = FuncAnimation(fig, draw, frames=len(scene.t), blit=False, repeat=False)
    with atomic_path(path) as tmp:
        # The writers pick the format from the suffix: keep it on the temporary name.
        tmp_named = tmp.with_suffix(path.suffix)
        try:
            anim.save(str(tmp_named), writer=writer, dpi=dpi)
            tmp_named.replace(tmp)
        finally:
            tmp_named.unlink(missing_ok=True)
    return path
