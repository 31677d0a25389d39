#!/usr/bin/env bash
# Make the TLS certificates of a closed Dask cluster in DIR:
#   ca.pem            the authority that signs them (ca.key stays with you)
#   node.pem node.key the certificate and key scheduler, workers, service and tilt bench present
# Copy DIR (without ca.key) to every machine of the cluster and point TILT_DASK_SECURITY at it.
set -euo pipefail
dir=${1:?usage: docker/dask-certs.sh DIR [DAYS]}
days=${2:-825}
mkdir -p "$dir"
cd "$dir"
umask 077
openssl req -x509 -newkey rsa:2048 -nodes -days "$days" -subj "/CN=tilt cluster authority" \
    -keyout ca.key -out ca.pem 2>/dev/null
openssl req -newkey rsa:2048 -nodes -subj "/CN=tilt cluster node" -keyout node.key -out node.csr 2>/dev/null
openssl x509 -req -in node.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days "$days" -out node.pem 2>/dev/null
rm -f node.csr ca.srl
chmod 644 ca.pem node.pem
echo "wrote $dir/ca.pem, node.pem, node.key (and ca.key: keep it off the cluster)"
