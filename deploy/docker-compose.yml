# The service on one Docker host (or a swarm): a zenoh router, the coordinator with its store
# on a volume, one learner, N actors, and Prometheus.
#   docker compose -f deploy/docker-compose.yml up --build --scale actor=4
#   docker compose -f deploy/docker-compose.yml run --rm client submit train-teacher \
#       --coordinator http://coordinator:50051 --preset smoke
name: vms
x-vms: &vms
  image: vms:latest
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  restart: unless-stopped
  stop_signal: SIGTERM
  stop_grace_period: 10s
services:
  router:
    <<: *vms
    command: ["router", "--config", "/etc/vms/router.toml"]
    configs:
      - source: router
        target: /etc/vms/router.toml
    ports:
      - "7447:7447"
  coordinator:
    <<: *vms
    command: ["coordinator", "--config", "/etc/vms/coordinator.toml"]
    configs:
      - source: coordinator
        target: /etc/vms/coordinator.toml
    volumes:
      - coordinator-data:/var/lib/vms/data
    ports:
      - "50051:50051"
  learner:
    <<: *vms
    command: ["learner", "--config", "/etc/vms/learner.toml"]
    configs:
      - source: learner
        target: /etc/vms/learner.toml
    depends_on:
      - coordinator
      - router
  actor:
    <<: *vms
    command: ["actor", "--config", "/etc/vms/actor.toml"]
    configs:
      - source: actor
        target: /etc/vms/actor.toml
    depends_on:
      - coordinator
      - router
  client:
    <<: *vms
    restart: "no"
    profiles: ["client"]
    entrypoint: ["vms"]
  prometheus:
    image: prom/prometheus:v2.53.0
    command: ["--config.file=/etc/prometheus/prometheus.yml"]
    configs:
      - source: prometheus
        target: /etc/prometheus/prometheus.yml
    ports:
      - "9090:9090"
volumes:
  coordinator-data: {}
configs:
  router:
    file: ./config/router.toml
  coordinator:
    file: ./config/coordinator.toml
  learner:
    file: ./config/learner.toml
  actor:
    file: ./config/actor.toml
  prometheus:
    file: ./prometheus.yml
