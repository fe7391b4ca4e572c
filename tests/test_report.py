"""Seeing the plan: the PNG plots, the self-contained report.html (rendered in a real
headless Chromium, offline), the live meshcat viewer on 127.0.0.1, the progress bar.

The browser test skips only when ``chromium`` is not installed, and says so in
its reason; CI installs it (``apt-get install -y chromium``).
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import socket
import subprocess
import tempfile
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from vfplan_pin import PlanResult, Status, build_problem, parse_scenario, plan
from vfplan_pin.adapters.plots import PLOT_FILES, plot_pngs, write_plots
from vfplan_pin.adapters.report import (
    COLORS,
    MAX_FRAMES,
    chromium_args,
    meshcat_bundle_path,
    pack_commands,
    scene_commands,
    write_report,
)
from vfplan_pin.adapters.viewer import view
from vfplan_pin.cli.progress import Progress
from vfplan_pin.io.output import metrics_dict

CHROMIUM = shutil.which("chromium")
NO_CHROMIUM = ("CHROMIUM IS NOT INSTALLED: the real-browser test of report.html DID NOT RUN "
               "(install it: apt-get install -y chromium; CI does, and sets VFPLAN_REQUIRE_CHROMIUM=1 "
               "so that there this test fails instead of skipping)")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SEEK = 150  # the iteration the browser test looks at: forearm and wrist fields are on there


@pytest.fixture(scope="module")
def task1(task1_problem):
    return task1_problem, plan(task1_problem)


@pytest.fixture(scope="module")
def report(task1, tmp_path_factory):
    problem, result = task1
    out = tmp_path_factory.mktemp("report")
    pngs = write_plots(out, result, problem.robot, problem.scenario.planner)
    metrics = metrics_dict(problem.scenario.name, problem.robot, result, problem.scenario.paper_reference)
    html = write_report(out / "report.html", problem, result, metrics, pngs)
    return out, pngs, html


# ---------------------------------------------------------------- plots
def test_pngs_are_valid_and_not_trivial(report):
    import matplotlib.image as mpimg

    out, pngs, _ = report
    assert [p.name for p in pngs] == list(PLOT_FILES)
    for p in pngs:
        data = p.read_bytes()
        assert data[:8] == PNG_SIGNATURE, p.name
        assert len(data) > 10_000, (p.name, len(data))
        img = mpimg.imread(p)
        assert img.ndim == 3 and img.shape[0] >= 300 and img.shape[1] >= 600, (p.name, img.shape)
        assert float(np.std(img[..., :3])) > 0.05, f"{p.name} is nearly uniform"
        assert b"Software" not in data and b"tIME" not in data  # no version or date in the bytes


def test_pngs_are_deterministic(task1, report, tmp_path):
    problem, result = task1
    again = write_plots(tmp_path, result, problem.robot, problem.scenario.planner)
    for a, b in zip(report[1], again):
        assert a.read_bytes() == b.read_bytes(), a.name
    # the in-memory PNGs (for an atomic result folder) are the same bytes
    assert plot_pngs(result, problem.robot, problem.scenario.planner) == {p.name: p.read_bytes() for p in again}


# ---------------------------------------------------------------- the scene
def _lowered(scene):
    return [c.lower() for c in scene.commands]


def test_scene_replay_follows_the_plan(task1):
    problem, result = task1
    robot = problem.robot
    scene = scene_commands(problem, result, max_frames=60)
    assert len(scene.frames) <= 60 + len(result.target_steps) + 1
    assert scene.frames[0] == 0 and scene.frames[-1] == result.iterations
    assert set(result.target_steps) <= set(scene.frames)
    cmds = _lowered(scene)
    anim = cmds[-1]
    assert anim["type"] == "set_animation" and anim["path"] == "/vfplan_animation"
    clips = {a["path"]: {t["name"]: t for t in a["clip"]["tracks"]} for a in anim["animations"]}
    # every moving joint is animated
    for j in range(1, robot.model.njoints):
        assert f"/meshcat/robot/{robot.model.names[j]}" in clips
    er = np.asarray(result.er)
    for k, e in enumerate(robot.ellipsoids):
        L = float(np.linalg.norm(robot.ellipsoid_foci[k][1] - robot.ellipsoid_foci[k][0]))
        base = f"/meshcat/robot/{robot.model.names[robot.ellipsoid_joint[k]]}/cover_{e.name}"
        scale = clips[f"{base}/dmax"][".scale"]["keys"]
        colour = clips[f"{base}/dmin/<object>"][".material.color"]["keys"]
        for key_s, key_c in zip(scale, colour):
            i = int(key_s["time"])
            a = 0.5 * L * (e.kp + er[min(i, len(er) - 1)])  # D_max: major axis L (Kp + Er)
            b = np.sqrt(a * a - 0.25 * L * L)  # confocal with D_min
            assert np.allclose(key_s["value"], [a, b, b], rtol=1e-9)
            on = result.ellipsoid_force_n[min(i, len(er) - 1), k] > 0
            assert tuple(key_c["value"]) == COLORS["dmin_active" if on else "dmin"], (e.name, i)
    # the replay shows active fields at all (Task 1 drives the wrist into its field)
    assert any(scene.info["act"])


def test_scene_is_deterministic_and_capped(task1):
    problem, result = task1
    a = pack_commands(scene_commands(problem, result).commands)
    b = pack_commands(scene_commands(problem, result).commands)
    assert a == b
    assert len(scene_commands(problem, result).frames) <= MAX_FRAMES + len(result.target_steps) + 1


def test_every_obstacle_type_is_drawn(tmp_path):
    stl = tmp_path / "tet.stl"
    stl.write_text("solid t\n" + "".join(
        f"facet normal 0 0 0\nouter loop\n{''.join(f'vertex {x} {y} {z}' + chr(10) for x, y, z in tri)}endloop\n"
        "endfacet\n" for tri in [((0, 0, 0), (1, 0, 0), (0, 1, 0)), ((0, 0, 0), (0, 1, 0), (0, 0, 1)),
                                 ((0, 0, 0), (0, 0, 1), (1, 0, 0)), ((1, 0, 0), (0, 0, 1), (0, 1, 0))])
        + "endsolid t\n")
    np.save(tmp_path / "cloud.npy", np.random.default_rng(1).uniform(-0.05, 0.05, (500, 3)) + [-0.8, 0.8, 0.3])
    far = [-0.8, -0.8, 0.3]
    sc = parse_scenario({
        "name": "shapes", "robot": "denso_vs6556", "start_deg": [0, 0, 90, 0, 90, 0],
        "obstacles": [
            {"name": "b", "type": "box", "size": [0.1, 0.1, 0.1], "position": far},
            {"name": "p", "type": "plate", "size": [0.01, 0.3, 0.3], "position": [-0.8, 0, 0.3],
             "holes": [{"center": [0, 0], "size": [0.1, 0.1]}]},
            {"name": "s", "type": "sphere", "radius": 0.05, "position": [0.8, -0.8, 0.3]},
            {"name": "c", "type": "cylinder", "radius": 0.05, "length": 0.2, "position": [0.8, 0.8, 0.3]},
            {"name": "k", "type": "capsule", "radius": 0.05, "length": 0.2, "position": [-0.8, 0.4, 0.3]},
            {"name": "m", "type": "mesh", "file": "tet.stl", "scale": 0.1, "position": [0.8, 0.4, 0.3]},
            {"name": "q", "type": "points", "file": "cloud.npy"},
        ],
        "targets": [{"position": [0.4, 0.0, 0.5]}],
    }, "<test>", tmp_path)
    problem = build_problem(sc)
    q = problem.start
    ee = problem.robot.ee_position(q)
    result = PlanResult(status=Status.MAX_ITERATIONS, path=np.array([q, q]), ee_path=np.array([ee, ee]),
                        iterations=1, targets_reached=0, n_targets=1, compute_time_s=0.0,
                        step_times_s=np.zeros(1), final_error_m=0.1, clearance_m=np.array([0.1, 0.1]))
    scene = scene_commands(problem, result)
    assert scene.skipped == []
    cmds = _lowered(scene)
    objects = {c["path"]: c["object"] for c in cmds if c["type"] == "set_object"}
    kinds = {p.split("/")[3]: o["object"]["type"] for p, o in objects.items() if p.startswith("/meshcat/obstacles/")}
    assert kinds == {"b": "Mesh", "p": "Mesh", "s": "Mesh", "c": "Mesh", "k": "Mesh", "m": "Mesh", "q": "Points"}
    assert sum(p.startswith("/meshcat/obstacles/p/") for p in objects) == 4  # the plate's four boxes
    # three.js cylinders run along y, Coal's along z: the placement turns y onto z
    tf = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in cmds if c["type"] == "set_transform"}
    assert np.allclose(tf["/meshcat/obstacles/c/part0"][:3, :3] @ [0, 1, 0], [0, 0, 1])
    # one frame (no replay to animate) still draws the robot at its start
    assert cmds[-1]["type"] != "set_animation" or len(scene.frames) >= 2


def test_report_is_self_contained(report):
    _, pngs, html_path = report
    text = html_path.read_text(encoding="utf-8")
    bundle = meshcat_bundle_path().read_text(encoding="utf-8")
    assert bundle in text, "the meshcat/three.js bundle is not embedded"
    page = text.replace(bundle, "")
    refs = re.findall(r"""(?:src|href)\s*=\s*["']([^"']*)["']""", page, flags=re.I)
    assert refs and all(r.startswith("data:") for r in refs), [r[:60] for r in refs if not r.startswith("data:")]
    assert not re.search(r"https?://", page), "a URL outside the bundle"
    assert "<link rel=\"stylesheet\"" not in page and "import(" not in page
    assert page.count("data:image/png;base64,") == len(pngs)
    assert "MeshCat.Viewer" in page and "handle_command_bytearray" in page
    assert 0.5e6 < html_path.stat().st_size < 20e6


# ---------------------------------------------------------------- a real browser
def _chromium(url: str, png: Path, netlog: Path, profile_root: Path) -> subprocess.Popen:
    profile = tempfile.mkdtemp(dir=profile_root)  # a fresh profile per run
    cmd = chromium_args(url, png, profile, chromium=CHROMIUM,
                        extra=(f"--log-net-log={netlog}", "--enable-logging=stderr", "--v=0"))
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                            text=True, errors="replace")


def _page_requests(netlog: Path) -> list[str]:
    """URLs the page asked the network stack for (the browser's own background requests left out)."""
    text = netlog.read_text(encoding="utf-8", errors="replace")
    try:
        log = json.loads(text)
    except json.JSONDecodeError:  # a log cut short: close its event list
        log = json.loads(text.rstrip().rstrip(",") + "]}")
    names = {v: k for k, v in log["constants"]["logEventTypes"].items()}
    urls = []
    for ev in log.get("events", []):
        p = ev.get("params") or {}
        if names.get(ev.get("type")) != "URL_REQUEST_START_JOB" or "url" not in p:
            continue
        # Chromium's own requests (component updater, accounts, time) have no initiating origin
        if p.get("initiator") == "not an origin" and "file://" not in p.get("network_isolation_key", ""):
            continue
        urls.append(p["url"])
    return urls


def _stage(img: np.ndarray) -> np.ndarray:
    """The 3D pane of a 1280 x 900 screenshot without the overlays (HUD, legend, meshcat's panel)."""
    return img[60:600, 230:1030, :3]


def _colour_counts(img: np.ndarray) -> dict[str, int]:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    hi, lo = img.max(axis=-1), img.min(axis=-1)
    return {
        "link": int(np.sum((hi - lo < 0.08) & (hi > 0.55) & (hi < 0.97))),  # lit light-grey links (not white)
        "dmin": int(np.sum((r > g + 0.15) & (b > g + 0.15))),  # violet D_min
        "active": int(np.sum((r > 0.55) & (g < 0.5 * r) & (b < 0.5 * r))),  # red D_min: field on
        "path": int(np.sum((r > 0.7) & (g > 0.45 * r) & (g < 0.8 * r) & (b < 0.3 * r))),  # orange tube
        "obstacle": int(np.sum((r > 0.45) & (r > g + 0.08) & (g > b + 0.08) & (r - b < 0.5))),  # tan
    }


@pytest.mark.skipif(CHROMIUM is None and os.environ.get("VFPLAN_REQUIRE_CHROMIUM") != "1", reason=NO_CHROMIUM)
def test_report_renders_offline_in_chromium(task1, report, tmp_path):
    import matplotlib.image as mpimg

    if CHROMIUM is None:
        pytest.fail("VFPLAN_REQUIRE_CHROMIUM=1 but chromium is not installed")

    _, result = task1
    html = report[2]
    (tmp_path / "empty.html").write_text("<!DOCTYPE html><html><body></body></html>\n")
    (tmp_path / "online.html").write_text(  # a page that does reach out: proves the net-log check sees it
        '<!DOCTYPE html><html><body><img src="http://example.invalid/a.png">'
        '<script>fetch("https://example.org/b.json").catch(function () {});</script></body></html>\n')
    runs = {
        "seek": f"{html.as_uri()}#iteration={SEEK}",
        "start": f"{html.as_uri()}#iteration=0",
        "empty": (tmp_path / "empty.html").as_uri(),
        "online": (tmp_path / "online.html").as_uri(),
    }
    procs = {k: _chromium(u, tmp_path / f"{k}.png", tmp_path / f"{k}.netlog.json", tmp_path) for k, u in runs.items()}
    logs = {}
    for k, p in procs.items():
        try:
            _, logs[k] = p.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            p.kill()
            p.communicate()
            pytest.fail(f"chromium did not finish rendering {runs[k]}")
        assert (tmp_path / f"{k}.png").is_file(), f"no screenshot of {runs[k]}:\n{logs[k][-2000:]}"
    img = {k: mpimg.imread(tmp_path / f"{k}.png")[..., :3] for k in runs}

    # the page ran: the scene loaded, the replay went to the iteration asked for, no script error
    console = [ln for ln in logs["seek"].splitlines() if ":CONSOLE" in ln]
    assert any("vfplan-report: ready" in ln and "animation none" not in ln for ln in console), console
    want = ",".join(n for n, f in zip(result.carrier_names, result.ellipsoid_force_n[SEEK]) if f > 0) or "-"
    assert any(f"at iteration {SEEK}, field on: {want}" in ln for ln in console), console
    bad = [ln for ln in console if re.search(r"Uncaught|vfplan-report: error|PropertyBinding|No target node", ln)]
    assert not bad, bad

    # it is not an empty page, and it shows the robot, its covers, active fields and the obstacles
    seek, empty = img["seek"], img["empty"]
    assert float(np.std(empty)) < 0.01
    assert float(np.std(seek)) > 0.1
    assert float(np.mean(np.abs(seek - empty))) > 0.15
    c = _colour_counts(_stage(seek))
    assert c["link"] > 3000, c
    assert c["dmin"] > 2000, c
    assert c["active"] > 300, c
    assert c["obstacle"] > 20000, c
    assert all(v == 0 for k, v in _colour_counts(_stage(empty)).items() if k != "link")
    # the replay moves: at iteration 0 the arm stands elsewhere and no field is on
    start = _stage(img["start"])
    assert float(np.mean(np.abs(start - _stage(seek)))) > 0.01
    assert _colour_counts(start)["active"] < c["active"] / 20
    assert _colour_counts(start)["path"] > 200  # the whole end-effector path is drawn from the start

    # no network: the report asked for nothing but file: and data: URLs; the check itself works
    for k in ("seek", "start"):
        reqs = _page_requests(tmp_path / f"{k}.netlog.json")
        assert [u for u in reqs if not u.startswith(("file:", "data:", "blob:"))] == [], reqs
    seen = _page_requests(tmp_path / "online.netlog.json")
    assert "http://example.invalid/a.png" in seen and "https://example.org/b.json" in seen, seen


# ---------------------------------------------------------------- the live viewer
def _listeners(port: int) -> list[str]:
    """Local addresses (hex, as /proc/net/tcp{,6} has them) of the sockets listening on ``port``."""
    out = []
    for f in ("/proc/net/tcp", "/proc/net/tcp6"):
        p = Path(f)
        if not p.exists():
            continue
        for line in p.read_text().splitlines()[1:]:
            cols = line.split()
            addr, hexport = cols[1].split(":")
            if cols[3] == "0A" and int(hexport, 16) == port:  # 0A: LISTEN
                out.append(addr)
    return out


def _other_address() -> str | None:
    """A non-loopback address of this machine, if it has one."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: nothing is sent
            ip = s.getsockname()[0]
        return None if ip.startswith("127.") else ip
    except OSError:
        return None


def test_view_serves_on_localhost_only_and_stops(task1):
    problem, result = task1
    with view(problem, result, quiet=True, max_frames=40) as v:
        assert v.server.alive()
        assert v.url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(v.url, timeout=10) as resp:
            assert resp.status == 200
            page = resp.read().decode("utf-8", "replace")
        assert "MeshCat.Viewer" in page
        web_port = int(v.url.split(":")[2].split("/")[0])
        zmq_port = int(v.server.zmq_url.rsplit(":", 1)[1])
        if Path("/proc/net/tcp").exists():
            for port in (web_port, zmq_port):
                assert _listeners(port) == ["0100007F"], (port, _listeners(port))  # 127.0.0.1, IPv4 only
        ip = _other_address()
        if ip is not None:
            with pytest.raises(OSError), socket.create_connection((ip, web_port), timeout=2):
                pass
        v.replay()  # a live server takes the replay again
    assert not v.server.alive()
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", web_port), timeout=2):
        pass


# ---------------------------------------------------------------- progress bar
class _FakeTTY(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_silent_off_a_tty_and_when_quiet():
    for stream, quiet in ((io.StringIO(), False), (_FakeTTY(), True)):
        with Progress(10, "plan", stream=stream, quiet=quiet) as bar:
            for _ in range(10):
                bar.update()
        assert stream.getvalue() == "" and not bar.enabled


def test_progress_draws_on_a_tty_and_cleans_up():
    tty = _FakeTTY()
    with Progress(4, "compare", stream=tty, min_interval_s=0.0, width=8) as bar:
        for m in ("vf", "vf-exact", "hybrid", "ompl"):
            bar.update(label=m)
        assert "4/4 100%" in tty.getvalue() and "[########]" in tty.getvalue()
    assert tty.getvalue().endswith("\r")  # the line is erased at the end
