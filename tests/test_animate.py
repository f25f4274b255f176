"""3-D animation: offline HTML (no URL fetched), drawn links = URDF forward kinematics, headless
Chromium renders it without console messages, and the GIF has one frame per requested sample."""
import html.parser
import json
import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from closed_forms import MODELS
from conftest import spec_data
from ocp.animate import animate
from ocp.animate.scene import object_shape, pick_samples
from ocp.arms import load_arm
from ocp.cli import main
from ocp.errors import ModelError, OcpError, SpecError
from ocp.nominal import read, write
from ocp.runfolder import Run, seal
from ocp.solve import solve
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
        animate(spec, folder)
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
    axes = object_shape(spec)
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


def _render(exe, url, png, netlog):
    """Screenshot ``url`` (1200x800) with every host name unresolvable; return the console lines."""
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu-sandbox", "--use-angle=swiftshader",
           "--enable-unsafe-swiftshader", "--disable-background-networking", "--no-first-run",
           "--host-resolver-rules=MAP * ~NOTFOUND", f"--log-net-log={netlog}",
           "--enable-logging=stderr", "--v=0", "--window-size=1200,800",
           "--virtual-time-budget=4000", f"--screenshot={png}", url]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert png.is_file(), f"no screenshot: {run.stderr[-2000:]}"
    return [line for line in run.stderr.splitlines() if ":CONSOLE" in line]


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
    written = animate(spec, folder, html=False, video=gif, samples=7)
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
        animate(spec, folder, html=False, video=tmp_path / "x.avi", samples=3)
    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    with pytest.raises(OcpError, match="writing MP4 needs ffmpeg"):
        animate(spec, folder, html=False, video=tmp_path / "x.mp4", samples=3)
    assert not (tmp_path / "x.mp4").exists()
    # reported before any file is written
    with pytest.raises(OcpError, match="writing MP4 needs ffmpeg"):
        animate(spec, folder, html=tmp_path / "never.html", video=tmp_path / "x.mp4")
    assert not (tmp_path / "never.html").exists()


def test_mp4_where_ffmpeg_is_installed(results, tmp_path):
    from matplotlib import animation

    if not animation.writers.is_available("ffmpeg"):
        pytest.skip("ffmpeg is not installed: MP4 output is unavailable here (GIF is tested above)")
    spec, folder = results["planar_two_arm"]
    mp4 = animate(spec, folder, html=False, video=tmp_path / "x.mp4", samples=4)["video"]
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
        animate(bare, folder, nominal=read(folder).with_meta(spec_hash=""))


def test_simulation_is_drawn_with_the_nominal_as_ghost(results, tmp_path):
    """simulation.csv beside the nominal: a second layer from the simulated q, the nominal a ghost."""
    from ocp import simulate as sim_mod

    spec, folder = results["planar_two_arm"]
    nom = read(folder)
    run = tmp_path / "sim"
    write(nom, run)
    sim = sim_mod.simulate(spec, nom, kp=2000.0, kd=100.0)
    with Run(run, update=True) as added:  # as `ocp simulate` adds it: listed in the manifest
        sim_mod.write(sim, nom, added.dir, 2000.0, 100.0)
        added.commit("summary.json")
    data = embedded_scene(animate(spec, run, samples=4)["html"])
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
        animate(spec, run, samples=4)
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
    page = animate(named, tmp_path / "res", html=tmp_path / "a.html", samples=3)["html"]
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
