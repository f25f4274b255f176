"""3-D animation: offline HTML (no URL fetched), drawn links = URDF forward kinematics, headless
Chromium renders it without console messages, and the GIF has one frame per requested sample."""
import html.parser
import json
import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from closed_forms import MODELS
from conftest import spec_data
from ocp.outputs.animate import animate
from ocp.outputs.animate.scene import object_shape, pick_samples
from ocp.arms import load_arm
from ocp.cli import main
from ocp.errors import ModelError, OcpError, SpecError
from ocp.results.nominal import read, write
from ocp.results.runfolder import Run, seal
from ocp.pipeline import solve, system_of
from ocp.spec import load

# several seconds a test (or a module fixture that is): `make test-fast` leaves them out
pytestmark = pytest.mark.heavy


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Book-method results of the planar and spatial examples, each with its animation.html.

    On a coarser output grid than shipped (the drawing is checked per sample, and the default
    animation draws at most a few hundred samples anyway): the three-UR5 joints at 0.002 s cost
    most of this module's time otherwise."""
    out = {}
    for name, dt in (("planar_two_arm", 0.005), ("spatial_three_arm", 0.01)):
        models = tmp_path_factory.mktemp(f"{name}_spec")
        shutil.copytree(MODELS / "urdf", models / "urdf")
        data = spec_data(name)
        data["dt"] = dt
        (models / f"{name}.yaml").write_text(yaml.safe_dump(data))
        spec = load(models / f"{name}.yaml")
        folder = tmp_path_factory.mktemp(name)
        write(solve(spec, method="book"), folder)
        animate(system_of(spec), folder)
        seal(folder, "summary.json")  # animation.html is one of the run's files
        out[name] = (spec, folder)
    return out


def embedded_scene(path):
    text = path.read_text(encoding="utf-8")
    m = re.search(r'<script id="ocp-scene" type="application/json">\n(.*?)\n</script>', text, re.S)
    return json.loads(m.group(1).replace("<\\/", "</"))


# ------------------------------------------------------------------ no URL fetched at load

_REMOTE = r"""(?:https?:)?//[^\s"'`)]"""
_FETCHING_CODE = [
    rf"""\bfetch\(\s*["'`]{_REMOTE}""",
    rf"""\.open\(\s*["'][A-Za-z]+["']\s*,\s*["'`]{_REMOTE}""",       # XMLHttpRequest
    rf"""\bimport\s*\(\s*["'`]{_REMOTE}""",
    rf"""\bimport\b[^;"'`]*\bfrom\s*["'`]{_REMOTE}""",
    rf"""@import\s+(?:url\()?\s*["']?{_REMOTE}""",
    rf"""\burl\(\s*["']?{_REMOTE}""",
    rf"""new\s+(?:WebSocket|EventSource|Worker)\(\s*["'`]{_REMOTE}""",
    rf"""\.src\s*=\s*["'`]{_REMOTE}""",
]


class _Refs(html.parser.HTMLParser):
    """Every attribute that makes a browser load something, and every script's text."""

    def __init__(self):
        super().__init__()
        self.loads, self.scripts, self._in_script = [], [], False

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k in ("src", "href", "srcset", "data", "poster", "action", "manifest", "background"):
                self.loads.append((tag, k, v or ""))
        self._in_script = tag in ("script", "style")

    def handle_endtag(self, tag):
        self._in_script = False

    def handle_data(self, data):
        if self._in_script:
            self.scripts.append(data)


def _loads_elsewhere(value: str) -> bool:
    """A network-relative "//host" reference, or a URL with a scheme other than the in-page ones."""
    scheme = re.match(r"\s*([A-Za-z][\w+.-]*):", value)
    return bool(re.match(_REMOTE, value.strip())) or (
        scheme is not None and scheme.group(1).lower() not in ("data", "blob", "javascript", "about"))


def remote_references(text: str) -> list:
    refs = _Refs()
    refs.feed(text)
    found = [f"<{t} {k}={v!r}>" for t, k, v in refs.loads if _loads_elsewhere(v)]
    for code in refs.scripts:
        for pat in _FETCHING_CODE:
            found += [m.group(0) for m in re.finditer(pat, code)]
    return found


def test_remote_reference_check_catches_remote_loads():
    """The check used below can fail: each way a page fetches a URL is found."""
    pages = ['<link rel="stylesheet" href="https://cdn.example.org/a.css">',
             '<script src="//cdn.example.org/three.js"></script>',
             '<img src="http://example.com/x.png">',
             '<style>@import "https://f.example/x.css";</style>',
             '<style>body { background: url(https://f.example/b.png) }</style>',
             '<script>fetch("https://example.com/d.json");</script>',
             '<script>var x = new XMLHttpRequest(); x.open("GET", "https://example.com/y");</script>',
             '<script>import("https://esm.sh/three");</script>',
             '<script type="module">import * as THREE from "https://esm.sh/three";</script>',
             '<script>new WebSocket("ws://x"); new WebSocket("//example.com/s");</script>']
    for page in pages:
        assert remote_references(f"<html><body>{page}</body></html>"), page
    assert remote_references('<a href="#top">x</a><img src="data:image/png;base64,AAAA">'
                             '<script>var ns = "http://www.w3.org/1999/xhtml";</script>') == []
    assert remote_references('<img src="file:///etc/x.png">')  # another file is not self-contained


@pytest.mark.parametrize("name", ["planar_two_arm", "spatial_three_arm"])
def test_html_fetches_no_url(results, name):
    spec, folder = results[name]
    text = (folder / "animation.html").read_text(encoding="utf-8")
    assert remote_references(text) == []
    # everything is inline: no script or stylesheet loaded from anywhere, not even a local file
    assert not re.search(r"<script[^>]*\ssrc=", text) and "<link" not in text


# ------------------------------------------------- drawn link end points = forward kinematics

def _origin(el):
    """Homogeneous transform of a URDF <origin> (xyz m, rpy rad = Rz(yaw) Ry(pitch) Rx(roll))."""
    T = np.eye(4)
    if el is not None:
        T[:3, :3] = Rotation.from_euler("xyz", [float(v) for v in el.get("rpy", "0 0 0").split()]).as_matrix()
        T[:3, 3] = [float(v) for v in el.get("xyz", "0 0 0").split()]
    return T


def urdf_points(urdf_path, frame, q_by_joint, base, tool_offset):
    """Joint origins, tool frame and node of a serial URDF chain, by composing <joint> origins."""
    joints = {j.find("child").get("link"): j for j in ET.parse(urdf_path).getroot().iter("joint")}
    chain, link = [], frame
    while link in joints:
        chain.insert(0, joints[link])
        link = joints[link].find("parent").get("link")
    T, points = base.copy(), [base[:3, 3].copy()]
    for j in chain:
        T = T @ _origin(j.find("origin"))
        kind = j.get("type")
        if kind == "fixed":
            continue
        axis = np.array([float(v) for v in j.find("axis").get("xyz").split()])
        M = np.eye(4)
        if kind == "prismatic":
            M[:3, 3] = axis * q_by_joint[j.get("name")]
        else:
            M[:3, :3] = Rotation.from_rotvec(axis * q_by_joint[j.get("name")]).as_matrix()
        T = T @ M
        points.append(T[:3, 3].copy())
    node = T @ tool_offset
    return np.array(points + [T[:3, 3], node[:3, 3]]), node


def _placement(p):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", p.rpy).as_matrix()
    T[:3, 3] = p.xyz
    return T


@pytest.mark.parametrize("name", ["planar_two_arm", "spatial_three_arm"])
def test_drawn_links_are_the_forward_kinematics_of_q(results, name):
    spec, folder = results[name]
    nom = read(folder)
    data = embedded_scene(folder / "animation.html")
    layer = data["layers"][0]
    assert layer["name"] == "nominal" and len(data["t"]) == len(pick_samples(nom.t, fps=30))
    S = len(data["t"])
    for k in (0, S // 2, S - 1):
        row = int(np.flatnonzero(nom.t == data["t"][k])[0])  # the drawn sample is a grid row
        for c in spec.contacts:
            arm = load_arm(c.name, c.arm, spec.base_dir, spec.gravity)
            q = {j: nom[f"q.{c.name}.{j}"][row] for j in arm.joint_names}
            ref, node = urdf_points(spec.base_dir / c.arm.urdf, c.arm.frame, q,
                                    _placement(c.arm.base), _placement(c.arm.tool_offset))
            drawn = np.array(layer["links"][c.name][k])
            assert drawn.shape == ref.shape
            np.testing.assert_allclose(drawn, ref, rtol=0, atol=1e-9)
            # the marked node frame is the bridge's forward kinematics (compiled Pinocchio on SX)
            p, R = arm.pose([q[j] for j in arm.joint_names])
            tool = np.array(layer["tool"][c.name][k]).reshape(4, 4)
            np.testing.assert_allclose(tool[:3, 3], p, rtol=0, atol=1e-9)
            np.testing.assert_allclose(tool[:3, :3], R, rtol=0, atol=1e-9)
            np.testing.assert_allclose(node[:3, :3], R, rtol=0, atol=1e-9)
            # the contact node drawn from the Y columns sits at the arm's tool (IK residual ~1e-13)
            contact = np.array(layer["nodes"][c.name][k]).reshape(4, 4)
            np.testing.assert_allclose(contact[:3, 3], p, rtol=0, atol=1e-9)
        force = np.array(data["forces"][spec.contacts[-1].name][k])
        coords = ("x", "z") if spec.space == "planar" else ("x", "y", "z")
        np.testing.assert_array_equal(force[[0, 2] if spec.space == "planar" else [0, 1, 2]],
                                      [nom[f"F.{spec.contacts[-1].name}.{x}"][row] for x in coords])


def test_object_is_the_ellipsoid_of_its_inertia():
    """A uniform solid ellipsoid of semi-axes a, b, c has I_x = m (b^2 + c^2) / 5, ..."""
    spec = load(MODELS / "spatial_three_arm.yaml")
    axes = object_shape(system_of(spec))
    a = np.linalg.norm(axes, axis=0)
    m = spec.object.mass
    inertia = m / 5 * np.array([a[1] ** 2 + a[2] ** 2, a[0] ** 2 + a[2] ** 2, a[0] ** 2 + a[1] ** 2])
    np.testing.assert_allclose(inertia, spec.object.inertia, rtol=1e-12)


def test_pick_samples():
    t = np.linspace(0.0, 3.0, 3001)
    rows = pick_samples(t, fps=30)
    assert rows[0] == 0 and rows[-1] == 3000 and len(rows) == 91
    # grid rows nearest to a 1/30 s spacing: within half a grid step (0.5 ms)
    np.testing.assert_allclose(t[rows], np.linspace(0, 3, 91), rtol=0, atol=0.0005 + 1e-12)
    assert len(pick_samples(t, samples=7)) == 7
    with pytest.raises(OcpError, match="--samples: expected between 2 and 3001"):
        pick_samples(t, samples=1)
    with pytest.raises(OcpError, match="--fps: expected a positive"):
        pick_samples(t, fps=0)


# ------------------------------------------------------------------------ headless Chromium

def _chromium():
    exe = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
    if exe is None:
        if os.environ.get("CI") == "true":
            pytest.fail("CI: chromium is not installed (.ci/run installs the Debian package)")
        pytest.skip("chromium is not installed (apt-get install chromium); CI runs this test")
    return exe


def _chromium_cmd(exe, url, png, netlog):
    return [exe, "--headless", "--no-sandbox", "--disable-gpu-sandbox", "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader", "--disable-background-networking", "--no-first-run",
            "--host-resolver-rules=MAP * ~NOTFOUND", f"--log-net-log={netlog}",
            "--enable-logging=stderr", "--v=0", "--window-size=1200,800",
            "--virtual-time-budget=4000", f"--screenshot={png}", url]


def _render(exe, url, png, netlog):
    """Screenshot ``url`` (1200x800) with every host name unresolvable; return the console lines."""
    run = subprocess.run(_chromium_cmd(exe, url, png, netlog), capture_output=True, text=True, timeout=120)
    assert png.is_file(), f"no screenshot: {run.stderr[-2000:]}"
    return [line for line in run.stderr.splitlines() if ":CONSOLE" in line]


def _render_dom(exe, url, png, netlog):
    """As :func:`_render`, and the page's DOM after its scripts ran: (console lines, DOM text)."""
    cmd = _chromium_cmd(exe, url, png, netlog)
    run = subprocess.run(cmd[:-1] + ["--dump-dom", url], capture_output=True, text=True, timeout=120)
    assert png.is_file(), f"no screenshot: {run.stderr[-2000:]}"
    return [line for line in run.stderr.splitlines() if ":CONSOLE" in line], run.stdout


def _drawn(dom):
    """What the viewer reports it drew (``data-drawn`` of the 3-D pane, read from its objects)."""
    m = re.search(r'<div id="meshcat-pane"[^>]*\sdata-drawn="([^"]*)"', dom)
    assert m, "the viewer did not finish (no data-drawn)"
    return json.loads(html.unescape(m.group(1)))


def _page_requests(netlog):
    """Non-file URLs the page (not the browser's own services) asked for."""
    events = json.loads(netlog.read_text())["events"]
    return sorted({e["params"]["url"] for e in events
                   if "file://" in str(e.get("params", {}).get("network_isolation_key", ""))
                   and not e["params"].get("url", "file:").startswith(("file:", "data:", "blob:"))})


def test_chromium_renders_the_animation(results, tmp_path):
    from PIL import Image

    exe = _chromium()
    _, folder = results["spatial_three_arm"]
    html_file = folder / "animation.html"
    S = len(embedded_scene(html_file)["t"])
    shots = []
    for k in (0, S - 1):
        png, netlog = tmp_path / f"shot{k}.png", tmp_path / f"net{k}.json"
        console = _render(exe, f"{html_file.as_uri()}#sample={k}", png, netlog)
        # SwiftShader's WebGL reports its read-back stalls as "GL Driver Message (..., Performance,
        # ...)": an implementation notice, not the page's.  Anything else on the console fails.
        assert [c for c in console if "GL Driver Message (OpenGL, Performance" not in c] == []
        assert _page_requests(netlog) == []
        # the 3-D canvas: the window above the control panel
        shots.append(np.asarray(Image.open(png).convert("L"), dtype=float)[:700])
    first, last = shots
    assert first.std() > 10, "the canvas is blank"
    # the arms and the object move between the first and the last sample: the scene is drawn
    assert np.count_nonzero(np.abs(first - last) > 30) > 2000


def test_page_request_check_catches_remote_loads(tmp_path):
    """The network check above can fail: a page loading an image from a host is caught."""
    exe = _chromium()
    page = tmp_path / "remote.html"
    page.write_text('<html><body><img src="https://example.com/x.png"></body></html>')
    netlog = tmp_path / "net.json"
    _render(exe, page.as_uri(), tmp_path / "remote.png", netlog)
    assert _page_requests(netlog) == ["https://example.com/x.png"]


# ------------------------------------------------------------------------------- GIF and CLI

def test_gif_has_one_frame_per_sample(results, tmp_path):
    from PIL import Image

    spec, folder = results["planar_two_arm"]
    gif = tmp_path / "planar.gif"
    written = animate(system_of(spec), folder, html=False, video=gif, samples=7)
    assert written == {"video": gif}
    with Image.open(gif) as im:
        assert im.n_frames == 7
        durations = []
        for i in range(im.n_frames):
            im.seek(i)
            durations.append(im.info["duration"])
    # played in task time: 6 intervals over the 3 s of the task
    assert durations[1] == pytest.approx(500, abs=10)


def test_video_suffix_and_missing_ffmpeg_are_reported(results, tmp_path, monkeypatch):
    from matplotlib import animation

    spec, folder = results["planar_two_arm"]
    with pytest.raises(OcpError, match=r"expected a \.gif or \.mp4 file, got '\.avi'"):
        animate(system_of(spec), folder, html=False, video=tmp_path / "x.avi", samples=3)
    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    with pytest.raises(OcpError, match="writing MP4 needs ffmpeg"):
        animate(system_of(spec), folder, html=False, video=tmp_path / "x.mp4", samples=3)
    assert not (tmp_path / "x.mp4").exists()
    # reported before any file is written
    with pytest.raises(OcpError, match="writing MP4 needs ffmpeg"):
        animate(system_of(spec), folder, html=tmp_path / "never.html", video=tmp_path / "x.mp4")
    assert not (tmp_path / "never.html").exists()


def test_mp4_where_ffmpeg_is_installed(results, tmp_path):
    from matplotlib import animation

    if not animation.writers.is_available("ffmpeg"):
        pytest.skip("ffmpeg is not installed: MP4 output is unavailable here (GIF is tested above)")
    spec, folder = results["planar_two_arm"]
    mp4 = animate(system_of(spec), folder, html=False, video=tmp_path / "x.mp4", samples=4)["video"]
    assert mp4.stat().st_size > 1000 and mp4.read_bytes()[4:8] == b"ftyp"


def test_cli_animate_and_solve_animate(results, tmp_path, capsys):
    spec, folder = results["planar_two_arm"]
    out = tmp_path / "a.html"
    assert main(["animate", read(folder).meta.spec_file, str(folder), "--out", str(out),
                 "--samples", "5"]) == 0
    assert len(embedded_scene(out)["t"]) == 5
    # a result of another spec is refused, naming both hashes
    assert main(["animate", str(MODELS / "spatial_three_arm.yaml"), str(folder)]) == 2
    assert "computed from another spec" in capsys.readouterr().err
    run = tmp_path / "run"
    assert main(["solve", str(MODELS / "book_linear.yaml"), "--out", str(run), "--no-plots", "--animate"]) == 0
    data = embedded_scene(run / "animation.html")
    assert data["space"] == "line" and data["arms"] == ["arm1", "arm2"]
    # `ocp animate DIR`: the spec is the file the result's summary names (its hash is checked)
    (run / "animation.html").unlink()
    assert main(["solve", str(MODELS / "book_linear.yaml"), "--out", str(run), "--no-plots"]) == 0
    assert read(run).meta.spec_file == str((MODELS / "book_linear.yaml").resolve())
    assert main(["animate", str(run), "--samples", "3"]) == 0
    assert len(embedded_scene(run / "animation.html")["t"]) == 3
    # a nominal that names no spec file needs the spec on the command line
    bare = tmp_path / "bare"
    write(read(run).with_meta(spec_file=""), bare)
    assert main(["animate", str(bare)]) == 2
    assert "names no spec file" in capsys.readouterr().err


def test_contact_without_arm_is_a_spec_error(results):
    spec, folder = results["planar_two_arm"]
    bare = spec.model_copy(update={"contacts": [c.model_copy(update={"arm": None}) for c in spec.contacts]})
    with pytest.raises(SpecError, match=r"contacts\[0\]\.arm: expected an arm to animate"):
        animate(system_of(bare), folder, nominal=read(folder).with_meta(spec_hash=""))


@pytest.fixture(scope="module")
def simulated(results):
    """The planar result, its nominal and its joint-PD simulation (kp 2000, kd 100), simulated once."""
    from ocp.outputs import simulate as sim_mod

    spec, folder = results["planar_two_arm"]
    nom = read(folder)
    return spec, nom, sim_mod.simulate(system_of(spec), nom, kp=2000.0, kd=100.0)


def test_simulation_is_drawn_with_the_nominal_as_ghost(simulated, tmp_path):
    """simulation.csv beside the nominal: a second layer from the simulated q, the nominal a ghost."""
    from ocp.outputs import simulate as sim_mod

    spec, nom, sim = simulated
    run = tmp_path / "sim"
    write(nom, run)
    with Run(run, update=True) as added:  # as `ocp simulate` adds it: listed in the manifest
        sim_mod.write(sim, nom, added.dir, 2000.0, 100.0)
        added.commit("summary.json")
    data = embedded_scene(animate(system_of(spec), run, samples=4)["html"])
    ghost, solid = data["layers"]
    assert (ghost["name"], ghost["ghost"], solid["name"], solid["ghost"]) == ("nominal", True, "simulation", False)
    k, row = 2, int(np.flatnonzero(nom.t == data["t"][2])[0])
    assert not np.array_equal(solid["links"]["arm1"], ghost["links"]["arm1"])
    for c in spec.contacts:
        arm = load_arm(c.name, c.arm, spec.base_dir, spec.gravity)
        p, _ = arm.pose(sim.q[c.name][row])
        np.testing.assert_allclose(solid["links"][c.name][k][-1], p, rtol=0, atol=1e-9)
    # a simulation file without the columns it needs is reported, not a KeyError
    header, rest = (run / "simulation.csv").read_text().split("\n", 1)
    (run / "simulation.csv").write_text(header.replace(",q.arm2.joint1,", ",q.arm2.zero,") + "\n" + rest)
    seal(run, "summary.json")
    with pytest.raises(ModelError, match="simulation.csv lacks the column 'q.arm2.joint1'"):
        animate(system_of(spec), run, samples=4)
    # `ocp solve --animate` draws the fresh nominal, never a simulation.csv left from an earlier run
    assert main(["solve", str(MODELS / "planar_two_arm.yaml"), "--out", str(run), "--no-plots", "--animate"]) == 0
    assert [layer["name"] for layer in embedded_scene(run / "animation.html")["layers"]] == ["nominal"]


class _Scripts(html.parser.HTMLParser):
    """The page's <script> elements (attributes, text) and its <title>, as a browser splits them."""

    def __init__(self):
        super().__init__()
        self.scripts, self.title, self._in = [], "", None

    def handle_starttag(self, tag, attrs):
        if tag == "script":
            self.scripts.append([dict(attrs), ""])
        self._in = tag

    def handle_endtag(self, tag):
        self._in = None

    def handle_data(self, data):
        if self._in == "script":
            self.scripts[-1][1] += data
        elif self._in == "title":
            self.title += data


def test_a_spec_name_with_markup_keeps_the_page_whole(tmp_path):
    """``x<!--<script>`` once swallowed the closing tags (the viewer never started): every string
    in the embedded JSON is escaped, the title too."""
    import yaml

    from ocp.spec import parse

    data = yaml.safe_load((MODELS / "planar_two_arm.yaml").read_text())
    data["name"] = "x<!--<script></script>&"
    data["dt"] = 0.05
    named = parse(data, MODELS)
    write(solve(named, method="book"), tmp_path / "res")
    page = animate(system_of(named), tmp_path / "res", html=tmp_path / "a.html", samples=3)["html"]
    text = page.read_text(encoding="utf-8")
    parser = _Scripts()
    parser.feed(text)
    assert [a.get("id") for a, _ in parser.scripts] == [None, "ocp-scene", None]  # bundle, scene, viewer
    scene_text = parser.scripts[1][1]
    assert "</script" not in scene_text.lower() and "<!--" not in scene_text and "<" not in scene_text
    assert json.loads(scene_text)["name"] == data["name"]
    assert 'document.getElementById("ocp-scene")' in parser.scripts[2][1]  # the viewer is its own element
    assert parser.title == data["name"] + ": animation"
    assert embedded_scene(page)["name"] == data["name"]


# ------------------------------------------- the vendored viewer bundle (no meshcat package)

VENDOR = Path(__file__).resolve().parents[2] / "ocp" / "outputs" / "animate" / "vendor"


def test_viewer_bundle_is_vendored_and_meshcat_is_not_a_dependency(results):
    import ast
    import hashlib
    import tomllib

    root = Path(__file__).resolve().parents[2]
    deps = tomllib.loads((root / "pyproject.toml").read_text())["project"]["dependencies"]
    assert not [d for d in deps if d.lower().startswith("meshcat")]
    for f in (root / "ocp").rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not [n for n in names if n.split(".")[0] == "meshcat"], f
    bundle = (VENDOR / "main.min.js").read_bytes()
    readme = (VENDOR / "README.md").read_text()
    assert hashlib.sha256(bundle).hexdigest() in readme and "0.3.2" in readme and "0.132.2" in readme
    assert "Robin Deits" in (VENDOR / "LICENSE-meshcat.txt").read_text()
    assert "three.js authors" in (VENDOR / "LICENSE-three.txt").read_text()
    assert bundle.startswith(b"/*! For license information please see main.min.js.LICENSE.txt */")
    assert (VENDOR / "main.min.js.LICENSE.txt").is_file()
    licences = {e["name"]: e["license"] for e in json.loads((VENDOR / "THIRD_PARTY_LICENSES.json").read_text())}
    assert licences["three"] == "MIT" and licences["dat.gui"] == "Apache-2.0"
    # the page inlines this very file (its only "</" escaped)
    parser = _Scripts()
    parser.feed((results["planar_two_arm"][1] / "animation.html").read_text(encoding="utf-8"))
    assert parser.scripts[0][1].strip() == bundle.decode("utf-8").replace("</", "<\\/").strip()


def test_vendored_files_go_into_the_wheel():
    """scikit-build-core's own file selection for `wheel.packages = ["ocp"]` takes every file of
    the package (not only .py): viewer.js and the vendor folder reach the installed package."""
    pathutil = pytest.importorskip("scikit_build_core.build._pathutil")
    root = Path(__file__).resolve().parents[2]
    cwd = os.getcwd()
    try:
        os.chdir(root)
        mapping = pathutil.packages_to_file_mapping(
            packages={"ocp": "ocp"}, platlib_dir=Path("/nonexistent"), include=[], src_exclude=[],
            target_exclude=[], build_dir="", mode="default")
    except TypeError as exc:  # another scikit-build-core version: its private API changed
        pytest.skip(f"scikit-build-core's file mapping changed: {exc}")
    finally:
        os.chdir(cwd)
    shipped = {Path(k).as_posix() for k in mapping}
    for f in ("viewer.js", "viewer_parts.js", *(p.name for p in VENDOR.iterdir())):
        where = f"ocp/outputs/animate/{f}" if (root / "ocp/outputs/animate" / f).is_file() else f"ocp/outputs/animate/vendor/{f}"
        assert where in shipped, where


# ------------------------------------------------- floor, pedestals, labels; sticks fallback

@pytest.mark.parametrize("name", ["planar_two_arm", "spatial_three_arm"])
def test_floor_is_under_the_bases_and_arms_without_meshes_are_sticks(results, name):
    spec, folder = results[name]
    data = embedded_scene(folder / "animation.html")
    bases = {c.name: _placement(c.arm.base) for c in spec.contacts}
    assert data["floor"] == min(0.0, *(T[2, 3] for T in bases.values()))
    for arm, T in bases.items():
        np.testing.assert_allclose(np.array(data["bases"][arm]).reshape(4, 4), T, rtol=0, atol=1e-12)
        assert data["floor"] <= T[2, 3]
    # the camera frames the pedestals' feet too
    lo = np.array(data["center"]) - 0.5 * data["size"]
    assert lo[2] <= data["floor"] + 1e-12
    # the project's URDFs have no <visual>: every arm is drawn as sticks, nothing else embedded
    assert data["arm_meshes"] == {} and data["meshes"] == []
    assert all(layer["meshes"] == {} for layer in data["layers"])
    assert data["ghost_gap"] is None and data["notes"] == []


# --------------------------------------------------------------------------- arms with meshes

def _erd_urdf(name="ur_description/urdf/ur5_joint_limited_robot.urdf"):
    """A URDF of the example-robot-data package (meshes under its package tree), or a skip."""
    import importlib.metadata

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        if os.environ.get("CI") == "true":
            pytest.fail("CI: example-robot-data is not installed (a build requirement of pin)")
        pytest.skip("example-robot-data is not installed")
    return next(Path(dist.locate_file(f)).resolve() for f in dist.files or () if f.as_posix().endswith(name))


def _with_urdf(spec, urdf, frame):
    """The spec with every arm's URDF replaced (kinematics, joint names and frames kept)."""
    return spec.model_copy(update={"contacts": [
        c.model_copy(update={"arm": c.arm.model_copy(update={"urdf": str(urdf), "frame": frame})})
        for c in spec.contacts]})


@pytest.fixture(scope="module")
def meshed(results, tmp_path_factory):
    """The spatial result drawn with `robot: ur5`, example-robot-data's UR5 and its meshes (the
    same kinematics and joint names as models/urdf/ur5.urdf, whose "contact" frame is tool0)."""
    spec, folder = results["spatial_three_arm"]
    urdf = _erd_urdf()
    mspec = spec.model_copy(update={"contacts": [
        c.model_copy(update={"arm": c.arm.model_copy(update={"urdf": None, "robot": "ur5", "frame": "tool0"})})
        for c in spec.contacts]})
    page = tmp_path_factory.mktemp("meshed") / "animation.html"
    animate(system_of(mspec), folder, html=page, nominal=read(folder).with_meta(spec_hash=""))
    return mspec, folder, page, urdf


def _link_frame(urdf, link, q_by_joint, base):
    """World frame of a URDF link: the base times each <joint>'s origin and motion from the root
    (the robot's own <joint> elements; a <transmission>'s are names only)."""
    joints = {j.find("child").get("link"): j for j in ET.parse(urdf).getroot().findall("joint")}
    chain = []
    while link in joints:
        chain.insert(0, joints[link])
        link = joints[link].find("parent").get("link")
    T = base.copy()
    for j in chain:
        T = T @ _origin(j.find("origin"))
        if j.get("type") in ("revolute", "continuous"):
            axis = np.array([float(v) for v in j.find("axis").get("xyz").split()])
            M = np.eye(4)
            M[:3, :3] = Rotation.from_rotvec(axis * q_by_joint[j.get("name")]).as_matrix()
            T = T @ M
    return T


def _visual_origins(urdf):
    """Per link, the <origin> transforms of its <visual> elements, in order."""
    return {link.get("name"): [_origin(v.find("origin")) for v in link.findall("visual")]
            for link in ET.parse(urdf).getroot().iter("link")}


def test_meshes_are_placed_by_forward_kinematics(meshed):
    import pinocchio as pin

    from ocp.outputs.animate.html import decode_array
    from ocp.outputs.animate.meshes import TRIANGLE_BUDGET, package_dirs

    spec, folder, page, urdf = meshed
    nom = read(folder)
    data = embedded_scene(page)
    names = [m["name"] for m in data["meshes"]]
    assert len(names) == 7  # one model's meshes, embedded once for the three arms
    assert all(data["arm_meshes"][c.name] == list(range(7)) for c in spec.contacts)
    # decimated to the budget (the UR5's visual meshes have 95 672 triangles)
    assert sum(m["triangles"] for m in data["meshes"]) <= TRIANGLE_BUDGET
    assert sum(m["source_triangles"] for m in data["meshes"]) > 4 * TRIANGLE_BUDGET
    origins = _visual_origins(urdf)
    model = pin.buildModelFromUrdf(str(urdf))
    geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL, package_dirs=package_dirs(urdf))
    gdata, mdata = geom.createData(), model.createData()
    S = len(data["t"])
    for k in (0, S - 1):
        row = int(np.flatnonzero(nom.t == data["t"][k])[0])
        for c in spec.contacts:
            arm = load_arm(c.name, c.arm, spec.base_dir, spec.gravity)
            q = {j: nom[f"q.{c.name}.{j}"][row] for j in arm.joint_names}
            base = _placement(c.arm.base)
            poses = decode_array(data["layers"][0]["meshes"][c.name], "<f4", 12).reshape(S, len(names), 3, 4)
            # numeric Pinocchio: forward kinematics, then the geometry placements
            qp = np.zeros(model.nq)
            for j, v in q.items():
                qp[model.joints[model.getJointId(j)].idx_q] = v
            pin.forwardKinematics(model, mdata, qp)
            pin.updateGeometryPlacements(model, mdata, geom, gdata)
            for g, name in enumerate(names):
                M = poses[k, g]
                ref = base @ gdata.oMg[geom.getGeometryId(name)].homogeneous
                np.testing.assert_allclose(M, ref[:3], rtol=0, atol=2e-6)  # float32 in the page
                # and the URDF read here: the link's frame times its visual origin
                link, i = name.rsplit("_", 1)
                frame = _link_frame(urdf, link, q, base) @ origins[link][int(i)]
                np.testing.assert_allclose(M, frame[:3], rtol=0, atol=2e-6)


def test_decimated_meshes_keep_their_outline(meshed):
    import pinocchio as pin

    from ocp.outputs.animate.html import decode_array
    from ocp.outputs.animate.meshes import package_dirs

    _, _, page, urdf = meshed
    data = embedded_scene(page)
    model = pin.buildModelFromUrdf(str(urdf))
    geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL, package_dirs=package_dirs(urdf))
    for m in data["meshes"]:
        V = decode_array(m["vertices"], "<f4", 3).astype(float)
        F = decode_array(m["faces"], "<u4", 3)
        assert len(F) == m["triangles"] and F.max() < len(V)
        full = geom.geometryObjects[geom.getGeometryId(m["name"])].geometry
        # coal's count, or the file's where coal mis-indexes a COLLADA file (read by
        # ocp.outputs.animate.collada, which also keeps the few degenerate triangles assimp drops)
        assert full.num_tris <= m["source_triangles"] <= 1.001 * full.num_tris
        ref = np.asarray(full.vertices())
        # merged vertices are means of the mesh's own: inside its box, and filling it to 1 cm
        assert np.all(V.min(axis=0) >= ref.min(axis=0) - 1e-6) and np.all(V.max(axis=0) <= ref.max(axis=0) + 1e-6)
        np.testing.assert_allclose(V.min(axis=0), ref.min(axis=0), rtol=0, atol=0.01)
        np.testing.assert_allclose(V.max(axis=0), ref.max(axis=0), rtol=0, atol=0.01)


def test_html_size_within_its_budget(meshed):
    from ocp.outputs.animate.html import SIZE_BUDGET, size_budget

    spec, _, page, _ = meshed
    data = embedded_scene(page)
    S, arms = len(data["t"]), len(spec.contacts)
    size = page.stat().st_size
    assert size <= size_budget(models=1, arms=arms, samples=S, layers=1), size
    # the stated limit: three meshed models, three arms, a simulation, 450 samples
    assert size_budget(models=3, arms=3, samples=450, layers=2) <= SIZE_BUDGET


def test_chromium_renders_the_meshes_offline(meshed, results, tmp_path):
    from PIL import Image

    exe = _chromium()
    spec, _, page, _ = meshed
    data = embedded_scene(page)
    png, netlog = tmp_path / "mesh.png", tmp_path / "net.json"
    console, dom = _render_dom(exe, page.as_uri(), png, netlog)
    assert [c for c in console if "GL Driver Message (OpenGL, Performance" not in c] == []
    assert _page_requests(netlog) == [] and remote_references(page.read_text(encoding="utf-8")) == []
    drawn = _drawn(dom)
    # read back from the drawn three.js objects: the floor at z = 0 under the 0.3 m bases, each
    # pedestal's middle halfway up, one label per arm, 7 meshes per arm
    assert drawn["floor"] == pytest.approx(0.0, abs=1e-12) and drawn["floor"] == data["floor"]
    for c in spec.contacts:
        assert drawn["pedestals"][c.name] == pytest.approx(0.5 * c.arm.base.xyz[2], abs=1e-9)
    assert drawn["labels"] == [c.name for c in spec.contacts]
    assert drawn["meshes"] == [7 * len(spec.contacts)]
    shot = np.asarray(Image.open(png).convert("RGB"), dtype=float)[:700]
    assert shot.std() > 10
    # the arms are solid: far more pixels of arm2's green (#2ca02c; neither the sky, the floor
    # nor the other arms are green) than with sticks
    sticks = tmp_path / "sticks.png"
    _render(exe, (results["spatial_three_arm"][1] / "animation.html").as_uri(), sticks, tmp_path / "n2.json")
    stick = np.asarray(Image.open(sticks).convert("RGB"), dtype=float)[:700]

    def green(a):
        return np.count_nonzero((a[..., 1] > a[..., 0] + 40) & (a[..., 1] > a[..., 2] + 40))

    assert green(shot) > 3 * green(stick) > 0


def _binary_stl(path, triangles):
    """Write ``triangles`` (T, 3, 3) as a binary STL file (zero normals)."""
    import struct

    tri = np.asarray(triangles, dtype="<f4")
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(tri)))
        for t in tri:
            f.write(np.zeros(3, "<f4").tobytes() + t.tobytes() + b"\0\0")


def _ur5_with_visuals(folder, mesh_uri):
    """models/urdf/ur5.urdf in a package tree ``folder/testpkg/urdf/`` with a mesh (``mesh_uri``,
    scaled 2 along z, its origin moved and turned) on the base and a box on the shoulder."""
    text = (MODELS / "urdf" / "ur5.urdf").read_text()
    text = text.replace('<link name="base_link">', '<link name="base_link"><visual>'
                        '<origin xyz="0.01 0.02 0.03" rpy="0.1 0.2 0.3"/><geometry>'
                        f'<mesh filename="{mesh_uri}" scale="1 1 2"/></geometry></visual>', 1)
    text = text.replace('<link name="shoulder_link">', '<link name="shoulder_link"><visual><geometry>'
                        '<box size="0.1 0.2 0.3"/></geometry></visual>', 1)
    urdf = folder / "testpkg" / "urdf" / "ur5.urdf"
    urdf.parent.mkdir(parents=True)
    urdf.write_text(text)
    return urdf


def test_meshes_from_a_package_tree_and_sticks_when_missing(results, tmp_path):
    """A URDF's package:// mesh is found from the URDF's own package tree; its triangles are
    embedded as the file has them; a mesh that is not found leaves the arm as sticks, said so."""
    from ocp.outputs.animate.html import decode_array

    spec, folder = results["spatial_three_arm"]
    nom = read(folder).with_meta(spec_hash="")
    tetra = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]])
    tris = tetra[[[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]]
    urdf = _ur5_with_visuals(tmp_path / "ok", "package://testpkg/meshes/tetra.stl")
    (urdf.parents[1] / "meshes").mkdir()
    _binary_stl(urdf.parents[1] / "meshes" / "tetra.stl", tris)
    page = animate(system_of(_with_urdf(spec, urdf, "contact")), folder, html=tmp_path / "ok.html", nominal=nom,
                   samples=3)["html"]
    data = embedded_scene(page)
    base, box = data["meshes"]
    assert (base["name"], box["name"]) == ("base_link_0", "shoulder_link_0")
    V = decode_array(base["vertices"], "<f4", 3)
    F = decode_array(base["faces"], "<u4", 3)
    # the file's triangles, corner for corner, scaled 2 along z (four vertices, shared)
    assert len(V) == 4 and {tuple(map(tuple, V[f])) for f in F} == \
        {tuple(map(tuple, (t * [1, 1, 2]).astype("<f4"))) for t in tris}
    B = decode_array(box["vertices"], "<f4", 3)
    np.testing.assert_allclose(np.abs(B), np.tile([0.05, 0.1, 0.15], (8, 1)), rtol=0, atol=1e-7)
    # the base's mesh sits at the visual origin in the spec's base frame
    c = spec.contacts[0]
    poses = decode_array(data["layers"][0]["meshes"][c.name], "<f4", 12).reshape(3, 2, 3, 4)
    ref = _placement(c.arm.base) @ _origin(ET.fromstring('<origin xyz="0.01 0.02 0.03" rpy="0.1 0.2 0.3"/>'))
    np.testing.assert_allclose(poses[1, 0], ref[:3], rtol=0, atol=1e-6)
    assert data["notes"] == []
    # the same URDF naming a mesh that is nowhere: sticks, and a note on the page
    missing = _ur5_with_visuals(tmp_path / "missing", "package://testpkg/meshes/none.stl")
    page = animate(system_of(_with_urdf(spec, missing, "contact")), folder, html=tmp_path / "missing.html",
                   nominal=nom, samples=3)["html"]
    data = embedded_scene(page)
    assert data["arm_meshes"] == {} and data["meshes"] == []
    assert len(data["notes"]) == 3 and all("could not be loaded" in n and "drawn as sticks" in n
                                           for n in data["notes"])
    # the links drawn are the forward kinematics as before
    np.testing.assert_array_equal(data["layers"][0]["links"][c.name][1],
                                  embedded_scene(tmp_path / "ok.html")["layers"][0]["links"][c.name][1])


def test_collada_reader_agrees_with_coal():
    """Where coal loads a COLLADA file whole (the Panda's), ocp.outputs.animate.collada reads the same
    triangles; where it does not (the UR5's, several materials a node), every vertex is used."""
    import pinocchio as pin

    from ocp.outputs.animate.collada import read_dae
    from ocp.outputs.animate.meshes import package_dirs

    for name, link in (("panda_description/urdf/panda.urdf", "panda_link1_0"),
                       ("ur_description/urdf/ur5_joint_limited_robot.urdf", "base_link_0")):
        urdf = _erd_urdf(name)
        model = pin.buildModelFromUrdf(str(urdf))
        geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL, package_dirs=package_dirs(urdf))
        obj = geom.geometryObjects[geom.getGeometryId(link)]
        V, F = read_dae(obj.meshPath)
        assert len(np.unique(F)) == len(V)
        g = obj.geometry
        Vc = np.asarray(g.vertices())
        Fc = np.array([[g.tri_indices(i)[j] for j in range(3)] for i in range(g.num_tris)])
        np.testing.assert_allclose(V.min(axis=0), Vc.min(axis=0), rtol=0, atol=1e-6)
        np.testing.assert_allclose(V.max(axis=0), Vc.max(axis=0), rtol=0, atol=1e-6)
        if link == "panda_link1_0":  # the same triangles: each one's corners (sorted) match one of the other's
            from scipy.spatial import cKDTree

            def corners(P, T):
                C = P[T]
                return np.take_along_axis(C, np.lexsort(C.transpose(2, 0, 1)[::-1])[..., None], axis=1).reshape(-1, 9)

            mine, theirs = corners(V, F), corners(Vc, Fc)
            assert len(mine) == len(theirs)
            assert cKDTree(theirs).query(mine)[0].max() < 1e-6 and cKDTree(mine).query(theirs)[0].max() < 1e-6
        else:  # coal's triangles of the node's second material join vertices of its first
            assert len(np.unique(Fc)) < len(Vc)


def test_ghost_within_a_pixel_is_said(simulated, tmp_path):
    from ocp.outputs import simulate as sim_mod

    spec, nom, sim = simulated
    run = tmp_path / "sim"
    write(nom, run)
    with Run(run, update=True) as added:
        sim_mod.write(sim, nom, added.dir, 2000.0, 100.0)
        added.commit("summary.json")
    page = animate(system_of(spec), run, samples=4)["html"]
    data = embedded_scene(page)
    nominal, simulated = data["layers"]
    gap = max(max(np.linalg.norm(np.array(simulated["links"][a]) - np.array(nominal["links"][a]), axis=-1).max()
                  for a in data["arms"]),
              max(np.linalg.norm(np.array(simulated["nodes"][n])[:, [3, 7, 11]]
                                 - np.array(nominal["nodes"][n])[:, [3, 7, 11]], axis=-1).max() for n in data["nodes"]))
    assert data["ghost_gap"] == pytest.approx(gap, rel=1e-12) and 0 < gap
    exe = _chromium()
    # a pixel at the scene's centre: the camera 1.25 sizes away, 75 degrees over 800 pixels
    pixel = 2 * 1.25 * data["size"] * np.linalg.norm(data["view"]) * np.tan(np.radians(37.5)) / 800
    assert gap < pixel  # this simulation follows closely
    _, dom = _render_dom(exe, page.as_uri(), tmp_path / "a.png", tmp_path / "a.json")
    note = "the simulation follows the nominal to within a pixel; the ghost is hidden behind it"
    assert any(n.startswith(note) for n in _drawn(dom)["notes"])
    # the same page with the simulation 10 pixels off: no such note
    far = page.read_text(encoding="utf-8").replace(f'"ghost_gap":{json.dumps(data["ghost_gap"])}',
                                                   f'"ghost_gap":{float(10 * pixel)!r}')
    assert far != page.read_text(encoding="utf-8")
    (tmp_path / "far.html").write_text(far, encoding="utf-8")
    _, dom = _render_dom(exe, (tmp_path / "far.html").as_uri(), tmp_path / "b.png", tmp_path / "b.json")
    assert _drawn(dom)["notes"] == []
