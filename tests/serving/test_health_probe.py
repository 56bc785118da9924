"""`tacforcing-health` (the container HEALTHCHECK): follows the port and TLS it is told, by env or flag."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from tacforcing.server.serving.grpc_service import GrpcOptions
from tacforcing.server.serving.health_probe import ProbeOptions, main, probe


def _port(app) -> int:
    return int(app.address("grpc").rsplit(":", 1)[1])


def test_probe_reads_port_from_env_and_sees_drain(make_app, monkeypatch, capsys):
    app = make_app(zmq=None)
    monkeypatch.setenv("TACFORCING_GRPC_PORT", str(_port(app)))
    assert ProbeOptions().port == _port(app)
    assert main([]) == 0 and capsys.readouterr().out.strip() == "SERVING"
    app.drain()
    assert main([]) == 1


def test_probe_fails_when_nothing_listens(make_app):
    app = make_app(zmq=None)
    port = _port(app)
    app.drain()
    assert probe(ProbeOptions(port=port, timeout_s=1.0)).startswith("UNREACHABLE")


@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")
def test_probe_speaks_tls_when_given_a_ca(make_app, tmp_path, monkeypatch):
    subprocess.run(
        ["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "server.key", "-out"]
        + [
            "server.pem",
            "-days",
            "1",
            "-subj",
            "/CN=policy.example",
            "-addext",
            "subjectAltName=DNS:policy.example",
        ],
        cwd=tmp_path,
        check=True,
        capture_output=True,
    )
    grpc = GrpcOptions(port=0, tls_cert=tmp_path / "server.pem", tls_key=tmp_path / "server.key")
    app = make_app(grpc=grpc, zmq=None)
    assert probe(ProbeOptions(port=_port(app), timeout_s=2.0)) != "SERVING"  # plaintext to a TLS port
    monkeypatch.setenv("TACFORCING_GRPC_PORT", str(_port(app)))
    monkeypatch.setenv("TACFORCING_TLS_CA", str(tmp_path / "server.pem"))
    monkeypatch.setenv("TACFORCING_TLS_SERVER_NAME", "policy.example")
    assert main([]) == 0


def test_console_script_is_installed():
    assert shutil.which("tacforcing-health") or pytest.skip("package not installed with its scripts")
    out = subprocess.run(["tacforcing-health", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "--tls-ca" in out.stdout
