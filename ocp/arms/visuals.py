"""An arm's visual geometry from its URDF, for drawing it (the 3-D view).

:func:`visuals` lists every ``<visual>`` of a URDF: the link it belongs to, its placement in
that link's frame, and its geometry (a mesh file, absolute, with its scale, or a box, cylinder
or sphere).  Mesh URIs ``package://<pkg>/<rest>`` resolve in the ``share/`` folder of the
``example-robot-data`` package (:mod:`ocp.arms.robots`), ``file://`` URIs and plain paths
relative to the URDF's folder.  Reading the meshes is the caller's.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlparse

from ocp.errors import SpecError

__all__ = ["Visual", "visuals", "arm_visuals", "resolve_uri"]


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of a URDF link.

    Attributes
    ----------
    link : str
        The link (a Pinocchio frame of the same name places it).
    geometry : str
        ``"mesh"``, ``"box"``, ``"cylinder"`` or ``"sphere"``.
    mesh : Path or None
        The mesh file, absolute (None for a primitive, or a URI that does not resolve).
    uri : str
        The mesh's ``filename`` as written in the URDF ("" for a primitive).
    scale : tuple of 3 float
        The mesh's scale per axis (1 for a primitive).
    size : tuple of float
        A primitive's dimensions, m: box (x, y, z), cylinder (radius, length), sphere (radius,).
    xyz, rpy : tuple of 3 float
        The visual's origin in the link frame: m, and URDF roll-pitch-yaw, rad.
    """

    link: str
    geometry: str
    mesh: Path | None
    uri: str
    scale: tuple[float, float, float]
    size: tuple[float, ...]
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]


def _floats(text: str | None, n: int, default: float) -> tuple[float, ...]:
    if not text:
        return (default,) * n
    vals = tuple(float(v) for v in text.split())
    return vals * n if len(vals) == 1 and n > 1 else vals


def resolve_uri(uri: str, urdf_path: str | Path) -> Path | None:
    """The absolute file a URDF mesh ``filename`` names, or None if it names no existing file.

    ``package://<pkg>/<rest>`` is ``<share>/<pkg>/<rest>`` in the example-robot-data package's
    ``share/`` folder (when installed); ``file://<path>`` is ``<path>``; anything else is a
    path relative to the URDF's folder.
    """
    if uri.startswith("package://"):
        from ocp.arms.robots import _distribution, _robots_folder

        dist = _distribution()
        folder = None if dist is None else _robots_folder(dist)
        if folder is None:
            return None
        path = folder.parents[1] / uri[len("package://"):]
    elif uri.startswith("file://"):
        path = Path(unquote(urlparse(uri).path))
    else:
        path = Path(urdf_path).parent / uri
    path = path.resolve()
    return path if path.is_file() else None


def visuals(urdf_path: str | Path, xml: str | None = None) -> list[Visual]:
    """Every visual of the URDF ``urdf_path`` (or of its text ``xml``), in file order.

    Parameters
    ----------
    urdf_path : str or Path
        The URDF file (its folder resolves relative mesh paths).
    xml : str, optional
        The URDF text, if already read.

    Raises
    ------
    SpecError
        The file cannot be read, or is not XML (named ``urdf``).
    """
    if xml is None:
        from ocp.core.input_files import read_text

        xml = read_text(urdf_path, "urdf", "URDF file")
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as err:
        raise SpecError("urdf", f"expected URDF (XML) in {str(urdf_path)!r}, got {err}") from None
    out = []
    for link in root.iter("link"):
        for vis in link.findall("visual"):
            origin = vis.find("origin")
            xyz = _floats(None if origin is None else origin.get("xyz"), 3, 0.0)
            rpy = _floats(None if origin is None else origin.get("rpy"), 3, 0.0)
            geom = vis.find("geometry")
            for shape in [] if geom is None else list(geom):
                kind, uri, mesh, scale, size = shape.tag, "", None, (1.0, 1.0, 1.0), ()
                if kind == "mesh":
                    uri = shape.get("filename", "")
                    mesh = resolve_uri(uri, urdf_path) if uri else None
                    scale = _floats(shape.get("scale"), 3, 1.0)
                elif kind == "box":
                    size = _floats(shape.get("size"), 3, 0.0)
                elif kind == "cylinder":
                    size = (float(shape.get("radius", 0)), float(shape.get("length", 0)))
                elif kind == "sphere":
                    size = (float(shape.get("radius", 0)),)
                else:
                    continue
                out.append(Visual(link.get("name", ""), kind, mesh, uri, scale, size, xyz, rpy))
    return out


def arm_visuals(arm_spec, base_dir, yaml_path: str = "arm") -> list[Visual]:
    """The visuals of an arm spec's URDF (``urdf:`` or ``robot:``, :func:`ocp.arms.robots.arm_urdf`)."""
    from ocp.arms.robots import arm_urdf

    src = arm_urdf(arm_spec, base_dir, yaml_path)
    return visuals(src.path)
