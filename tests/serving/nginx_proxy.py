"""A real nginx in front of test replicas, from the shipped ``deploy/nginx/tacforcing-grpc.conf``.

The shipped file is rendered for the test: its upstream's ``server`` lines become the replicas'
loopback addresses, its ``listen`` a free loopback port, and pid, logs and temp files go to a
temporary folder; every routing directive is the shipped one. Stopped by its PID.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

CONF = Path(__file__).resolve().parents[2] / "deploy" / "nginx" / "tacforcing-grpc.conf"
INSTALL_HINT = (
    "nginx is not installed (Debian: apt-get install -y nginx; `deploy/quickstart.sh test` does it)"
)


def nginx_binary() -> str | None:
    found = shutil.which("nginx")
    return found or next(
        (p for p in ("/usr/sbin/nginx", "/usr/local/sbin/nginx") if os.access(p, os.X_OK)), None
    )


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def render(replicas: list[str], port: int, folder: Path) -> str:
    """The shipped config, pointed at ``replicas`` and listening on 127.0.0.1:``port``."""
    text = CONF.read_text()
    servers = "\n".join(f"        server {a} max_fails=1 fail_timeout=5s;" for a in replicas)
    text, n_up = re.subn(r"(?m)^(\s*server \S+ max_fails.*\n)+", servers + "\n", text)
    text, n_listen = re.subn(r"(?m)^(\s*)listen \d+ http2;", rf"\1listen 127.0.0.1:{port} http2;", text)
    text, n_pid = re.subn(r"(?m)^pid .*;", f"pid {folder / 'nginx.pid'};\ndaemon off;", text)
    text, n_log = re.subn(r"(?m)^error_log .*;", f"error_log {folder / 'error.log'} info;", text)
    temps = "".join(
        f"    {kind}_temp_path {folder / kind};\n"
        for kind in ("client_body", "proxy", "fastcgi", "uwsgi", "scgi")
    )
    text, n_http = re.subn(r"(?m)^http \{\n", "http {\n" + temps, text)
    if (n_up, n_listen, n_pid, n_log, n_http) != (1, 1, 1, 1, 1):
        raise AssertionError(f"{CONF} no longer has the lines this test rewrites")
    return text


class NginxProxy:
    """``with NginxProxy(binary, folder, replicas) as proxy:`` — ``proxy.address`` is host:port."""

    def __init__(self, binary: str, folder: Path, replicas: list[str]) -> None:
        self.binary, self.folder, self.replicas = binary, folder, replicas
        self.process: subprocess.Popen | None = None
        self.address = ""

    def __enter__(self) -> NginxProxy:
        port = free_port()
        conf = self.folder / "nginx.conf"
        conf.write_text(render(self.replicas, port, self.folder))
        self.process = subprocess.Popen(
            [self.binary, "-p", str(self.folder), "-c", str(conf)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        self.address = f"127.0.0.1:{port}"
        self._wait_listening(port)
        return self

    def _wait_listening(self, port: int, timeout_s: float = 20.0) -> None:
        ends = time.monotonic() + timeout_s
        while time.monotonic() < ends:
            if self.process is not None and self.process.poll() is not None:
                raise RuntimeError(f"nginx exited: {self.log()}")
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
                return
            except OSError:
                time.sleep(0.05)
        raise RuntimeError(f"nginx did not listen on {port} within {timeout_s} s: {self.log()}")

    def log(self) -> str:
        path = self.folder / "error.log"
        return path.read_text()[-2000:] if path.exists() else ""

    def __exit__(self, *exc: object) -> None:
        if self.process is None or self.process.poll() is not None:
            return
        self.process.send_signal(signal.SIGTERM)  # fast shutdown: long-lived streams are not waited for
        try:
            self.process.wait(10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(10)
        finally:
            if self.process.stderr is not None:
                self.process.stderr.close()
