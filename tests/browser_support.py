"""JupyterLab on loopback, for the browser test (RECIPES: a real browser, JupyterLab in
headless Chromium).

``lab_copy(tmp)`` copies ``notebooks/`` into ``tmp/notebooks`` and points each copied
notebook's ``parameters`` cell (and its py:percent twin) at quick mode and ``tmp/out`` (so neither autosave nor the
notebook itself writes into the repository); ``start_lab(root, tmp)`` starts
JupyterLab through ``tools/lab.py`` (``make lab``'s command) on ``127.0.0.1``, a free port and a random token,
with every Jupyter config, data, runtime, settings and workspace folder inside ``tmp``;
``LabServer.stop()`` shuts it down (kernels first) and kills what is left by PID.

Playwright drives the system Chromium (``CHROMIUM``, installed by
``tools/install_chromium.sh``); ``playwright install`` is never run.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import psutil
from notebook_checks import twin_text

from visgail import paths

CHROMIUM: Path = Path("/usr/bin/chromium")
"""Debian's chromium, as ``tools/install_chromium.sh`` installs it."""
CHROMIUM_ARGS: tuple[str, ...] = (
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--disable-dev-shm-usage",
)
"""RECIPES: without the background-networking flags Chromium keeps trying hosts it cannot reach."""
LAB: Path = paths.ROOT / "tools" / "lab.py"
"""What ``make lab`` runs."""
NOTIFICATION_PLUGIN = "@jupyterlab/apputils-extension:notification"
NOTIFICATION_SETTINGS: dict[str, object] = {"fetchNews": "false", "checkForUpdates": False}
"""RECIPES: stops the news pop-up covering the page."""
QUICK_PARAMETERS: dict[str, object] = {"quick": True, "seed": 0}
"""Parameters set in every copied notebook (those it has); ``output_dir`` is added per run."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def set_parameters(source: str, values: dict[str, object]) -> str:
    """``source`` of a ``parameters`` cell with each ``name = ...`` line of ``values``
    replaced by ``name = repr(value)`` (the comment after it dropped). A name the cell
    does not assign is skipped; returns the new source."""
    lines = source.splitlines()
    for name, value in values.items():
        pattern = re.compile(rf"^{re.escape(name)}\s*=")
        lines = [f"{name} = {value!r}" if pattern.match(line) else line for line in lines]
    return "\n".join(lines)


def lab_copy(tmp: Path) -> tuple[Path, Path]:
    """Copy ``notebooks/`` to ``tmp/notebooks`` with quick parameters and
    ``output_dir = tmp/out``; returns ``(notebooks_copy, out)``. Raises ``ValueError``
    when a copied notebook has no ``parameters`` cell assigning ``output_dir``."""
    root, out = tmp / "notebooks", tmp / "out"
    shutil.copytree(paths.NOTEBOOKS, root, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    values = {**QUICK_PARAMETERS, "output_dir": str(out)}
    for path in sorted(root.glob("*.ipynb")):
        nb = json.loads(path.read_text(encoding="utf-8"))
        cells = [c for c in nb["cells"] if "parameters" in c.get("metadata", {}).get("tags", [])]
        source = "".join(cells[0]["source"]) if cells else ""
        if not re.search(r"^output_dir\s*=", source, re.MULTILINE):
            raise ValueError(f"{path.name}: need a 'parameters' cell that assigns output_dir, got {source!r}")
        cells[0]["source"] = set_parameters(source, values)
        path.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        # keep the jupytext pair in sync: JupyterLab refuses a notebook newer than a differing twin
        path.with_suffix(".py").write_text(twin_text(path), encoding="utf-8")
    return root, out


def jupyter_env(tmp: Path) -> dict[str, str]:
    """The server's environment: the caller's, with Jupyter's per-user folders moved
    into ``tmp`` and the notification override written as a user setting there."""
    dirs = {
        "JUPYTER_CONFIG_DIR": tmp / "jupyter" / "config",
        "JUPYTER_DATA_DIR": tmp / "jupyter" / "data",
        "JUPYTER_RUNTIME_DIR": tmp / "jupyter" / "runtime",
        "JUPYTERLAB_SETTINGS_DIR": tmp / "jupyter" / "lab-settings",
        "JUPYTERLAB_WORKSPACES_DIR": tmp / "jupyter" / "lab-workspaces",
        "IPYTHONDIR": tmp / "jupyter" / "ipython",
    }
    for d in dirs.values():
        d.mkdir(parents=True, exist_ok=True)
    package, plugin = NOTIFICATION_PLUGIN.split(":")
    settings = dirs["JUPYTERLAB_SETTINGS_DIR"] / package / f"{plugin}.jupyterlab-settings"
    settings.parent.mkdir(parents=True, exist_ok=True)
    settings.write_text(json.dumps(NOTIFICATION_SETTINGS), encoding="utf-8")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}  # headless, as here
    env.update({k: str(v) for k, v in dirs.items()})
    env.update(MPLBACKEND="Agg", PYTHONHASHSEED="0")
    return env


@dataclass
class LabServer:
    """A running ``jupyter lab``: its process, address and log file."""

    process: subprocess.Popen[bytes]
    """The server process (its PID is what ``stop`` kills)."""
    port: int
    """TCP port on 127.0.0.1."""
    token: str
    """The access token."""
    log: Path
    """The server's stdout and stderr."""

    @property
    def url(self) -> str:
        """``http://127.0.0.1:<port>``."""
        return f"http://127.0.0.1:{self.port}"

    def notebook_url(self, name: str) -> str:
        """Lab URL opening ``<name>.ipynb`` of the server's root, with the token."""
        return f"{self.url}/lab/tree/{name}.ipynb?token={self.token}&reset"

    def log_tail(self, n: int = 40) -> str:
        """The last ``n`` lines of the server log."""
        return "\n".join(self.log.read_text(errors="replace").splitlines()[-n:])

    def api(self, path: str, method: str = "GET", timeout: float = 5.0) -> int:
        """HTTP status of ``method`` on ``/api/<path>`` (0 when the server does not answer)."""
        req = urllib.request.Request(
            f"{self.url}/api/{path}", method=method, headers={"Authorization": f"token {self.token}"}
        )
        try:
            with urllib.request.urlopen(req, timeout=timeout) as resp:
                return int(resp.status)
        except urllib.error.HTTPError as e:
            return int(e.code)
        except OSError:
            return 0

    def wait_ready(self, timeout: float) -> None:
        """Block until ``/api/status`` answers 200; ``RuntimeError`` (with the log) if the
        server exits or ``timeout`` seconds pass first."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"jupyter lab exited with {self.process.returncode}:\n{self.log_tail()}")
            if self.api("status") == 200:
                return
            time.sleep(0.25)
        raise RuntimeError(f"jupyter lab did not answer within {timeout} s:\n{self.log_tail()}")

    def stop(self, timeout: float = 15.0) -> None:
        """Shut the server and its kernels down: ``POST /api/shutdown``, then SIGTERM and
        SIGKILL by PID for the server and every process it started that is still alive."""
        try:
            children = psutil.Process(self.process.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            children = []
        if self.process.poll() is None:
            self.api("shutdown", method="POST")
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.terminate()
                try:
                    self.process.wait(5)
                except subprocess.TimeoutExpired:
                    self.process.kill()
                    self.process.wait(5)
        _, alive = psutil.wait_procs(children, timeout=5)
        for child in alive:
            child.kill()
        psutil.wait_procs(alive, timeout=5)


def start_lab(root: Path, tmp: Path, timeout: float = 60.0) -> LabServer:
    """Start JupyterLab serving ``root`` the way ``make lab`` does (``tools/lab.py``), with
    ``--expose-app`` so a test can reach ``window.jupyterapp``, and wait until it answers.
    The caller must ``stop()`` it."""
    port, token, log = free_port(), secrets.token_hex(16), tmp / "jupyter-lab.log"
    cmd = [
        sys.executable,
        str(LAB),
        "--root-dir",
        str(root),
        "--port",
        str(port),
        "--token",
        token,
        "--expose-app",
        "--",
        "--ServerApp.terminals_enabled=False",
    ]
    with open(log, "wb") as f:
        process = subprocess.Popen(
            cmd, cwd=root, env=jupyter_env(tmp), stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
        )
    server = LabServer(process, port, token, log)
    try:
        server.wait_ready(timeout)
    except BaseException:
        server.stop()
        raise
    return server
