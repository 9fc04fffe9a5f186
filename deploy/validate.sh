#!/usr/bin/env bash
# Validates the deployment files against their schemas: the Kubernetes manifests with
# kubernetes-validate (the API's OpenAPI schemas, strict: unknown fields are errors), the
# compose file with check-jsonschema and the Compose Specification's schema.
set -euo pipefail
cd "$(dirname "$0")"
if ! command -v kubernetes-validate >/dev/null || ! command -v check-jsonschema >/dev/null; then
  python3 -m pip install --quiet --disable-pip-version-check \
    kubernetes-validate==1.37.0 check-jsonschema==0.40.0
fi
kubernetes-validate --strict --kubernetes-version 1.30.0 k8s/*.yaml
check-jsonschema --builtin-schema vendor.compose-spec docker-compose.yml
echo "deploy/: manifests and compose file valid"
