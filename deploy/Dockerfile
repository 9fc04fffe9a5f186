# The `vms` binary (every role: router, coordinator, learner, actor, and the client commands)
# in a small runtime image. Build from the repository root:
#   docker build -f deploy/Dockerfile -t vms:latest .
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
# protoc is vendored (protoc-bin-vendored) and SQLite bundled: no system packages needed.
RUN cargo build --release --locked -p vms \
 && install -Dm755 target/release/vms /out/vms

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /var/lib/vms --create-home vms
COPY --from=build /out/vms /usr/local/bin/vms
USER vms
WORKDIR /var/lib/vms
# gRPC coordinator, zenoh router, Prometheus metrics.
EXPOSE 50051 7447 9100
ENTRYPOINT ["vms"]
CMD ["--help"]
