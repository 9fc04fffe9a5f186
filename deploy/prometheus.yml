# Prometheus scrape config for the compose deployment: every role serves /metrics on 9100;
# the actors (scaled with --scale actor=N) are found by DNS.
global:
  scrape_interval: 5s
scrape_configs:
  - job_name: vms
    static_configs:
      - targets: ["router:9100", "coordinator:9100", "learner:9100"]
  - job_name: vms-actors
    dns_sd_configs:
      - names: ["actor"]
        type: A
        port: 9100
