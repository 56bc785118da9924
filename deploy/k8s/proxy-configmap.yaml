# The proxy's nginx.conf: deploy/nginx/tacforcing-grpc.conf with the server pods as its upstream
# (tests/deploy/test_k8s.py checks that the routing directives are the shipped file's). nginx
# resolves tacforcing-server-pods (the headless Service) when it starts, one upstream server per
# ready pod: after the server Deployment scales or rolls, restart the proxy
# (`kubectl rollout restart deployment/tacforcing-proxy`) so that it hashes over the new pods; until
# then a gone pod's sessions fail over to the next pod on the ring, where the robots re-open them.
apiVersion: v1
kind: ConfigMap
metadata:
  name: tacforcing-proxy
  labels:
    app.kubernetes.io/name: tacforcing-proxy
data:
  nginx.conf: |
    worker_processes 1;
    pid /tmp/nginx.pid;
    error_log stderr warn;

    events {
        worker_connections 4096;
    }

    http {
        access_log off;
        client_body_temp_path /tmp/client_body;
        proxy_temp_path /tmp/proxy;
        fastcgi_temp_path /tmp/fastcgi;
        uwsgi_temp_path /tmp/uwsgi;
        scgi_temp_path /tmp/scgi;

        upstream tacforcing_grpc {
            hash $http_x_session_id consistent;
            server tacforcing-server-pods:50051 max_fails=1 fail_timeout=5s;
            keepalive 32;
        }

        server {
            listen 50051 http2;
            client_max_body_size 0;
            client_body_timeout 300s;
            keepalive_timeout 300s;

            location / {
                grpc_pass grpc://tacforcing_grpc;
                grpc_read_timeout 300s;
                grpc_send_timeout 300s;
                grpc_socket_keepalive on;
                grpc_next_upstream error timeout non_idempotent;
                grpc_next_upstream_tries 2;
            }
        }
    }
