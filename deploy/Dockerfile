# TacForcing policy server on an NVIDIA GPU (target "server", the default) and a simulated robot
# client (target "robot", no torch). Build from the repository root:
#   docker build -f deploy/Dockerfile -t tacforcing-server .
#   docker build -f deploy/Dockerfile --target robot -t tacforcing-robot .
#   docker run --gpus all -p 50051:50051 -p 5555:5555 -v /srv/ckpt:/models:ro tacforcing-server
# The base image only provides the driver hookup: torch's wheel brings its own CUDA runtime.
# apt packages are pinned to the Ubuntu 24.04 release series (security updates within it still apply).
FROM nvidia/cuda:12.8.1-base-ubuntu24.04 AS base

ENV DEBIAN_FRONTEND=noninteractive \
    PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    VIRTUAL_ENV=/opt/venv \
    PATH=/opt/venv/bin:$PATH

RUN apt-get update \
 && apt-get install -y --no-install-recommends "python3=3.12.*" "python3-venv=3.12.*" "ca-certificates=2024*" \
 && rm -rf /var/lib/apt/lists/* \
 && python3 -m venv /opt/venv \
 && groupadd --system --gid 10001 tacforcing \
 && useradd --system --uid 10001 --gid 10001 --create-home --home-dir /home/tacforcing tacforcing \
 && mkdir -p /models && chown 10001:10001 /models

# The sources, in one stage of their own so each target copies them after its slow layers.
FROM scratch AS src
COPY pyproject.toml README.md /src/
COPY client /src/client
COPY server /src/server
COPY sim_robot /src/sim_robot
COPY protos /src/protos

# ---------------------------------------------------------------- simulated robot (MuJoCo, EGL; no torch)
FROM base AS robot
RUN apt-get update \
 && apt-get install -y --no-install-recommends "libegl1=1.7.*" "libgl1=1.7.*" "libopengl0=1.7.*" "libglib2.0-0t64=2.80.*" \
 && rm -rf /var/lib/apt/lists/*
COPY --from=src /src /src
RUN pip install "/src[sim]" && rm -rf /src
ENV MUJOCO_GL=egl
USER 10001:10001
WORKDIR /home/tacforcing
ENTRYPOINT ["tacforcing"]
CMD ["run", "--task", "lift_can", "--server", "server:50051", "--transport", "grpc"]

# ---------------------------------------------------------------- policy server (last = default target)
FROM base AS server
# torch first, pinned (its CUDA wheels bundle the CUDA runtime), so code edits do not reinstall it.
RUN pip install torch==2.13.0
COPY --from=src /src /src
# jpeg: OpenCV (headless) decodes the JPEG camera frames robots may send (--jpeg).
RUN pip install "/src[server,jpeg]" && rm -rf /src
USER 10001:10001
WORKDIR /home/tacforcing

# The health probe reads these too: set them to match the serve flags (-e TACFORCING_GRPC_PORT=...,
# -e TACFORCING_TLS_CA=/certs/ca.pem for a TLS server, see deploy/README.md).
ENV TACFORCING_GRPC_PORT=50051
EXPOSE 50051 5555 9464

# gRPC health (grpc.health.v1), no token needed; NOT_SERVING while draining fails the check.
HEALTHCHECK --interval=15s --timeout=5s --start-period=60s --retries=3 CMD ["tacforcing-health"]

# SIGTERM drains (health NOT_SERVING, finish in-flight calls); give it time: docker stop -t 30.
STOPSIGNAL SIGTERM
ENTRYPOINT ["tacforcing", "serve", "--host", "0.0.0.0", "--device", "cuda", "--metrics-port", "9464"]
# No CMD arguments: the shipped demo checkpoint. Your own: docker run ... tacforcing-server --checkpoint /models/current
CMD []
