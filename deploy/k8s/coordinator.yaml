# The coordinator: one replica with its SQLite store and artifacts on a persistent volume,
# probed over grpc.health.v1.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: vms-coordinator
  labels:
    app.kubernetes.io/name: vms-coordinator
    app.kubernetes.io/part-of: vms
spec:
  serviceName: vms-coordinator
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: vms-coordinator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: vms-coordinator
        app.kubernetes.io/part-of: vms
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9100"
    spec:
      terminationGracePeriodSeconds: 15
      securityContext:
        fsGroup: 10001
      containers:
        - name: coordinator
          image: vms:latest
          args: ["coordinator", "--config", "/etc/vms/coordinator.toml"]
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9100
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
          livenessProbe:
            grpc:
              port: 50051
            initialDelaySeconds: 5
            periodSeconds: 10
          resources:
            requests:
              cpu: 250m
              memory: 256Mi
          volumeMounts:
            - name: data
              mountPath: /var/lib/vms/data
            - name: config
              mountPath: /etc/vms/coordinator.toml
              subPath: coordinator.toml
            - name: secret
              mountPath: /etc/vms/secret
              readOnly: true
      volumes:
        - name: config
          configMap:
            name: vms-config
        - name: secret
          secret:
            secretName: vms-secret
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 20Gi
---
apiVersion: v1
kind: Service
metadata:
  name: vms-coordinator
  labels:
    app.kubernetes.io/part-of: vms
spec:
  selector:
    app.kubernetes.io/name: vms-coordinator
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
