"""deploy/k8s/: every manifest parses and validates against the Kubernetes schemas; the server's
probes, ports, user, GPU request and shutdown timing agree with what the server does; the proxy's
nginx.conf routes like the shipped deploy/nginx/ file and passes ``nginx -t``."""

from __future__ import annotations

import re
import subprocess
from collections import Counter

import pytest

from tacforcing.client.options import default_of
from tacforcing.server.serving.options import AppOptions, GrpcOptions
from tests.deploy.helpers import DEPLOY, runs_help
from tests.serving.nginx_proxy import CONF, INSTALL_HINT, nginx_binary

yaml = pytest.importorskip("yaml")
MANIFESTS = sorted((DEPLOY / "k8s").glob("*.yaml"))


def documents() -> list[dict]:
    return [d for path in MANIFESTS for d in yaml.safe_load_all(path.read_text()) if d]


def of_kind(kind: str, name: str = "tacforcing-server") -> dict:
    (found,) = [d for d in documents() if d["kind"] == kind and d["metadata"]["name"] == name]
    return found


def flag_value(args: list[str], flag: str, default: float) -> float:
    return float(args[args.index(flag) + 1]) if flag in args else default


def test_manifests_are_yaml_with_the_expected_objects():
    assert MANIFESTS
    kinds = Counter(d["kind"] for d in documents())
    # server + proxy Deployments; the server's Service, its headless one and the proxy's; one of each else
    assert kinds == {"Deployment": 2, "Service": 3, "PodDisruptionBudget": 1, "ConfigMap": 1}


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


def proxy_conf() -> str:
    return of_kind("ConfigMap", "tacforcing-proxy")["data"]["nginx.conf"]


def _directives(text: str) -> set[str]:
    """The conf's directive lines, whitespace normalised, without the upstream's server lines."""
    lines = {" ".join(line.split()) for line in text.splitlines()}
    return {x for x in lines if x and not x.startswith("#") and not re.match(r"server \S+:\d+", x)}


def test_the_proxy_routes_like_the_shipped_nginx_config():
    shipped, deployed = _directives(CONF.read_text()), _directives(proxy_conf())
    routing = {x for x in shipped if x.startswith(("hash ", "grpc_", "client_", "keepalive", "listen"))}
    assert "hash $http_x_session_id consistent;" in routing and routing <= deployed
    # the pods by their DNS name, re-resolved while nginx runs (a scaled Deployment needs no restart)
    conf = proxy_conf()
    assert (
        "server tacforcing-server-pods.default.svc.cluster.local:50051 resolve max_fails=1 fail_timeout=5s;"
        in conf
    )
    assert re.search(r"resolver \S+ valid=\d+s", conf) and "zone tacforcing_grpc " in conf
    pods = of_kind("Service", "tacforcing-server-pods")["spec"]
    assert pods["clusterIP"] == "None"  # one address per pod: the hash must see the pods
    assert pods["selector"].items() <= of_kind("Deployment")["spec"]["template"]["metadata"]["labels"].items()


def test_the_proxy_pod_mounts_its_config_and_the_service_selects_it():
    pod = of_kind("Deployment", "tacforcing-proxy")["spec"]["template"]
    (c,) = pod["spec"]["containers"]
    (volume,) = [v for v in pod["spec"]["volumes"] if "configMap" in v]
    assert volume["configMap"]["name"] == "tacforcing-proxy"
    (mount,) = [m for m in c["volumeMounts"] if m["name"] == volume["name"]]
    assert f"{mount['mountPath']}/nginx.conf" in c["args"]
    assert pod["spec"]["securityContext"]["runAsUser"] > 0
    service = of_kind("Service", "tacforcing-proxy")["spec"]
    assert service["selector"].items() <= pod["metadata"]["labels"].items()


def _version(binary: str) -> tuple[int, ...]:
    shown = subprocess.run([binary, "-v"], capture_output=True, text=True, timeout=30).stderr
    found = re.search(r"nginx/(\d+)\.(\d+)\.(\d+)", shown)
    return tuple(int(x) for x in found.groups()) if found else (0,)


def test_the_proxy_config_passes_nginx_t(tmp_path):
    binary = nginx_binary()
    if binary is None:
        pytest.skip(INSTALL_HINT)
    # The pods' Service name resolves only in the cluster: loopback stands in for it here.
    text = proxy_conf().replace("tacforcing-server-pods.default.svc.cluster.local:", "127.0.0.1:")
    text = text.replace("/tmp/", f"{tmp_path}/").replace(
        "kube-dns.kube-system.svc.cluster.local", "127.0.0.1"
    )
    if _version(binary) < (
        1,
        27,
        3,
    ):  # `resolve` is newer than this nginx (Debian's 1.22): the rest is checked
        text = text.replace(" resolve ", " ")
    conf = tmp_path / "nginx.conf"
    conf.write_text(text)
    done = subprocess.run(
        [binary, "-t", "-p", str(tmp_path), "-c", str(conf)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
