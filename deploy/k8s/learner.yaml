# The learner: one replica (a job has one learner unit); it resumes from the job's last
# checkpoint in the coordinator's artifact store when it is rescheduled.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: vms-learner
  labels:
    app.kubernetes.io/name: vms-learner
    app.kubernetes.io/part-of: vms
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: vms-learner
  template:
    metadata:
      labels:
        app.kubernetes.io/name: vms-learner
        app.kubernetes.io/part-of: vms
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9100"
    spec:
      terminationGracePeriodSeconds: 30
      containers:
        - name: learner
          image: vms:latest
          args: ["learner", "--config", "/etc/vms/learner.toml"]
          ports:
            - name: metrics
              containerPort: 9100
          resources:
            requests:
              cpu: "4"
              memory: 8Gi
          volumeMounts:
            - name: work
              mountPath: /var/lib/vms/work
            - name: config
              mountPath: /etc/vms/learner.toml
              subPath: learner.toml
            - name: secret
              mountPath: /etc/vms/secret
              readOnly: true
      volumes:
        - name: work
          emptyDir: {}
        - name: config
          configMap:
            name: vms-config
        - name: secret
          secret:
            secretName: vms-secret
