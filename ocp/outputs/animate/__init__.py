"""3-D animation of a result folder: the arms, the object, the connections and the contact forces.

:func:`animate` reads a nominal (and the ``simulation.csv`` of ``ocp simulate`` beside it, drawn
solid with the nominal as a ghost), builds one :class:`~ocp.outputs.animate.scene.Scene` and writes an
offline HTML viewer (:mod:`ocp.outputs.animate.html`) and, if asked, a video or GIF with a fixed camera
(:mod:`ocp.outputs.animate.video`).  Both show the same samples of the same scene.
"""
from __future__ import annotations

from pathlib import Path

from ocp.outputs.animate.scene import Scene, build_scene, pick_samples, read_simulation

__all__ = ["animate", "Scene", "build_scene", "pick_samples", "DEFAULT_FPS"]

DEFAULT_FPS = 30.0


def animate(system, out_dir, html=None, video=None, fps: float | None = None, samples: int | None = None,
            simulation: bool = True, nominal=None, checked=None) -> dict[str, Path]:
    """Write the animation of the result in ``out_dir``.

    Parameters
    ----------
    system : System
        The system the result was computed from (:func:`ocp.pipeline.system_of` of its spec:
        its arms, base placements and object).
    out_dir : path
        A result folder written by ``ocp solve`` with joints.
    html : path, optional
        The HTML file; ``out_dir/animation.html`` by default.  ``False``: no HTML.
    video : path, optional
        A ``.gif`` (Pillow) or ``.mp4`` (ffmpeg) file; none by default.
    fps : float, optional
        Drawn frames per second of task time (default 30); ignored when ``samples`` is given.
    samples : int, optional
        Number of grid rows drawn, evenly spread, first and last included.
    simulation : bool, optional
        Draw ``simulation.csv`` when the run's manifest lists it (the nominal becomes the ghost);
        a file the manifest does not list is never read.
    nominal : Nominal, optional
        The nominal of ``out_dir`` if already in memory (it is read otherwise).
    checked : ocp.results.folder_reader.Verified, optional
        The result folder already checked, where the nominal and simulation are read from
        (default: ``out_dir``, checked here when something is read from it).

    Returns
    -------
    dict of str to pathlib.Path
        ``{"html": ..., "video": ...}``, the files written.

    Raises
    ------
    SpecError, ModelError, OcpError
        Bad options, a result without joints or from another spec, a missing writer.
    """
    from ocp.results.folder_reader import read_verified
    from ocp.results.nominal import read

    if video:
        from ocp.outputs.animate.video import writer_for

        writer_for(video)  # a bad suffix or a missing ffmpeg is reported before any work
    out = Path(out_dir)
    if checked is None and (nominal is None or simulation):
        checked = read_verified(out, "summary.json", exact=False)
    nom = read(checked.folder, checked) if nominal is None else nominal
    rows = pick_samples(nom.t, fps=DEFAULT_FPS if fps is None and samples is None else fps,
                        samples=samples)
    sim = read_simulation(checked, nom) if simulation else None
    scene = build_scene(system, nom, rows, sim)
    written = {}
    if html is not False:
        from ocp.outputs.animate.html import write_html

        written["html"] = write_html(scene, out / "animation.html" if html is None else html)
    if video:
        from ocp.outputs.animate.video import write_video

        written["video"] = write_video(scene, video)
    return written
