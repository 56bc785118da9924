# gRPC, ZeroMQ and metrics of the server pods. ClientIP affinity keeps a robot on the pod that holds
# its session across reconnects (sessions are not shared between pods).
apiVersion: v1
kind: Service
metadata:
  name: tacforcing-server
  labels:
    app.kubernetes.io/name: tacforcing-server
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: tacforcing-server
  sessionAffinity: ClientIP
  sessionAffinityConfig:
    clientIP:
      timeoutSeconds: 3600
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
    - name: zmq
      port: 5555
      targetPort: zmq
    - name: metrics
      port: 9464
      targetPort: metrics
      appProtocol: http
