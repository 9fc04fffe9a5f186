# The roles' TOML configs, mounted at /etc/vms.
apiVersion: v1
kind: ConfigMap
metadata:
  name: vms-config
  labels:
    app.kubernetes.io/part-of: vms
data:
  router.toml: |
    listen = ["tcp/0.0.0.0:7447"]
    metrics = "0.0.0.0:9100"
  coordinator.toml: |
    listen = "0.0.0.0:50051"
    db = "/var/lib/vms/data/vms.db"
    artifacts = "/var/lib/vms/data/artifacts"
    lease_ttl_ms = 10000
    metrics = "0.0.0.0:9100"
    token_file = "/etc/vms/secret/token"
  learner.toml: |
    coordinator = "http://vms-coordinator:50051"
    zenoh_connect = ["tcp/vms-router:7447"]
    work_dir = "/var/lib/vms/work"
    metrics = "0.0.0.0:9100"
    token_file = "/etc/vms/secret/token"
  actor.toml: |
    coordinator = "http://vms-coordinator:50051"
    zenoh_connect = ["tcp/vms-router:7447"]
    metrics = "0.0.0.0:9100"
    token_file = "/etc/vms/secret/token"
