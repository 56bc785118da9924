# The session-affine gRPC proxy (nginx) in front of the server pods: robots connect to the
# tacforcing-proxy Service, and every call of a session reaches the pod that holds it (the client
# sends x-session-id; nginx hashes it consistently). Any number of proxy pods route alike: the hash
# ring depends only on the upstream addresses. Its config is the ConfigMap tacforcing-proxy.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: tacforcing-proxy
  labels:
    app.kubernetes.io/name: tacforcing-proxy
    app.kubernetes.io/component: proxy
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: tacforcing-proxy
  template:
    metadata:
      labels:
        app.kubernetes.io/name: tacforcing-proxy
        app.kubernetes.io/component: proxy
    spec:
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 101  # the nginx user of the unprivileged image
        runAsGroup: 101
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: nginx
          image: nginxinc/nginx-unprivileged:1.28-alpine  # >= 1.27.3: `server ... resolve`
          imagePullPolicy: IfNotPresent
          args: ["nginx", "-g", "daemon off;", "-c", "/etc/tacforcing-proxy/nginx.conf"]
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
          resources:
            requests:
              cpu: 250m
              memory: 64Mi
            limits:
              memory: 256Mi
          readinessProbe:
            tcpSocket:
              port: grpc
            periodSeconds: 5
          livenessProbe:
            tcpSocket:
              port: grpc
            periodSeconds: 10
            failureThreshold: 3
          lifecycle:
            preStop:
              exec:
                command: ["sleep", "5"]  # leave the Service's endpoints before nginx stops
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/tacforcing-proxy
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: config
          configMap:
            name: tacforcing-proxy
        - name: tmp
          emptyDir: {}
