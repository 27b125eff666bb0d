"""Start JupyterLab on the notebooks: ``make lab`` runs this, and so does the browser test.

``python tools/lab.py [--root-dir DIR] [--ip IP] [--port N] [--token T] [--expose-app]
[-- extra jupyter options]`` replaces itself with ``jupyter lab`` from this interpreter's
environment, so the process is the server (its PID is what stops it):

- as root (containers, this machine) it adds ``--allow-root``, without which the server
  refuses to start ("Running as root is not recommended");
- without a display (no ``DISPLAY`` or ``WAYLAND_DISPLAY``) it opens no browser and
  prints the address with its token, to open from another machine or a tunnel;
- it never checks for updates or news (the machines here reach no such host).

``lab_command`` builds the command line; ``lab_url`` is the address it prints.
"""

from __future__ import annotations

import argparse
import os
import secrets
import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
JUPYTER = Path(sys.executable).with_name("jupyter")
"""The ``jupyter`` beside the interpreter running this file (the project's venv)."""


def has_display(env: dict[str, str] | os._Environ = os.environ) -> bool:
    """Whether a local browser can be opened (an X11 or Wayland display is set)."""
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def lab_url(ip: str, port: int, token: str) -> str:
    """The address of the Lab UI with its token."""
    return f"http://{ip}:{port}/lab?token={token}"


def lab_command(
    root_dir: str | os.PathLike = NOTEBOOKS,
    *,
    ip: str = "127.0.0.1",
    port: int = 8888,
    token: str,
    expose_app: bool = False,
    open_browser: bool | None = None,
    is_root: bool | None = None,
    extra: Sequence[str] = (),
) -> list[str]:
    """``jupyter lab`` serving ``root_dir`` on ``ip:port`` with ``token``.

    ``open_browser`` None: open one only where there is a display; ``is_root`` None: ask
    the OS (``--allow-root`` is added for root only); ``expose_app`` sets
    ``window.jupyterapp`` in the page, for tests that drive it; ``extra`` is appended.
    """
    if not 1 <= int(port) <= 65535:
        raise ValueError(f"port must be in 1..65535, got {port!r}")
    if not token:
        raise ValueError("token must be a non-empty string (the server is never started without one)")
    root = Path(root_dir)
    if not root.is_dir():
        raise ValueError(f"root_dir {str(root)!r} is not a directory")
    is_root = os.geteuid() == 0 if is_root is None else is_root
    open_browser = has_display() if open_browser is None else open_browser
    cmd = [
        str(JUPYTER),
        "lab",
        f"--ServerApp.root_dir={root.resolve()}",
        "--ip",
        ip,
        "--port",
        str(port),
        "--port-retries",
        "0",
        f"--IdentityProvider.token={token}",
        "--LabApp.check_for_updates_class=jupyterlab.handlers.announcements.NeverCheckForUpdate",
        "--LabApp.news_url=",
    ]
    if not open_browser:
        cmd.append("--no-browser")
    if is_root:
        cmd.append("--allow-root")
    if expose_app:
        cmd.append("--LabApp.expose_app_in_browser=True")
    return cmd + list(extra)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root-dir", default=str(NOTEBOOKS), help="folder to serve (default: notebooks/)")
    parser.add_argument("--ip", default="127.0.0.1", help="address to listen on (default: 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8888, help="TCP port (default: 8888)")
    parser.add_argument("--token", default=None, help="access token (default: a fresh random one)")
    parser.add_argument("--expose-app", action="store_true", help="expose window.jupyterapp (for tests)")
    args, extra = parser.parse_known_args(argv)
    extra = [a for a in extra if a != "--"]
    token = args.token or secrets.token_hex(24)
    try:
        cmd = lab_command(
            args.root_dir, ip=args.ip, port=args.port, token=token, expose_app=args.expose_app, extra=extra
        )
    except ValueError as e:
        parser.error(str(e))
    if not has_display():
        host = "127.0.0.1" if args.ip in ("0.0.0.0", "") else args.ip
        print(f"JupyterLab (no display here, so no browser opened): {lab_url(host, args.port, token)}", flush=True)
    os.execv(cmd[0], cmd)


if __name__ == "__main__":
    main()
