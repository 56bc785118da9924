# TacForcing policy server on an NVIDIA GPU (target "server", the default) and a simulated robot
# client (target "robot"). Build from the repository root:
#   docker build -f deploy/Dockerfile -t tacforcing-server .
#   docker build -f deploy/Dockerfile --target robot -t tacforcing-robot .
#   docker run --gpus all -p 50051:50051 -p 5555:5555 -v /srv/ckpt:/models:ro tacforcing-server
# The base image only provides the driver hookup: torch's wheel brings its own CUDA runtime.
FROM nvidia/cuda:12.8.1-base-ubuntu24.04 AS base

ENV DEBIAN_FRONTEND=noninteractive \
    PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    VIRTUAL_ENV=/opt/venv \
    PATH=/opt/venv/bin:$PATH

RUN apt-get update \
 && apt-get install -y --no-install-recommends python3 python3-venv ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && python3 -m venv /opt/venv

# torch first, pinned (its CUDA wheels bundle the CUDA runtime), so code edits do not reinstall it.
RUN pip install torch==2.13.0

WORKDIR /src
COPY pyproject.toml README.md ./
COPY client ./client
COPY server ./server
COPY sim_robot ./sim_robot
COPY protos ./protos

RUN useradd --system --uid 10001 --create-home --home-dir /home/tacforcing tacforcing \
 && mkdir -p /models && chown tacforcing /models

# ---------------------------------------------------------------- simulated robot (MuJoCo, EGL)
FROM base AS robot
RUN apt-get update \
 && apt-get install -y --no-install-recommends libegl1 libgl1 libopengl0 libglib2.0-0 \
 && rm -rf /var/lib/apt/lists/*
RUN pip install "/src[sim]" && rm -rf /src
ENV MUJOCO_GL=egl
USER tacforcing
WORKDIR /home/tacforcing
ENTRYPOINT ["tacforcing"]
CMD ["run", "--task", "lift_can", "--server", "server:50051", "--transport", "grpc"]

# ---------------------------------------------------------------- policy server (last = default target)
FROM base AS server
RUN pip install "/src[server]" && rm -rf /src
USER tacforcing
WORKDIR /home/tacforcing

EXPOSE 50051 5555

# gRPC health (grpc.health.v1), no token needed; NOT_SERVING while draining fails the check.
HEALTHCHECK --interval=15s --timeout=5s --start-period=60s --retries=3 CMD \
  python -c "import grpc, sys; from grpc_health.v1 import health_pb2 as h, health_pb2_grpc as g; \
s = g.HealthStub(grpc.insecure_channel('127.0.0.1:50051')).Check(h.HealthCheckRequest(), timeout=4); \
sys.exit(0 if s.status == h.HealthCheckResponse.SERVING else 1)"

# SIGTERM drains (health NOT_SERVING, finish in-flight calls); give it time: docker stop -t 30.
STOPSIGNAL SIGTERM
ENTRYPOINT ["tacforcing", "serve", "--host", "0.0.0.0", "--device", "cuda"]
# No CMD arguments: the shipped demo checkpoint. Your own: docker run ... tacforcing-server --checkpoint /models/current
CMD []
