# Voluntary disruptions (node drains, upgrades) take at most one server pod at a time, so the
# robots of one pod re-open their sessions on the others.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: tacforcing-server
  labels:
    app.kubernetes.io/name: tacforcing-server
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: tacforcing-server
