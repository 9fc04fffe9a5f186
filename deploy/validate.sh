#!/usr/bin/env bash
# Validates the deployment files against their schemas: the Kubernetes manifests with
# kubernetes-validate (the API's OpenAPI schemas, strict: unknown fields are errors), the
# compose file with check-jsonschema and the Compose Specification's schema.
set -euo pipefail
cd "$(dirname "$0")"
# Run as modules, so no console-script shim (pyenv) has to be on PATH.
if ! python3 -c "import kubernetes_validate, check_jsonschema" 2>/dev/null; then
  python3 -m pip install --quiet --disable-pip-version-check \
    kubernetes-validate==1.37.0 check-jsonschema==0.40.0
fi
python3 -m kubernetes_validate --strict --kubernetes-version 1.30.0 k8s/*.yaml
python3 -m check_jsonschema --builtin-schema vendor.compose-spec docker-compose.yml
echo "deploy/: manifests and compose file valid"
