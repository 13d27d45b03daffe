#!/usr/bin/env bash
# `make certs`: a CA, the robot router's certificate and one certificate per identity (each service,
# `operator` for a person's tools, `ros2_robot` for a ROS 2 robot's rmw_zenoh), for Zenoh over mutual
# TLS; the router's access control (app/access.py) knows each by its common name, sge-<identity>.
# Usage: deploy/certs.sh [OUT] (default deploy/tls); the router's names and addresses come from
# SGE_CERT_HOSTS (default "robot.local router localhost 127.0.0.1"): a client must connect to one.
set -euo pipefail
out="${1:-deploy/tls}"
hosts="${SGE_CERT_HOSTS:-robot.local router localhost 127.0.0.1}"
identities="${SGE_CERT_IDENTITIES:-sim_bridge odometry segmentation sampler validator planner supervisor frontier monitor recorder viz ros2_bridge operator ros2_robot}"
days="${SGE_CERT_DAYS:-825}"
mkdir -p "$out"
cd "$out"

san=""
for h in $hosts; do
  if [[ "$h" =~ ^[0-9.]+$ || "$h" == *:* ]]; then san+="IP:$h,"; else san+="DNS:$h,"; fi
done

openssl req -x509 -newkey rsa:2048 -nodes -sha256 -days "$days" -subj "/CN=SGE robot CA" \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
  -keyout ca-key.pem -out ca.pem 2>/dev/null

leaf() {  # name, subject, subjectAltName
  openssl req -newkey rsa:2048 -nodes -sha256 -subj "/CN=$2" -keyout "$1-key.pem" -out "$1.csr" 2>/dev/null
  openssl x509 -req -in "$1.csr" -CA ca.pem -CAkey ca-key.pem -CAcreateserial -days "$days" -sha256 \
    -extfile <(printf 'basicConstraints=CA:FALSE\nkeyUsage=digitalSignature,keyEncipherment\nextendedKeyUsage=serverAuth,clientAuth\nsubjectAltName=%s\n' "$3") \
    -out "$1-cert.pem" 2>/dev/null
  rm -f "$1.csr"
}
leaf router "sge-router" "${san%,}"
for name in $identities; do
  leaf "$name" "sge-$name" "DNS:sge-${name//_/-}"
done
rm -f ca.srl
chmod 600 ./*-key.pem
echo "wrote $(pwd): ca.pem (keep ca-key.pem off the robot), router-cert.pem + router-key.pem, <identity>-cert.pem + <identity>-key.pem for: $identities; router names: $hosts"
