"""A self-contained, offline HTML animation of a :class:`~ocp.outputs.animate.scene.Scene`.

The page is one file: MeshCat's viewer bundle (three.js with orbit controls, vendored in
``ocp/outputs/animate/vendor/`` with its licences, MIT; see the README there), the scene as JSON and the
small script ``viewer.js`` that draws it, all inlined, so the file opens from disk with no
network.  Only MeshCat's JavaScript is used: the ``meshcat`` Python package (ZeroMQ, a web
server) is not a dependency.

Coordinates are embedded with Python's shortest round-trip float repr, so the numbers in the
file are exactly the computed ones.
"""
from __future__ import annotations

import base64
import html as _html
import json
from importlib import resources
from pathlib import Path

import numpy as np

from ocp.errors import OcpError
from ocp.results.nominal import atomic_path
from ocp.outputs.animate.scene import Scene

__all__ = ["scene_json", "script_json", "write_html", "viewer_bundle", "decode_array", "SIZE_BUDGET",
           "size_budget"]

#: The page's size limit (bytes) for a typical run: three arms of three models with meshes,
#: a simulation, 450 samples (15 s at the default 30 frames per second) fit in it
#: (:func:`size_budget`); a longer run takes ``--fps`` or ``--samples`` to stay within it.
SIZE_BUDGET = 8 * 1024 ** 2


def size_budget(models: int, arms: int, samples: int, layers: int) -> int:
    """The largest page (bytes) for ``models`` arm models with meshes and ``samples`` samples of
    ``arms`` arms in ``layers`` layers (1, or 2 with a simulation).

    The viewer bundle and page take 1 MB; an arm model's meshes, at most
    :data:`~ocp.outputs.animate.meshes.TRIANGLE_BUDGET` triangles, 26 bytes a triangle (base64 of
    float32 vertices and uint32 faces, about half a vertex a triangle); a sample of an arm in a
    layer 1.75 kB (its link points, node frame and mesh placements, its contact's frame and
    force, and its share of the object and the time).
    """
    from ocp.outputs.animate.meshes import TRIANGLE_BUDGET

    return 1024 ** 2 + 26 * TRIANGLE_BUDGET * models + 1792 * arms * samples * layers


# Direction (world, z up) from the scene's centre to the camera.
_VIEW_PLANE = (0.0, -1.0, 0.15)   # line / planar: the x-z plane, seen from -y
_VIEW_SPATIAL = (0.45, -0.8, 0.45)


def viewer_bundle() -> str:
    """The JavaScript of MeshCat's viewer (``vendor/main.min.js``, three.js 0.132 inside).

    Raises
    ------
    OcpError
        If the installation lacks the vendored bundle (a broken install).
    """
    path = resources.files(__package__).joinpath("vendor/main.min.js")
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise OcpError(f"animate: the viewer bundle {path} is missing from the installation ({exc}); "
                       "reinstall ocp-nominals") from None


def _rows(a: np.ndarray) -> list:
    """Per sample, a 4x4 frame as 16 row-major floats (three.js ``Matrix4.set`` order)."""
    return a.reshape(a.shape[0], 16).tolist()


def _b64(a: np.ndarray, dtype: str) -> str:
    """``a`` as base64 of its little-endian ``dtype`` bytes (a JavaScript typed array's)."""
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def decode_array(text: str, dtype: str, width: int) -> np.ndarray:
    """The inverse of the page's array encoding: base64 ``text`` as rows of ``width``."""
    return np.frombuffer(base64.b64decode(text), dtype=dtype).reshape(-1, width)


def _meshes(scene: Scene) -> tuple[list, dict]:
    """The meshes embedded once per arm model, and per arm its meshes' indices among them."""
    meshes, first, arm_meshes = [], {}, {}
    for arm, visual in scene.visuals.items():
        if visual is None:
            continue
        if id(visual) not in first:
            first[id(visual)] = len(meshes)
            names = [g.name for g in visual.geometry.geometryObjects]
            meshes += [{"name": name, "vertices": _b64(V, "<f4"), "faces": _b64(F, "<u4"),
                        "triangles": len(F), "source_triangles": n}
                       for name, V, F, n in zip(names, visual.vertices, visual.faces, visual.source_triangles)]
        arm_meshes[arm] = list(range(first[id(visual)], first[id(visual)] + len(visual.faces)))
    return meshes, arm_meshes


def scene_json(scene: Scene) -> dict:
    """The scene as the plain dict ``viewer.js`` reads (m, N, s; world frame, z up).

    Keys: ``name``, ``space``, ``t`` and ``phase`` (per sample), ``arms``, ``contacts``,
    ``nodes``, ``layers`` (each ``name``, ``ghost``, ``links[arm][sample][point] = [x, y, z]``,
    ``tool[arm][sample]`` and ``nodes[node][sample]`` as row-major 4x4), ``forces[contact]
    [sample] = [fx, fy, fz]``, ``force_scale`` (m of arrow per N), ``force_max`` (N),
    ``object`` (``name``, ``shape``: the ellipsoid's semi-axes as a row-major 4x4), ``center``
    and ``size`` (m), ``view`` (camera direction).

    The floor and the arms' bases: ``floor`` (z, m), ``bases[arm]`` (row-major 4x4).  Meshes:
    ``meshes[i]`` (``name``: the URDF link's, ``_`` and a number; ``vertices``: float32 x, y, z in the mesh's frame, m; ``faces``: uint32
    vertex indices, 3 a triangle; both base64, :func:`decode_array`), ``arm_meshes[arm]`` (the
    indices of an arm's meshes; an arm without is drawn as sticks) and per layer
    ``meshes[arm]``: float32 base64, per sample and mesh the top three rows of its world
    placement (12 floats, row-major).  ``ghost_gap`` (m, or null): the largest distance between
    the simulation and the nominal; ``notes``: lines the page shows.
    """
    lo, hi = scene.extent()
    meshes, arm_meshes = _meshes(scene)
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
                    "nodes": {n: _rows(T) for n, T in layer.nodes.items()},
                    "meshes": {a: _b64(M[:, :, :3, :], "<f4") for a, M in layer.meshes.items()}}
                   for layer in scene.layers],
        "forces": {c: f.tolist() for c, f in scene.forces.items()},
        "force_scale": scene.force_scale(), "force_max": scene.force_max(),
        "object": {"name": scene.object_name, "shape": shape.ravel().tolist()},
        "center": (0.5 * (lo + hi)).tolist(), "size": scene.size(),
        "view": list(_VIEW_PLANE if scene.face_on else _VIEW_SPATIAL),
        "floor": scene.floor, "bases": {a: T.ravel().tolist() for a, T in scene.bases.items()},
        "meshes": meshes, "arm_meshes": arm_meshes,
        "ghost_gap": scene.ghost_gap(), "notes": list(scene.notes),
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
  #ocp-notes {{ font-style: italic; }}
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
  <div id="ocp-notes"></div>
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
    here = resources.files(__package__)
    viewer = "\n".join(here.joinpath(f).read_text(encoding="utf-8") for f in ("viewer_parts.js", "viewer.js"))
    page = _PAGE.format(title=_html.escape(f"{scene.name}: animation"),
                        bundle=_script_text(viewer_bundle()),
                        data=script_json(scene_json(scene)), viewer=_script_text(viewer))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(page, encoding="utf-8")
    return path
