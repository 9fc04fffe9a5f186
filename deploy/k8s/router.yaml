# The zenoh router: where the learner and the actors meet.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: vms-router
  labels:
    app.kubernetes.io/name: vms-router
    app.kubernetes.io/part-of: vms
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: vms-router
  template:
    metadata:
      labels:
        app.kubernetes.io/name: vms-router
        app.kubernetes.io/part-of: vms
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9100"
    spec:
      containers:
        - name: router
          image: vms:latest
          args: ["router", "--config", "/etc/vms/router.toml"]
          ports:
            - name: zenoh
              containerPort: 7447
            - name: metrics
              containerPort: 9100
          readinessProbe:
            tcpSocket:
              port: zenoh
          livenessProbe:
            tcpSocket:
              port: zenoh
            periodSeconds: 10
          resources:
            requests:
              cpu: 500m
              memory: 256Mi
          volumeMounts:
            - name: config
              mountPath: /etc/vms
      volumes:
        - name: config
          configMap:
            name: vms-config
---
apiVersion: v1
kind: Service
metadata:
  name: vms-router
  labels:
    app.kubernetes.io/part-of: vms
spec:
  selector:
    app.kubernetes.io/name: vms-router
  ports:
    - name: zenoh
      port: 7447
      targetPort: zenoh
