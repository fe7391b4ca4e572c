"""The wheel plans anywhere: it carries the robots and scenarios, and its kernel cache works read-only.

* ``python -m build`` (here ``--no-isolation``: no network at test time) makes
  the sdist and, from the sdist, the wheel; both carry ``robots/`` and
  ``scenarios/`` (the wheel inside the package, ``vfplan_pin/_data/``), byte
  for byte as in the repository, and no compiled or cached files.
* The wheel is installed into a new virtualenv that does not see the checkout
  (its dependencies come from this venv's site folders, named in a ``.pth``;
  the checkout is not among them), its site-packages made read-only (for root,
  the child also drops the capabilities that ignore file modes).  From an empty
  folder, with ``PYTHONPATH`` unset and a fresh ``HOME``: ``vfplan examples
  --copy .``, then ``vfplan plan paper_task1.yaml`` twice.  The first run
  compiles, says so in one line, and leaves numba's cache in the user's cache
  folder; the second says nothing and adds no cache file.  A copied scenario
  naming a shipped robot, one naming a robot file by path and one naming a robot
  of ``$VFPLAN_ROBOTS`` validate there too.

``.ci/run`` does the same with a real ``pip install`` of the wheel and its
dependencies into a clean virtualenv.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

from vfplan_pin._jit import COMPILE_NOTICE
from vfplan_pin.cli.examples import example_files
from vfplan_pin.cli.main import main
from vfplan_pin.io.robot_file import robots_dir
from vfplan_pin.io.shipped import shipped_dir

REPO = Path(__file__).resolve().parent.parent
SHIPPED = ("robots", "scenarios")
PR_CAPBSET_DROP = 24
#: CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER: what lets root write where the mode says no.
CAPS_OVER_MODES = (1, 2, 3)


def _repo_files(kind: str) -> dict[str, str]:
    """``{path under kind/: sha256}`` of the shipped folder in the checkout (no caches)."""
    root = REPO / kind
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(root.rglob("*"))
            if p.is_file() and "__pycache__" not in p.parts}


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    res = subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(REPO)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    return out


def test_wheel_carries_the_robots_and_scenarios(dist):
    (wheel,) = dist.glob("vfplan_pin-*.whl")  # built from the sdist (python -m build)
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        for kind in SHIPPED:
            prefix = f"vfplan_pin/_data/{kind}/"
            got = {n[len(prefix):]: hashlib.sha256(z.read(n)).hexdigest() for n in names if n.startswith(prefix)}
            assert got == _repo_files(kind), kind
    for must in ("vfplan_pin/py.typed", "vfplan_pin/adapters/templates/report.html", "vfplan_pin/cli/examples.py",
                 "vfplan_pin/_data/robots/denso_vs6556/denso_vs6556.urdf"):
        assert must in names, must
    assert [n for n in names if "__pycache__" in n or n.endswith((".pyc", ".nbi", ".nbc"))] == []
    assert [n for n in names if not n.startswith(("vfplan_pin/", "vfplan_pin-"))] == []


def test_sdist_has_what_builds_the_wheel(dist):
    (sdist,) = dist.glob("vfplan_pin-*.tar.gz")
    with tarfile.open(sdist) as t:
        names = {n.split("/", 1)[1] for n in t.getnames() if "/" in n}
    for kind in SHIPPED:
        assert {f"{kind}/{p}" for p in _repo_files(kind)} <= names, kind
    assert {"pyproject.toml", "README.md", "vfplan_pin/__init__.py", "tests/test_packaging.py"} <= names
    assert not any(n.startswith("benchmarks/results/") for n in names)


def _drop_override_caps() -> None:  # pragma: no cover - runs in the child, before exec
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in CAPS_OVER_MODES:
        if libc.prctl(PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


class Venv:
    """A virtualenv with the wheel installed, read-only, run from an empty folder as a new user would."""

    def __init__(self, root: Path, wheel: Path):
        self.root = root
        self.bin = root / "venv" / "bin"
        subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root / "venv")], check=True, timeout=120)
        subprocess.run([sys.executable, "-m", "pip", "--python", str(self.bin / "python"), "install", "--quiet",
                        "--no-deps", "--no-index", str(wheel)], check=True, timeout=300)
        site = subprocess.run([str(self.bin / "python"), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"
                               ], check=True, capture_output=True, text=True).stdout.strip()
        self.site = Path(site)
        # the dependencies: this venv's site folders (cmeel's included), never the checkout
        deps = [p for p in sys.path if p.startswith(sys.prefix) and Path(p).is_dir()]
        assert deps and not any(Path(p).resolve() == REPO for p in deps)
        (self.site / "_vfplan_deps.pth").write_text("\n".join(deps) + "\n")
        for p in [self.site, *self.site.rglob("*")]:
            if not p.is_symlink():
                p.chmod(p.stat().st_mode & ~0o222)
        self.home = root / "home"
        self.work = root / "work"
        self.home.mkdir()
        self.work.mkdir()
        keep = {k: v for k, v in os.environ.items() if k in ("LANG", "LC_ALL", "TMPDIR")}
        self.env = {**keep, "PATH": f"{self.bin}{os.pathsep}/usr/bin{os.pathsep}/bin", "HOME": str(self.home)}

    def run(self, *args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
        return subprocess.run(list(args), cwd=self.work, env={**self.env, **(env or {})}, capture_output=True,
                              text=True, timeout=900, preexec_fn=_drop_override_caps if os.geteuid() == 0 else None)

    def restore(self) -> None:
        for p in [self.site, *self.site.rglob("*")]:
            if not p.is_symlink():
                p.chmod(p.stat().st_mode | 0o200)


@pytest.fixture(scope="module")
def venv(dist, tmp_path_factory):
    (wheel,) = dist.glob("vfplan_pin-*.whl")
    v = Venv(tmp_path_factory.mktemp("wheel-venv"), wheel)
    try:
        yield v
    finally:
        v.restore()  # so that pytest can remove it


def _cache_files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.suffix in (".nbi", ".nbc")}


def test_installed_wheel_plans_from_an_empty_folder(venv):
    where = venv.run("python", "-c", "import os, sys, vfplan_pin; d = os.path.dirname(vfplan_pin.__file__); "
                     "print(d); print(os.access(d, os.W_OK)); open(os.path.join(d, 'probe'), 'w')")
    lines = where.stdout.split()
    assert lines[:2] == [str(venv.site / "vfplan_pin"), "False"], where.stdout + where.stderr
    assert "PermissionError" in where.stderr  # the package folder is read-only for the runs below

    res = venv.run("vfplan", "examples", "--copy", ".")
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in venv.work.glob("*.yaml")) == sorted(f.name for f in example_files())

    first = venv.run("vfplan", "plan", "paper_task1.yaml", "--out", "first")
    assert first.returncode == 0, first.stderr
    assert first.stderr.splitlines() == [COMPILE_NOTICE]
    metrics = json.loads((venv.work / "first" / "metrics.json").read_text())
    assert metrics["status"] == "reached" and metrics["collision_free"] is True
    cached = _cache_files(venv.home / ".cache" / "numba")
    assert len(cached) >= 16  # an index and a data file per kernel, in the user's cache folder
    assert _cache_files(venv.site) == set()

    second = venv.run("vfplan", "plan", "paper_task1.yaml", "--out", "second")
    assert second.returncode == 0, second.stderr
    assert second.stderr == ""  # nothing compiled, nothing said
    assert _cache_files(venv.home / ".cache" / "numba") == cached
    again = json.loads((venv.work / "second" / "metrics.json").read_text())
    assert (again["iterations"], again["travel_distance_m"]) == (metrics["iterations"], metrics["travel_distance_m"])


def test_installed_wheel_finds_every_robot(venv):
    """A shipped robot by name (one over example-robot-data too), a robot file by path, and $VFPLAN_ROBOTS."""
    res = venv.run("vfplan", "examples", "--copy", "mine")
    assert res.returncode == 0, res.stderr
    for name in ("ur5_box.yaml", "panda_box.yaml"):
        res = venv.run("vfplan", "validate", f"mine/{name}")
        assert res.returncode == 0 and ": ok (" in res.stdout, res.stderr
    own = venv.work / "myrobots" / "denso_copy"
    shutil.copytree(REPO / "robots" / "denso_vs6556", own)
    task = (venv.work / "mine" / "paper_task1.yaml").read_text()
    (venv.work / "by_path.yaml").write_text(task.replace("robot: denso_vs6556", f"robot: {own / 'robot.yaml'}"))
    (venv.work / "by_env.yaml").write_text(task.replace("robot: denso_vs6556", "robot: denso_copy"))
    res = venv.run("vfplan", "validate", "by_path.yaml")
    assert res.returncode == 0, res.stderr
    res = venv.run("vfplan", "validate", "by_env.yaml")
    assert res.returncode == 2 and "known robots: denso_vs6556, panda, ur5" in res.stderr
    res = venv.run("vfplan", "validate", "by_env.yaml", env={"VFPLAN_ROBOTS": str(own.parent)})
    assert res.returncode == 0, res.stderr


def test_checkout_uses_the_top_level_folders():
    """The editable install of a checkout has no _data: the repository's own folders are the shipped ones."""
    assert shipped_dir("robots") == REPO / "robots" and shipped_dir("scenarios") == REPO / "scenarios"
    assert not (REPO / "vfplan_pin" / "_data").exists()
    assert robots_dir() == REPO / "robots"
    with pytest.raises(ValueError, match="kind"):
        shipped_dir("meshes")  # type: ignore[arg-type]


def test_examples_lists_every_scenario(capsys):
    assert main(["examples"]) == 0
    out = capsys.readouterr().out.splitlines()
    names = sorted(p.name for p in (REPO / "scenarios").glob("*.yaml"))
    assert [line.split()[0] for line in out[:-1]] == names
    assert all(len(line.split(None, 1)) == 2 for line in out[:-1])  # each with a description
    assert any("paper_task1.yaml" in line and "partition plate" in line for line in out)


def test_examples_copy_refuses_to_overwrite(tmp_path, capsys):
    dest = tmp_path / "ex"
    assert main(["examples", "--copy", str(dest)]) == 0
    copied = sorted(p.name for p in dest.iterdir())
    assert copied == sorted(p.name for p in (REPO / "scenarios").glob("*.yaml"))
    assert (dest / "paper_task1.yaml").read_bytes() == (REPO / "scenarios" / "paper_task1.yaml").read_bytes()
    (dest / "paper_task1.yaml").write_text("mine\n")
    (dest / "ur5_box.yaml").unlink()
    capsys.readouterr()
    assert main(["examples", "--copy", str(dest)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("vfplan: error: <command line>: --copy: ")
    assert "(got 'dynamic_denso_box.yaml and " in err, err  # the first file that is there, and how many more
    assert (dest / "paper_task1.yaml").read_text() == "mine\n"  # not overwritten
    assert not (dest / "ur5_box.yaml").exists()  # and nothing else written either
    (tmp_path / "file").write_text("x")
    assert main(["examples", "--copy", str(tmp_path / "file")]) == 2
    assert "a folder to copy the examples into (this is a file)" in capsys.readouterr().err
