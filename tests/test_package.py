"""The package installs: a wheel built from the checkout holds every module of ``visgail``
and nothing else, and installed into a fresh venv it imports and runs a game from
outside the repository (where ``visgail.paths`` falls back to the working directory)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from visgail import paths

SOURCE = sorted(p.relative_to(paths.ROOT).as_posix() for p in (paths.ROOT / "visgail").rglob("*.py"))

CHECK = """
import json, sys
import gymnasium as gym
import visgail
from visgail import paths
from visgail.learn.gail import GAILConfig
from visgail.studies.sweep import run_sweep
env = gym.make(visgail.GAMES[1], obs_type="image")
obs, info = env.reset(seed=0)
print(json.dumps({"file": visgail.__file__, "root": str(paths.ROOT), "shape": list(obs.shape),
                  "mission": info["mission"], "games": len(visgail.GAMES)}))
"""


def run(cmd: list[str], **kw) -> subprocess.CompletedProcess[str]:
    out = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert out.returncode == 0, f"{' '.join(map(str, cmd))} failed:\n{out.stdout}\n{out.stderr}"
    return out


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel built from a copy of what the package is made of (setuptools builds in the
    source tree's ``build/``, so a build in the checkout could pick up stale files)."""
    src, dist = tmp_path_factory.mktemp("src"), tmp_path_factory.mktemp("dist")
    shutil.copytree(paths.ROOT / "visgail", src / "visgail", ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(paths.ROOT / name, src / name)
    pip = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(dist)]
    run([*pip, str(src)], cwd=dist)
    wheels = sorted(dist.glob("visgail-*.whl"))
    assert len(wheels) == 1, f"expected one visgail wheel, got {[w.name for w in wheels]}"
    return wheels[0]


def test_the_wheel_holds_exactly_the_package(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    modules = sorted(n for n in names if n.endswith(".py"))
    assert modules == SOURCE, f"wheel modules differ from visgail/: {sorted(set(modules) ^ set(SOURCE))}"
    top = {n.split("/")[0] for n in names}
    stray = sorted(n for n in top if n != "visgail" and not (n.startswith("visgail-") and n.endswith(".dist-info")))
    assert not stray, f"the wheel carries top-level entries other than the package: {stray}"


def test_the_wheel_imports_in_a_fresh_venv_outside_the_checkout(wheel, tmp_path):
    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    python = venv / "bin" / "python"
    run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps", str(wheel)])
    # the dependencies come from the project's venv; visgail itself only from the wheel
    site = Path(run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    (site / "project-deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VISGAIL_ROOT")}
    out = run([str(python), "-c", CHECK], cwd=work, env=env)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert Path(got["file"]).is_relative_to(venv), f"visgail was imported from {got['file']}, not the wheel"
    assert Path(got["root"]) == work.resolve(), "an installed copy should write under the working directory"
    assert got["shape"] == [53, 53, 3] and got["mission"] == "Go to Goal0" and got["games"] == 11


def test_visgail_root_overrides_the_checkout(tmp_path):
    assert paths.find_root({"VISGAIL_ROOT": str(tmp_path)}) == tmp_path.resolve()
    assert paths.find_root({}) == Path(paths.__file__).resolve().parent.parent  # this checkout
    installed = tmp_path / "site-packages" / "visgail"
    installed.mkdir(parents=True)
    assert paths.find_root({}, package_dir=installed) == Path.cwd().resolve()
