#!/usr/bin/env bash
# K dashboard servers behind nginx, sticky per browser (scripts/nginx.conf.template).
#
#   scripts/cluster.sh start K PORT   K servers (flangedyn serve, one process each) on
#                                      127.0.0.1:PORT+1..PORT+K, nginx on PORT;
#                                      the dashboard at http://HOST:PORT/dashboard
#   scripts/cluster.sh proxy PORT HOST:PORT...   only nginx, in front of servers
#                                      running elsewhere (other machines)
#   scripts/cluster.sh status          each server's /liveness and the proxy's
#   scripts/cluster.sh stop            stops what start/proxy started (by pid)
#
# Environment:
#   FLANGEDYN_CLUSTER_DIR   run directory: pids, logs, nginx prefix (default
#                           ${TMPDIR:-/tmp}/flangedyn-cluster-$UID)
#   FLANGEDYN_LISTEN        nginx's listen address (default 127.0.0.1; 0.0.0.0 for all)
#   FLANGEDYN_PUBLIC_ORIGIN host[:port],... the browsers' address of the proxy when it
#                           is not 127.0.0.1:PORT / localhost:PORT (allowed websocket origins)
#   FLANGEDYN_STICKY        cookie (default) or ip (ip_hash); see the template
#   FLANGEDYN_NGINX_WORKERS nginx worker processes (default 1)
#   FLANGEDYN_START_TIMEOUT s to wait for each server's /liveness (default 300: a
#                           first start compiles the kernels)
#   PYTHON                  the interpreter (default .venv/bin/python, else python3)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
RUN=${FLANGEDYN_CLUSTER_DIR:-${TMPDIR:-/tmp}/flangedyn-cluster-$(id -u)}
if [ -z "${PYTHON:-}" ]; then
  if [ -x .venv/bin/python ]; then PYTHON=$ROOT/.venv/bin/python; else PYTHON=python3; fi
fi

die() { echo "cluster.sh: $*" >&2; exit 1; }

alive() {  # pid file, expected word in the command line
  local pid
  [ -f "$1" ] || return 1
  pid=$(cat "$1")
  [ -n "$pid" ] && [ -r "/proc/$pid/cmdline" ] && tr '\0' ' ' <"/proc/$pid/cmdline" | grep -q -- "$2"
}

http_ok() {  # url, timeout s: until it answers 200
  "$PYTHON" - "$1" "$2" <<'PY'
import sys, time, urllib.request
url, end = sys.argv[1], time.monotonic() + float(sys.argv[2])
while True:
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            if r.status == 200:
                sys.exit(0)
    except OSError:
        pass
    if time.monotonic() > end:
        sys.exit(1)
    time.sleep(0.2)
PY
}

port_free() {
  "$PYTHON" -c "import socket,sys; s=socket.socket(); s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1); s.bind(('127.0.0.1', int(sys.argv[1])))" "$1" 2>/dev/null
}

need_nginx() {
  NGINX=$(command -v nginx || true)
  [ -n "$NGINX" ] || NGINX=$( [ -x /usr/sbin/nginx ] && echo /usr/sbin/nginx || true)
  if [ -z "$NGINX" ]; then
    echo "cluster.sh: nginx is not installed; installing Debian's package" >&2
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
      export DEBIAN_FRONTEND=noninteractive
      apt-get install -y -qq nginx >/dev/null 2>&1 \
        || { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq nginx >/dev/null 2>&1; } || true
    fi
    NGINX=$(command -v nginx || true)
    [ -n "$NGINX" ] || NGINX=$( [ -x /usr/sbin/nginx ] && echo /usr/sbin/nginx || true)
    [ -n "$NGINX" ] || die "nginx is not installed and 'apt-get install -y nginx' failed (needs root and a Debian package mirror)"
  fi
}

cmd_stop() {
  [ -d "$RUN" ] || { echo "cluster.sh: nothing running ($RUN absent)"; return 0; }
  # TERM to every process we started (by its pid, checked against its command
  # line), nginx first; then wait for all of them at once, KILL what is left after 15 s
  local f w pids=() pid i
  for f in "$RUN/nginx.pid" "$RUN"/server-*.pid; do
    [ -e "$f" ] || continue
    case "$f" in *nginx.pid) w=nginx ;; *) w=panel ;; esac
    if alive "$f" "$w"; then
      pid=$(cat "$f")
      kill -TERM "$pid" 2>/dev/null && pids+=("$pid")
    fi
  done
  for i in $(seq 150); do
    local left=()
    for pid in ${pids[@]+"${pids[@]}"}; do kill -0 "$pid" 2>/dev/null && left+=("$pid"); done
    pids=(${left[@]+"${left[@]}"})
    [ ${#pids[@]} -eq 0 ] && break
    sleep 0.1
  done
  for pid in ${pids[@]+"${pids[@]}"}; do kill -KILL "$pid" 2>/dev/null || true; done
  rm -f "$RUN/nginx.pid" "$RUN"/server-*.pid
  echo "cluster.sh: stopped (logs in $RUN/logs)"
}

start_nginx() {  # port, backend host:port...
  local port=$1; shift
  need_nginx
  local listen=${FLANGEDYN_LISTEN:-127.0.0.1}:$port
  local sticky=${FLANGEDYN_STICKY:-cookie}
  local servers="" per="" routes="" names="" balance="" i=0 b o
  case "$sticky" in
    cookie) balance="" ;;
    ip) balance="ip_hash;" ;;
    *) die "FLANGEDYN_STICKY must be cookie or ip, got '$sticky'" ;;
  esac
  for b in "$@"; do
    i=$((i + 1))
    servers+="        server $b max_fails=1 fail_timeout=5s;"$'\n'
    if [ "$sticky" = cookie ]; then
      per+="    upstream fd_b$i {"$'\n'"        zone fd_b$i 64k;"$'\n'
      per+="        server $b max_fails=1 fail_timeout=5s;"$'\n'
      for o in "$@"; do
        [ "$o" = "$b" ] || per+="        server $o backup;"$'\n'
      done
      per+="        keepalive 8;"$'\n'"    }"$'\n'
      routes+="        b$i fd_b$i;"$'\n'
      names+="        \"~(^|[ ,])${b//./\\.}\$\" b$i;"$'\n'
    fi
  done
  local user=""
  [ "$(id -u)" = 0 ] && user="user nobody nogroup;"
  mkdir -p "$RUN/nginx/tmp" "$RUN/logs"
  # the workers (nobody when started as root) create their temp files under here
  chmod 755 "$RUN" "$RUN/nginx" "$RUN/nginx/tmp"
  local conf
  conf=$(<"$ROOT/scripts/nginx.conf.template")
  conf=${conf//@@RUN@@/$RUN}
  conf=${conf//@@WORKERS@@/${FLANGEDYN_NGINX_WORKERS:-1}}
  conf=${conf//@@USER@@/$user}
  conf=${conf//@@LISTEN@@/$listen}
  conf=${conf//@@BALANCE@@/$balance}
  conf=${conf//@@SERVERS@@/${servers%$'\n'}}
  conf=${conf//@@PER_SERVER_UPSTREAMS@@/${per%$'\n'}}
  conf=${conf//@@COOKIE_ROUTES@@/${routes%$'\n'}}
  conf=${conf//@@ADDR_NAMES@@/${names%$'\n'}}
  printf '%s\n' "$conf" >"$RUN/nginx/nginx.conf"
  local ng=("$NGINX" -p "$RUN/nginx/" -c "$RUN/nginx/nginx.conf" -e "$RUN/logs/nginx-error.log")
  "${ng[@]}" -t -q 2>"$RUN/logs/nginx-test.log" || { cat "$RUN/logs/nginx-test.log" >&2; die "nginx rejected $RUN/nginx/nginx.conf"; }
  "${ng[@]}" </dev/null >>"$RUN/logs/nginx-error.log" 2>&1 &
  echo $! >"$RUN/nginx.pid"
  if ! http_ok "http://127.0.0.1:$port/liveness" 20; then
    tail -20 "$RUN/logs/nginx-error.log" >&2 || true
    cmd_stop >&2
    die "nginx on port $port did not answer /liveness"
  fi
}

origins() {  # port -> the allowed websocket origins of the servers
  local o="127.0.0.1:$1,localhost:$1"
  [ -n "${FLANGEDYN_PUBLIC_ORIGIN:-}" ] && o+=",$FLANGEDYN_PUBLIC_ORIGIN"
  echo "$o"
}

busy() {
  if alive "$RUN/nginx.pid" nginx; then return 0; fi
  local f
  for f in "$RUN"/server-*.pid; do
    [ -e "$f" ] && alive "$f" panel && return 0
  done
  return 1
}

cmd_start() {
  local k=${1:-} port=${2:-}
  [[ "$k" =~ ^[1-9][0-9]*$ && "$port" =~ ^[0-9]+$ ]] || die "usage: $0 start K PORT"
  mkdir -p "$RUN/logs"
  busy && die "already running in $RUN (scripts/cluster.sh stop first)"
  rm -f "$RUN"/server-*.pid
  local p i backends=()
  for ((i = 0; i <= k; i++)); do
    p=$((port + i))
    port_free "$p" || die "port $p is in use"
  done
  need_nginx
  for ((i = 1; i <= k; i++)); do
    p=$((port + i))
    FLANGEDYN_PORT=$p FLANGEDYN_ADDRESS=127.0.0.1 FLANGEDYN_ALLOWED_ORIGIN=$(origins "$port") \
      "$PYTHON" -m flangedyn serve </dev/null >"$RUN/logs/server-$i.log" 2>&1 &
    echo $! >"$RUN/server-$i.pid"
    backends+=("127.0.0.1:$p")
  done
  for ((i = 1; i <= k; i++)); do
    p=$((port + i))
    if ! http_ok "http://127.0.0.1:$p/liveness" "${FLANGEDYN_START_TIMEOUT:-300}"; then
      tail -20 "$RUN/logs/server-$i.log" >&2 || true
      cmd_stop >&2
      die "server $i (port $p) did not answer /liveness"
    fi
  done
  start_nginx "$port" "${backends[@]}"
  echo "cluster.sh: $k server(s) behind nginx: http://${FLANGEDYN_LISTEN:-127.0.0.1}:$port/dashboard (run dir $RUN)"
}

cmd_proxy() {
  local port=${1:-}
  [[ "$port" =~ ^[0-9]+$ && $# -ge 2 ]] || die "usage: $0 proxy PORT HOST:PORT..."
  shift
  mkdir -p "$RUN/logs"
  busy && die "already running in $RUN (scripts/cluster.sh stop first)"
  local b
  for b in "$@"; do
    http_ok "http://$b/liveness" 10 || echo "cluster.sh: warning: $b does not answer /liveness" >&2
  done
  start_nginx "$port" "$@"
  echo "cluster.sh: nginx on port $port in front of $* (run dir $RUN)"
}

cmd_status() {
  local f i p ok=0
  for f in "$RUN"/server-*.pid; do
    [ -e "$f" ] || continue
    i=${f##*/server-}; i=${i%.pid}
    p=$(tr '\0' '\n' <"/proc/$(cat "$f")/cmdline" 2>/dev/null | grep -A1 -- '--port' | tail -1 || true)
    if alive "$f" panel && http_ok "http://127.0.0.1:$p/liveness" 3; then
      echo "server $i: pid $(cat "$f") port $p live"
    else
      echo "server $i: DOWN"; ok=1
    fi
  done
  if alive "$RUN/nginx.pid" nginx; then
    p=$(grep -oE 'listen [^;]+' "$RUN/nginx/nginx.conf" | head -1 | awk '{print $2}')
    if http_ok "http://127.0.0.1:${p##*:}/liveness" 3; then echo "nginx: pid $(cat "$RUN/nginx.pid") $p live"
    else echo "nginx: pid $(cat "$RUN/nginx.pid") $p NOT answering"; ok=1; fi
  else
    echo "nginx: not running"; ok=1
  fi
  return $ok
}

case "${1:-}" in
  start) shift; cmd_start "$@" ;;
  proxy) shift; cmd_proxy "$@" ;;
  stop) cmd_stop ;;
  status) cmd_status ;;
  *) echo "usage: $0 start K PORT | proxy PORT HOST:PORT... | status | stop" >&2; exit 2 ;;
esac
