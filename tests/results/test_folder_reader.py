"""A result folder read as a trust boundary (:mod:`ocp.results.folder_reader`): only what its manifest
lists, as listed, within bounds, and nothing of a file outside the folder in any message.

One solved folder (``ocp solve`` of the book example) is copied per test and tampered with the
way a shared folder can be: an inflating ``nominal.npz``, a planted file, a blank hash, a
manifest entry that climbs out of the folder, a symlinked file; then a property-based test of
the reader on random manifests.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import resource
import shutil
import struct
import subprocess
import sys
import tempfile
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from closed_forms import MODELS
from ocp.results.folder_reader import ManifestError, read_verified
from ocp.results.nominal import read

BOOK = MODELS / "book_linear.yaml"


def ocp(*args, limit_as: int | None = None):
    def preexec():
        if limit_as is not None:
            resource.setrlimit(resource.RLIMIT_AS, (limit_as, limit_as))

    return subprocess.run([sys.executable, "-m", "ocp", *map(str, args)], capture_output=True,
                          text=True, preexec_fn=preexec)


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("solved") / "run"
    r = ocp("solve", BOOK, "--method", "book", "--no-plots", "--out", out)
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture
def run(solved, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(solved, out, symlinks=True)
    return out


def record(folder: Path, head: str = "summary.json") -> dict:
    return json.loads((folder / head).read_text())


def rewrite(folder: Path, data: dict, head: str = "summary.json") -> None:
    (folder / head).write_text(json.dumps(data))


def entry(data: bytes) -> dict:
    return {"sha256": hashlib.sha256(data).hexdigest(), "size": len(data)}


def relist(folder: Path, name: str) -> None:
    """List ``name`` with its current digest, as someone who reseals a tampered folder would."""
    rec = record(folder)
    rec["manifest"][name] = entry((folder / name).read_bytes())
    rewrite(folder, rec)


def one_line_refusal(r, *needles) -> None:
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    for needle in needles:
        assert needle in r.stderr, r.stderr


def tree(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))}


# ------------------------------------------------------------------------- the npz bomb

def _bomb(n_declared: int) -> bytes:
    """An .npz whose ``t`` member declares ``n_declared`` float64 samples: a few compressed
    bytes on disk, the rest of the members copied."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False,
                                               "shape": (n_declared,)})
    return buf.getvalue() + bytes(4096)


def test_an_inflating_npz_is_refused_under_an_address_space_limit(run):
    npz = run / "nominal.npz"
    n, original = record(run)["N"], npz.stat().st_size
    with zipfile.ZipFile(npz) as src:
        members = {i.filename: src.read(i) for i in src.infolist()}
    with zipfile.ZipFile(npz, "w", zipfile.ZIP_DEFLATED) as dst:
        for name, data in members.items():
            # t declares 2**30 samples (8 GB), far beyond the summary's N
            dst.writestr(name, (_bomb(1 << 30) if name == "t.npy" else data))
    assert npz.stat().st_size < original and n < 10_000  # the file is smaller than the real one
    relist(run, "nominal.npz")
    before = tree(run)
    r = ocp("animate", run, "--out", run.parent / "a.html", "--no-simulation", limit_as=1 << 30)
    one_line_refusal(r, "nominal.npz", "'t.npy'", f"({n},)")
    r = ocp("plot", run, limit_as=1 << 30)
    one_line_refusal(r, "nominal.npz")
    assert tree(run) == before and not (run.parent / "a.html").exists()
    with pytest.raises(ManifestError, match="declares <f8 \\(1073741824,\\)"):
        read(run)


def test_a_summary_that_claims_more_samples_than_the_archive_holds_is_refused(run):
    """N and the member's header agree on a huge count and its declared size says so too: the
    arrays would inflate beyond the archive itself (which the tool writes uncompressed)."""
    big = 1 << 28
    rec = record(run)
    with zipfile.ZipFile(run / "nominal.npz") as src:
        members = {i.filename: src.read(i) for i in src.infolist()}
    names = ["t", *[c["name"] for c in rec["columns"]]]
    small = _bomb(big)
    path = run / "nominal.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as dst:
        for name in names:
            dst.writestr(f"{name}.npy", small)
        dst.writestr("__nominal__.npy", members["__nominal__.npy"])
    blob = bytearray(path.read_bytes())
    # forge every member's declared (uncompressed) size: 8 bytes a sample, in both headers
    declared = struct.pack("<I", min(8 * big + 128, 0xFFFFFFFE))
    for sig, off in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
        at = blob.find(sig)
        while at >= 0:
            name_len = struct.unpack_from("<H", blob, at + (26 if sig == b"PK\x03\x04" else 28))[0]
            start = at + (30 if sig == b"PK\x03\x04" else 46)
            if not bytes(blob[start:start + name_len]).startswith(b"__nominal__"):
                blob[at + off:at + off + 4] = declared
            at = blob.find(sig, at + 4)
    path.write_bytes(bytes(blob))
    rec["N"] = big
    rec["manifest"]["nominal.npz"] = entry(bytes(blob))
    rewrite(run, rec)
    with pytest.raises(ManifestError, match="inflate beyond the archive's own size"):
        read(run)


# -------------------------------------------------------------------- data outside the manifest

def test_a_planted_simulation_is_refused_not_drawn_nor_sealed(run):
    (run / "simulation.csv").write_text("t,q.arm1.slide\n0,1\n")
    before = tree(run)
    for args in (["animate", run], ["animate", run, "--out", run.parent / "a.html"], ["plot", run],
                 ["simulate", run]):
        one_line_refusal(ocp(*args), "simulation.csv", "does not list")
    assert tree(run) == before


def test_a_blank_hash_and_a_blank_spec_hash_are_refused(run):
    rec = record(run)
    saved = dict(rec["manifest"]["nominal.csv"])
    rec["manifest"]["nominal.csv"]["sha256"] = ""
    rewrite(run, rec)
    one_line_refusal(ocp("animate", run, "--no-simulation"), "nominal.csv", "blank or missing")
    rec["manifest"]["nominal.csv"] = saved
    rec["spec_hash"] = ""
    rewrite(run, rec)
    one_line_refusal(ocp("animate", run, "--no-simulation"), "no spec hash")
    one_line_refusal(ocp("simulate", run), "no spec hash")
    assert not (run / "animation.html").exists() and not (run / "simulation.csv").exists()


def test_a_changed_spec_is_refused(run, tmp_path):
    changed = tmp_path / "spec" / "book_linear.yaml"
    shutil.copytree(run / "spec", changed.parent)
    changed.write_text(changed.read_text().replace("mass: 25.0", "mass: 26.0"))
    one_line_refusal(ocp("animate", changed, run, "--no-simulation"), "another spec")


@pytest.mark.parametrize("name", ["../../../../etc/passwd", "/etc/passwd", "spec/../../x",
                                  "a\\b", "nul\x00byte"])
def test_a_manifest_entry_outside_the_folder_is_refused(run, name):
    passwd = Path("/etc/passwd").read_bytes()
    rec = record(run)
    rec["manifest"][name] = entry(passwd)
    rewrite(run, rec)
    r = ocp("animate", run, "--no-simulation")
    one_line_refusal(r, "manifest name")
    assert "root:" not in r.stderr
    with pytest.raises(ManifestError, match="manifest name"):
        read_verified(run)


def test_a_symlinked_listed_file_is_refused_and_never_quoted(run, tmp_path):
    outside = tmp_path / "secret.csv"
    outside.write_text("SECRET-LINE,not a number\n")
    (run / "nominal.csv").unlink()
    (run / "nominal.csv").symlink_to(outside)
    relist(run, "nominal.csv")  # the manifest even matches what the link points to
    for args in (["animate", run, "--no-simulation"], ["plot", run]):
        r = ocp(*args)
        one_line_refusal(r, "nominal.csv", "symbolic link")
        assert "SECRET" not in r.stderr
    # a symlinked folder on the way to a listed file
    shutil.move(run / "spec", tmp_path / "elsewhere")
    (run / "spec").symlink_to(tmp_path / "elsewhere", target_is_directory=True)
    with pytest.raises(ManifestError, match="symbolic link"):
        read_verified(run, exact=False)


# ------------------------------------------------------------------------- property-based

SECRET = b"SECRET-OUTSIDE-THE-FOLDER"
REAL = ["a.csv", "b.bin", "sub/c.txt", "sub/deep/d.npz", "ü/é.json"]
CAP = 256

names = st.one_of(
    st.sampled_from(REAL),
    st.sampled_from(["..", "../secret", "../../secret", "/tmp/secret", "sub/../../secret", ".", "",
                     "sub/", "a.csv/", "sub//c.txt", "a\\..\\secret", "a\x00.csv", "link", "dirlink/c.txt",
                     "summary.json", "sub"]),
    st.text(min_size=0, max_size=12),
)


def entries(real: dict):
    return st.one_of(
        st.sampled_from([entry(v) for v in real.values()] + [entry(SECRET)]),
        st.fixed_dictionaries({"sha256": st.one_of(st.just(""), st.none(), st.text(max_size=70),
                                                   st.just("0" * 64)),
                               "size": st.one_of(st.integers(-5, 1 << 62), st.booleans(), st.none(),
                                                 st.just("12"))}),
        st.none(), st.integers(), st.text(max_size=5),
    )


@st.composite
def folders(draw):
    real = {n: draw(st.binary(max_size=CAP * 2)) for n in REAL}
    manifest = {}
    for _ in range(draw(st.integers(0, 6))):
        name = draw(names)
        manifest[name] = draw(entries(real))
    if draw(st.booleans()):  # the right digest of each real file, then perturbed above
        manifest = {**{n: entry(v) for n, v in real.items()}, **manifest}
    links = draw(st.lists(st.sampled_from(REAL), max_size=2, unique=True))
    head = draw(st.sampled_from([{"tool": "ocp-nominals", "format": 1}, {"tool": "ocp-nominals", "format": 1},
                                 {}, {"tool": "other", "format": 1}, {"tool": "ocp-nominals", "format": "1"}]))
    return real, manifest, links, head, draw(st.booleans()), draw(st.booleans())


def _inside(fd: int, root: str) -> bool:
    target = os.readlink(f"/proc/self/fd/{fd}")
    return target == root or target.startswith(root + os.sep)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(folders())
def test_the_reader_never_reads_outside_never_exceeds_its_cap_and_raises_only_its_error(case):
    real, manifest, links, head, exact, planted_links = case
    with tempfile.TemporaryDirectory() as tmp:
        top = Path(tmp).resolve()
        (top / "secret").write_bytes(SECRET)
        folder = top / "run"
        for name, data in real.items():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            (folder / name).write_bytes(data)
        for name in links:
            (folder / name).unlink()
            (folder / name).symlink_to(top / "secret")
        if planted_links:
            (folder / "link").symlink_to(top / "secret")
            (folder / "dirlink").symlink_to(folder / "sub", target_is_directory=True)
        (folder / "summary.json").write_text(json.dumps({**head, "manifest": manifest}))
        root, outside, real_open = str(folder), [], os.open

        def watched_open(path, flags, mode=0o777, *, dir_fd=None):
            fd = real_open(path, flags, mode, dir_fd=dir_fd)
            if not _inside(fd, root):
                outside.append(os.readlink(f"/proc/self/fd/{fd}"))
            return fd

        got, errors = [], []
        tracemalloc.start()
        try:
            with pytest.MonkeyPatch.context() as mp:
                mp.setattr(os, "open", watched_open)
                try:
                    checked = read_verified(folder, "summary.json", exact=exact)
                    for name in list(checked.manifest):
                        try:
                            got.append(checked.bytes(name, CAP))
                        except ManifestError as err:
                            errors.append(str(err))
                except ManifestError as err:
                    errors.append(str(err))
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert outside == [], outside
        assert all(len(data) <= CAP and SECRET not in data for data in got)
        assert all("\n" not in e and SECRET.decode() not in e for e in errors)
        assert peak < 4 * 1024 * 1024
