"""A client aimed at the other transport's port gets a hint, not "Failed parsing HTTP/2"."""

from __future__ import annotations

from tacforcing.client.cli import main
from tests.client.conftest import address


def _hostport(app, transport: str) -> str:
    return address(app, transport).removeprefix("tcp://")


def _one_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def test_grpc_client_on_the_zeromq_port(app, capsys):
    argv = ["run", "--task", "lift_can", "--server", _hostport(app, "zmq"), "--transport", "grpc"]
    assert main([*argv, "--budget", "5"]) != 0
    line = _one_line(capsys)
    assert "does not speak gRPC" in line and "use --transport zmq" in line and "HTTP/2" not in line


def test_zeromq_client_on_the_grpc_port(app, capsys):
    argv = ["run", "--task", "lift_can", "--server", _hostport(app, "grpc"), "--transport", "zmq"]
    assert main([*argv, "--timeout", "0.5", "--budget", "1"]) != 0
    assert "use --transport grpc there" in _one_line(capsys)


def test_grpc_client_on_the_openpi_port(make_app, capsys):
    from tacforcing.server.serving.options import OpenpiOptions

    app = make_app(openpi=OpenpiOptions(port=0))
    port = address(app, "openpi").rsplit(":", 1)[1]
    argv = ["run", "--task", "lift_can", "--server", f"127.0.0.1:{port}", "--transport", "grpc"]
    assert main([*argv, "--budget", "5"]) == 4
    line = _one_line(capsys)  # was "UNAVAILABLE: ... Socket closed", as for a server going down
    assert "answers HTTP/1.1, not gRPC" in line and "--openpi-port" in line
