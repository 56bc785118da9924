# The policy server on a GPU plus one simulated robot that drives it.
#   docker compose -f deploy/compose.yaml up --build
# By default the server serves the demo checkpoint shipped in the package; to serve your own:
#   SERVER_ARGS="--checkpoint /models/current" CHECKPOINTS=/srv/ckpt docker compose -f deploy/compose.yaml up --build
name: tacforcing

services:
  server:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
      target: server
    image: tacforcing-server:latest
    command: ${SERVER_ARGS:---max-sessions 64}  # no --checkpoint: the shipped demo checkpoint
    environment:
      TACFORCING_TOKEN: ${TACFORCING_TOKEN:-}
      TACFORCING_GRPC_PORT: "50051"  # read by the image's HEALTHCHECK (tacforcing-health)
    volumes:
      - ${CHECKPOINTS:-./checkpoints}:/models:ro
    ports:
      - "127.0.0.1:50051:50051"
      - "127.0.0.1:5555:5555"
      - "127.0.0.1:9464:9464"  # Prometheus /metrics (the image runs serve --metrics-port 9464)
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]
    stop_signal: SIGTERM
    stop_grace_period: 30s
    restart: unless-stopped

  robot:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
      target: robot
    image: tacforcing-robot:latest
    depends_on:
      server:
        condition: service_healthy  # the image's HEALTHCHECK (gRPC health) says SERVING
    command: ["run", "--task", "lift_can", "--server", "server:50051", "--transport", "grpc"]
    environment:
      TACFORCING_TOKEN: ${TACFORCING_TOKEN:-}
    restart: "no"
