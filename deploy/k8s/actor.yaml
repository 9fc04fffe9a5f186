# The actors: stateless, as many as the cluster gives; the autoscaler adds actors while they
# are busy simulating (a job's units beyond the live actors wait for one).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: vms-actor
  labels:
    app.kubernetes.io/name: vms-actor
    app.kubernetes.io/part-of: vms
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: vms-actor
  template:
    metadata:
      labels:
        app.kubernetes.io/name: vms-actor
        app.kubernetes.io/part-of: vms
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9100"
    spec:
      terminationGracePeriodSeconds: 10
      containers:
        - name: actor
          image: vms:latest
          args: ["actor", "--config", "/etc/vms/actor.toml"]
          ports:
            - name: metrics
              containerPort: 9100
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              memory: 4Gi
          volumeMounts:
            - name: config
              mountPath: /etc/vms/actor.toml
              subPath: actor.toml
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
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: vms-actor
  labels:
    app.kubernetes.io/part-of: vms
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: vms-actor
  minReplicas: 2
  maxReplicas: 64
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
