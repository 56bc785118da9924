# The proxy's nginx.conf: deploy/nginx/tacforcing-grpc.conf with the server pods as its upstream
# (tests/deploy/test_k8s.py checks that the routing directives are the shipped file's). The upstream
# names the headless Service tacforcing-server-pods by its cluster DNS name with `resolve`, so nginx
# (>= 1.27.3: the proxy image is 1.28) re-resolves it while running — one upstream server per ready
# pod, refreshed every 10 s — and a scaled or rolled server Deployment needs no proxy restart. The
# name has the namespace in it ("default" below): nginx's resolver uses no search domains, so
# replace it with yours, and kube-dns's name if your cluster's DNS Service is called otherwise.
# A gone pod's sessions fail over to the next pod on the ring, where the robots re-open them.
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

        resolver kube-dns.kube-system.svc.cluster.local valid=10s ipv6=off;

        upstream tacforcing_grpc {
            zone tacforcing_grpc 256k;
            hash $http_x_session_id consistent;
            server tacforcing-server-pods.default.svc.cluster.local:50051 resolve max_fails=1 fail_timeout=5s;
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
