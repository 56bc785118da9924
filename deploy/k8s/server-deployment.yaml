# The policy server: one GPU per pod. Sessions live in one pod's memory, so the Service below keeps
# a robot on the pod it started on (ClientIP affinity); a robot whose pod goes away opens a new
# session elsewhere (the client does that on NOT_FOUND / UNAVAILABLE).
#
# Shutdown, in order: preStop sleeps PRESTOP_S while Kubernetes takes the pod out of the Service's
# endpoints; SIGTERM then starts the server's own drain (health NOT_SERVING, new sessions refused
# for --drain-seconds), then in-flight calls get --grace-s. terminationGracePeriodSeconds covers
# all three plus a margin: 5 + 5 + 10 + 5 = 25 (tests/deploy/test_k8s.py checks the sum).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: tacforcing-server
  labels:
    app.kubernetes.io/name: tacforcing-server
    app.kubernetes.io/component: policy-server
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: tacforcing-server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: tacforcing-server
        app.kubernetes.io/component: policy-server
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 25
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: server
          image: tacforcing-server:latest  # built from deploy/Dockerfile; push it to your registry
          imagePullPolicy: IfNotPresent
          # The image's entry point is `tacforcing serve --host 0.0.0.0 --device cuda --metrics-port 9464`.
          # No --checkpoint: the shipped demo checkpoint; mount yours and add --checkpoint /models/current.
          args: ["--drain-seconds", "5", "--grace-s", "10", "--log-format", "json"]
          env:
            - name: TACFORCING_TOKEN
              valueFrom:
                secretKeyRef:
                  name: tacforcing-token
                  key: token
                  optional: true
            - name: XDG_CACHE_HOME
              value: /tmp/cache
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: zmq
              containerPort: 5555
              protocol: TCP
            - name: metrics
              containerPort: 9464
              protocol: TCP
          resources:
            requests:
              cpu: "2"
              memory: 4Gi
              nvidia.com/gpu: "1"
            limits:
              memory: 8Gi
              nvidia.com/gpu: "1"
          # The kubelet's gRPC probe (grpc.health.v1, plaintext): SERVING once the model is loaded,
          # NOT_SERVING while draining. With --tls-cert use an exec probe: ["tacforcing-health"].
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            failureThreshold: 60
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            failureThreshold: 1
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          lifecycle:
            preStop:
              exec:
                command: ["sleep", "5"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir: {}
