# Every server pod's own address (a headless Service: one DNS A record per ready pod), for the
# session-affine proxy (proxy-*.yaml), which must hash over the pods themselves, not over one
# virtual IP that would spread a session's calls over all of them.
apiVersion: v1
kind: Service
metadata:
  name: tacforcing-server-pods
  labels:
    app.kubernetes.io/name: tacforcing-server
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: tacforcing-server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
