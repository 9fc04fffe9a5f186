# The bearer token every gRPC call carries, and the TLS files (PEM). Replace the values, or
# create it from files:
#   kubectl create secret generic vms-secret --from-file=token --from-file=tls.crt \
#     --from-file=tls.key --from-file=ca.crt
# To turn TLS on, add tls_cert/tls_key/tls_ca = "/etc/vms/secret/…" to the TOML configs, use
# https:// for the coordinator and tls/ for the router endpoints.
apiVersion: v1
kind: Secret
metadata:
  name: vms-secret
  labels:
    app.kubernetes.io/part-of: vms
type: Opaque
stringData:
  token: "change-me"
  tls.crt: ""
  tls.key: ""
  ca.crt: ""
