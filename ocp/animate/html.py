"""A self-contained, offline HTML animation of a :class:`~ocp.animate.scene.Scene`.

The page is one file: MeshCat's viewer bundle (three.js with orbit controls, from the
``meshcat`` wheel, MIT licence), the scene as JSON and the small script ``viewer.js`` that draws
it, all inlined, so the file opens from disk with no network.  MeshCat is used as a
library only: its bundle is read from the installed distribution without importing the Python
package (which would pull in ZeroMQ and a web server that an offline file does not need).

Coordinates are embedded with Python's shortest round-trip float repr, so the numbers in the
file are exactly the computed ones.
"""
from __future__ import annotations

import html as _html
import importlib.metadata
import json
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import OcpError
from ..nominal import atomic_path
from .scene import Scene

__all__ = ["scene_json", "script_json", "write_html", "viewer_bundle"]

# Direction (world, z up) from the scene's centre to the camera.
_VIEW_PLANE = (0.0, -1.0, 0.15)   # line / planar: the x-z plane, seen from -y
_VIEW_SPATIAL = (0.45, -0.8, 0.45)


def viewer_bundle() -> str:
    """The JavaScript of MeshCat's viewer (``meshcat/viewer/dist/main.min.js``).

    Raises
    ------
    OcpError
        If the ``meshcat`` distribution is not installed or lacks the bundle.
    """
    try:
        path = importlib.metadata.distribution("meshcat").locate_file("meshcat/viewer/dist/main.min.js")
    except importlib.metadata.PackageNotFoundError:
        raise OcpError("animate: the HTML viewer needs the `meshcat` package (pip install meshcat==0.3.2)") from None
    path = Path(str(path))
    if not path.is_file():
        raise OcpError(f"animate: the meshcat installation has no viewer bundle at {path}")
    return path.read_text(encoding="utf-8")


def _rows(a: np.ndarray) -> list:
    """Per sample, a 4x4 frame as 16 row-major floats (three.js ``Matrix4.set`` order)."""
    return a.reshape(a.shape[0], 16).tolist()


def scene_json(scene: Scene) -> dict:
    """The scene as the plain dict ``viewer.js`` reads (m, N, s; world frame, z up).

    Keys: ``name``, ``space``, ``t`` and ``phase`` (per sample), ``arms``, ``contacts``,
    ``nodes``, ``layers`` (each ``name``, ``ghost``, ``links[arm][sample][point] = [x, y, z]``,
    ``tool[arm][sample]`` and ``nodes[node][sample]`` as row-major 4x4), ``forces[contact]
    [sample] = [fx, fy, fz]``, ``force_scale`` (m of arrow per N), ``force_max`` (N),
    ``object`` (``name``, ``shape``: the ellipsoid's semi-axes as a row-major 4x4), ``center``
    and ``size`` (m), ``view`` (camera direction).
    """
    lo, hi = scene.extent()
    shape = np.eye(4)
    shape[:3, :3] = scene.object_axes
    ghost = len(scene.layers) > 1
    return {
        "name": scene.name, "space": scene.space,
        "t": scene.t.tolist(), "phase": list(scene.phase),
        "arms": list(scene.layers[0].links), "contacts": list(scene.contacts),
        "nodes": list(scene.layers[0].nodes),
        "layers": [{"name": layer.name, "ghost": ghost and layer.name == "nominal",
                    "links": {a: p.tolist() for a, p in layer.links.items()},
                    "tool": {a: _rows(T) for a, T in layer.tool.items()},
                    "nodes": {n: _rows(T) for n, T in layer.nodes.items()}}
                   for layer in scene.layers],
        "forces": {c: f.tolist() for c, f in scene.forces.items()},
        "force_scale": scene.force_scale(), "force_max": scene.force_max(),
        "object": {"name": scene.object_name, "shape": shape.ravel().tolist()},
        "center": (0.5 * (lo + hi)).tolist(), "size": scene.size(),
        "view": list(_VIEW_PLANE if scene.face_on else _VIEW_SPATIAL),
    }


def _script_text(text: str) -> str:
    # Inside <script>, only "</script" (any case) ends the element; "<\/" is the same string in JS.
    return text.replace("</", "<\\/")


#: What JSON embedded in a <script> must not hold as itself: "<" ("</script" ends the element,
#: "<!--" followed by "<script" makes the parser swallow the closing tags), ">" and "&" (for
#: parsers that read the block as HTML) and U+2028/U+2029 (line ends in older JavaScript).
_JSON_ESCAPES = {"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028", "\u2029": "\\u2029"}


def script_json(data) -> str:
    """``data`` as JSON that is safe inside a ``<script>`` element: the same value once parsed
    (``\\u003c`` is ``<`` in a JSON string), with no character that could end or change the
    element (strings from input, the spec's name first, are embedded as text, never as markup)."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    for char, escape in _JSON_ESCAPES.items():
        text = text.replace(char, escape)
    return text


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  body {{ margin: 0; font: 14px sans-serif; overflow: hidden; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
  #ocp-panel {{ position: absolute; left: 0; bottom: 0; padding: 8px 12px; background: rgba(255,255,255,0.85); }}
  #ocp-panel input[type=range] {{ width: 40vw; vertical-align: middle; }}
  #ocp-title {{ font-weight: bold; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="ocp-panel">
  <div id="ocp-title"></div>
  <button id="ocp-play" type="button">play</button>
  <input id="ocp-slider" type="range" min="0" max="0" step="1" value="0" aria-label="sample">
  speed <select id="ocp-speed" aria-label="speed">
    <option value="0.1">0.1x</option><option value="0.25">0.25x</option><option value="0.5">0.5x</option>
    <option value="1" selected>1x</option><option value="2">2x</option>
  </select>
  <span id="ocp-time"></span>
  <div id="ocp-legend"></div>
  <div>drag: orbit, right-drag: pan, wheel: zoom; the panel at the top right toggles parts</div>
</div>
<script>
{bundle}
</script>
<script id="ocp-scene" type="application/json">
{data}
</script>
<script>
{viewer}
</script>
</body>
</html>
"""


def write_html(scene: Scene, path) -> Path:
    """Write the animation of ``scene`` to ``path`` (an ``.html`` file), atomically.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    viewer = resources.files(__package__).joinpath("viewer.js").read_text(encoding="utf-8")
    page = _PAGE.format(title=_html.escape(f"{scene.name}: animation"),
                        bundle=_script_text(viewer_bundle()),
                        data=script_json(scene_json(scene)), viewer=_script_text(viewer))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(page, encoding="utf-8")
    return path
