#!/usr/bin/env bash
# Build (and optionally run) the image with podman on a machine that has no Docker
# daemon and reaches no image registry (docs/deployment.md).
#   scripts/container.sh build [TAG]     -> builds TAG (default localhost/flangedyn:test)
# Everything podman writes lives under $FLANGEDYN_PODMAN_DIR (default a temp dir).
set -euo pipefail
cd "$(dirname "$0")/.."
cmd=${1:-build}
tag=${2:-localhost/flangedyn:test}
dir=${FLANGEDYN_PODMAN_DIR:-$(mktemp -d /tmp/flangedyn-podman.XXXXXX)}
mkdir -p "$dir"
conf="$dir/containers.conf"
hn=$(ulimit -Hn)
cat > "$conf" <<CONF
[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"
[containers]
default_ulimits = ["nofile=$hn:$hn", "nproc=32768:32768"]
CONF
export CONTAINERS_CONF="$conf"
pm() { podman --root "$dir/root" --runroot "$dir/runroot" "$@"; }

mirror() {
  # the machine's own Debian mirror, read from its apt sources
  local m
  m=$(grep -hoE '^URIs:\s*\S+' /etc/apt/sources.list.d/*.sources 2>/dev/null | head -1 | awk '{print $2}')
  [ -n "$m" ] || m=$(grep -hoE '^deb\s+\S+' /etc/apt/sources.list 2>/dev/null | head -1 | awk '{print $2}')
  echo "$m"
}

base() {
  if pm image exists localhost/debian:bookworm; then return; fi
  local rootfs="$dir/rootfs"
  debootstrap --variant=minbase bookworm "$rootfs" "$(mirror)" >"$dir/debootstrap.log" 2>&1
  mkdir -p "$rootfs/usr/local/share/ca-certificates"
  cp /etc/ssl/certs/ca-certificates.crt "$rootfs/etc/ssl/certs/ca-certificates.crt" 2>/dev/null || true
  cp /usr/local/share/ca-certificates/* "$rootfs/usr/local/share/ca-certificates/" 2>/dev/null || true
  # pip inside the build uses the host's pip configuration (index, trust)
  [ -f /etc/pip.conf ] && cp /etc/pip.conf "$rootfs/etc/pip.conf"
  tar -C "$rootfs" -c . | pm import - localhost/debian:bookworm >/dev/null
  rm -rf "$rootfs"
}

case "$cmd" in
  build)
    base
    # docker format: the OCI format has no HEALTHCHECK
    pm build --format docker --network host --build-arg BASE=localhost/debian:bookworm -t "$tag" . ;;
  podman)
    shift; pm "$@" ;;
  *) echo "usage: $0 build [TAG] | podman ARGS..." >&2; exit 2 ;;
esac
