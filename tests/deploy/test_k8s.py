"""deploy/k8s/: every manifest parses and validates against the Kubernetes schemas; the server's
probes, ports, user, GPU request and shutdown timing agree with what the server does."""

from __future__ import annotations

import pytest

from tacforcing.client.options import default_of
from tacforcing.server.serving.options import AppOptions, GrpcOptions
from tests.deploy.helpers import DEPLOY, runs_help

yaml = pytest.importorskip("yaml")
MANIFESTS = sorted((DEPLOY / "k8s").glob("*.yaml"))


def documents() -> list[dict]:
    return [d for path in MANIFESTS for d in yaml.safe_load_all(path.read_text()) if d]


def of_kind(kind: str) -> dict:
    (found,) = [d for d in documents() if d["kind"] == kind]
    return found


def flag_value(args: list[str], flag: str, default: float) -> float:
    return float(args[args.index(flag) + 1]) if flag in args else default


def test_manifests_are_yaml_with_the_expected_objects():
    assert MANIFESTS
    assert {d["kind"] for d in documents()} == {"Deployment", "Service", "PodDisruptionBudget"}


@pytest.mark.parametrize("path", MANIFESTS, ids=lambda p: p.name)
def test_manifest_is_valid_kubernetes(path):
    try:
        import kubernetes_validate
    except ImportError:
        pytest.skip(
            "kubernetes-validate is not installed (pip install kubernetes-validate, in the dev extra)"
        )
    version = kubernetes_validate.latest_version()
    for doc in yaml.safe_load_all(path.read_text()):
        kubernetes_validate.validate(doc, version, strict=True)


def server_container() -> dict:
    (container,) = of_kind("Deployment")["spec"]["template"]["spec"]["containers"]
    return container


def test_probes_use_grpc_health_on_the_grpc_port():
    c = server_container()
    grpc_port = {p["name"]: p["containerPort"] for p in c["ports"]}["grpc"]
    assert grpc_port == default_of(GrpcOptions, "port")
    for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
        assert c[probe]["grpc"]["port"] == grpc_port


def test_pod_runs_as_numeric_non_root_user_with_a_gpu_and_metrics_port():
    pod = of_kind("Deployment")["spec"]["template"]["spec"]
    assert pod["securityContext"]["runAsNonRoot"] and pod["securityContext"]["runAsUser"] > 0
    c = server_container()
    assert c["resources"]["requests"]["nvidia.com/gpu"] == c["resources"]["limits"]["nvidia.com/gpu"]
    assert {"cpu", "memory"} <= set(c["resources"]["requests"])
    assert "metrics" in {p["name"] for p in c["ports"]}
    service_ports = {p["name"] for p in of_kind("Service")["spec"]["ports"]}
    assert {"grpc", "zmq", "metrics"} <= service_ports


def test_grace_period_covers_pre_stop_drain_and_in_flight_calls():
    pod = of_kind("Deployment")["spec"]["template"]["spec"]
    c = server_container()
    command = c["lifecycle"]["preStop"]["exec"]["command"]
    assert command[0] == "sleep"
    drain = flag_value(c["args"], "--drain-seconds", AppOptions.drain_s)
    grace = flag_value(c["args"], "--grace-s", AppOptions.grace_s)
    needed = float(command[1]) + drain + grace
    assert needed <= pod["terminationGracePeriodSeconds"] <= needed + 10
    liveness = c["livenessProbe"]  # a draining pod is NOT_SERVING: liveness must outlast the drain
    assert liveness["periodSeconds"] * liveness["failureThreshold"] > drain


def test_service_and_budget_select_the_server_pods():
    labels = of_kind("Deployment")["spec"]["template"]["metadata"]["labels"]
    for selector in (
        of_kind("Service")["spec"]["selector"],
        of_kind("PodDisruptionBudget")["spec"]["selector"]["matchLabels"],
    ):
        assert selector.items() <= labels.items()


def test_server_args_are_serve_flags():
    shown = runs_help(["tacforcing", "serve"])
    assert all(f in shown for f in server_container()["args"] if f.startswith("--"))
