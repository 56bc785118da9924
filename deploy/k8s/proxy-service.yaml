# Where gRPC robots connect when there are several server pods: `tacforcing run --server
# tacforcing-proxy:50051`. ZeroMQ robots use the tacforcing-server Service (per-connection affinity).
apiVersion: v1
kind: Service
metadata:
  name: tacforcing-proxy
  labels:
    app.kubernetes.io/name: tacforcing-proxy
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: tacforcing-proxy
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
