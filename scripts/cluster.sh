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
# Supervised: each server runs under a supervisor of its own (a loop of this script,
# RUN/supervisor-N.pid) that starts it again when it exits, after 1 s, doubling up to
# 30 s while it keeps dying (back to 1 s once a server has run 2 minutes); each
# exit and restart is logged in the server's log (RUN/logs/server-N.log). A prober
# (RUN/prober.pid, log RUN/logs/prober.log) asks nginx for /liveness every second,
# with each server's cookie and without: nginx finds a hung server within seconds,
# before a visitor's request waits for it (the template says why; `_probe HOST PORT
# K K` also runs as a unit of its own, docs/deployment.md). `stop` stops the
# supervisors and the prober first, then the servers and nginx, and waits until
# their ports are free.
#
# Environment:
#   FLANGEDYN_CLUSTER_DIR   run directory: pids, logs, nginx prefix (default
#                           ${TMPDIR:-/tmp}/flangedyn-cluster-$UID)
#   FLANGEDYN_LISTEN        nginx's listen address (default 127.0.0.1; 0.0.0.0 for all)
#   FLANGEDYN_PUBLIC_ORIGIN host[:port],... the browsers' address of the proxy when it
#                           is not 127.0.0.1:PORT / localhost:PORT (allowed websocket origins)
#   FLANGEDYN_STICKY        cookie (default) or ip (ip_hash); see the template
#   FLANGEDYN_NGINX_WORKERS nginx worker processes (default 1)
#   FLANGEDYN_LIMIT_EXEMPT  addresses/CIDRs nginx's per-address limits skip, space-
#                           separated (default "127.0.0.0/8 ::1": this machine's
#                           benchmarks; "" limits every address, loopback too)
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
SELF=$ROOT/scripts/cluster.sh

die() { echo "cluster.sh: $*" >&2; exit 1; }
stamp() { date '+%Y-%m-%d %H:%M:%S'; }

alive() {  # pid file, expected word in the command line
  local pid
  [ -f "$1" ] || return 1
  pid=$(cat "$1")
  [ -n "$pid" ] && [ -r "/proc/$pid/cmdline" ] && tr '\0' ' ' <"/proc/$pid/cmdline" | grep -q -- "$2"
}

running() {  # pid: it exists and is not a zombie (a zombie holds no port)
  local s
  { read -r s <"/proc/$1/stat"; } 2>/dev/null || return 1
  s=${s##*) }
  [ "${s%% *}" != Z ]
}

children() {  # pid -> its child processes' pids (nginx's workers)
  local d s
  for d in /proc/[0-9]*; do
    { read -r s <"$d/stat"; } 2>/dev/null || continue
    s=${s##*) }; s=${s#* }
    [ "${s%% *}" = "$1" ] && echo "${d#/proc/}"
  done
  return 0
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

port_free() {  # port...: the ones a server could not listen on are printed; 1 if any
  "$PYTHON" - "$@" <<'PY'
import socket, sys
busy = []
for p in sys.argv[1:]:
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", int(p)))
            s.listen()
        except OSError:
            busy.append(p)
print(" ".join(busy))
sys.exit(1 if busy else 0)
PY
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

wait_gone() {  # seconds, pid...: until none of the pids runs (0) or the time is up
  # (1); the ones still running are left in GONE_LEFT
  local seconds=$1 pid i
  shift
  for ((i = 0; i < seconds * 10; i++)); do
    GONE_LEFT=()
    for pid; do running "$pid" && GONE_LEFT+=("$pid"); done
    [ ${#GONE_LEFT[@]} -eq 0 ] && return 0
    set -- "${GONE_LEFT[@]}"
    sleep 0.1
  done
  return 1
}

stop_pids() {  # grace s, pid...: TERM (and CONT: a stopped process takes its TERM),
  # then wait for all of them at once; KILL what is left after the grace
  local grace=$1
  shift
  [ $# -gt 0 ] || return 0
  kill -TERM "$@" 2>/dev/null || true
  kill -CONT "$@" 2>/dev/null || true
  wait_gone "$grace" "$@" && return 0
  echo "cluster.sh: still running after ${grace} s, killed: ${GONE_LEFT[*]}" >&2
  kill -KILL "${GONE_LEFT[@]}" 2>/dev/null || true
  wait_gone 5 "${GONE_LEFT[@]}" || true
}

cmd_stop() {
  [ -d "$RUN" ] || { echo "cluster.sh: nothing running ($RUN absent)"; return 0; }
  local f pid i p pids=() busy_ports
  # the supervisors and the prober first: no server is started again while we stop
  for f in "$RUN"/supervisor-*.pid "$RUN/prober.pid"; do
    [ -e "$f" ] && alive "$f" "cluster.sh _" && pids+=("$(cat "$f")")
  done
  # (the prober's loops too: they would outlive a prober that had to be killed)
  if alive "$RUN/prober.pid" "cluster.sh _"; then
    for p in $(children "$(cat "$RUN/prober.pid")"); do pids+=("$p"); done
  fi
  stop_pids 5 ${pids[@]+"${pids[@]}"}
  # then every server and nginx (by pid, checked against the command line); nginx's
  # workers too: a worker outlives a master that had to be killed, with the port
  pids=()
  for f in "$RUN"/server-*.pid; do
    [ -e "$f" ] && alive "$f" panel && pids+=("$(cat "$f")")
  done
  if alive "$RUN/nginx.pid" nginx; then
    pid=$(cat "$RUN/nginx.pid")
    pids+=("$pid")
    for p in $(children "$pid"); do pids+=("$p"); done
  fi
  stop_pids 15 ${pids[@]+"${pids[@]}"}
  rm -f "$RUN/nginx.pid" "$RUN"/server-*.pid "$RUN"/supervisor-*.pid "$RUN/prober.pid"
  # nothing of ours keeps a port: a start right after finds them free
  if [ -f "$RUN/ports" ]; then
    for ((i = 0; i < 25; i++)); do
      busy_ports=$(port_free $(cat "$RUN/ports")) && break
      sleep 0.2
    done
    [ -z "$busy_ports" ] || echo "cluster.sh: warning: port(s) $busy_ports still in use after stop" >&2
    rm -f "$RUN/ports"
  fi
  echo "cluster.sh: stopped (logs in $RUN/logs)"
}

probe_host() {  # the address this machine reaches nginx at
  local h=${FLANGEDYN_LISTEN:-127.0.0.1}
  case "$h" in 0.0.0.0 | '*' | '') h=127.0.0.1 ;; '[::]') h=::1 ;; esac
  echo "$h"
}

start_nginx() {  # port, backend host:port...
  local port=$1; shift
  need_nginx
  local listen=${FLANGEDYN_LISTEN:-127.0.0.1}:$port
  local sticky=${FLANGEDYN_STICKY:-cookie}
  local servers="" backups="" per="" routes="" pins="" names="" balance="" exempt="" i=0 b o a
  case "$sticky" in
    cookie) balance="" ;;
    ip) balance="ip_hash;" ;;
    *) die "FLANGEDYN_STICKY must be cookie or ip, got '$sticky'" ;;
  esac
  # max_fails=1 fail_timeout=60s: the template's Health paragraph says why
  local mark="max_fails=1 fail_timeout=60s"
  for b in "$@"; do
    i=$((i + 1))
    servers+="        server $b $mark;"$'\n'
    if [ "$sticky" = cookie ]; then
      # fd_all's backups: the same servers, for when every one of them is marked
      backups+="        server $b $mark backup;"$'\n'
      per+="    upstream fd_b$i {"$'\n'"        zone fd_b$i 64k;"$'\n'
      per+="        server $b $mark;"$'\n'
      for o in "$@"; do
        [ "$o" = "$b" ] || per+="        server $o $mark backup;"$'\n'
      done
      # and the server itself again: one just back is still marked in its own entry
      # for fail_timeout, and may be the only one left alive
      per+="        server $b $mark backup;"$'\n'
      per+="        keepalive 8;"$'\n'"    }"$'\n'
      # the page's statics and websocket: that server alone (never marked)
      per+="    upstream fd_pin$i {"$'\n'"        server $b;"$'\n'"        keepalive 8;"$'\n'"    }"$'\n'
      routes+="        b$i fd_b$i;"$'\n'
      pins+="        b$i fd_pin$i;"$'\n'
      names+="        \"~(^|[ ,])${b//./\\.}\$\" b$i;"$'\n'
    fi
  done
  for a in ${FLANGEDYN_LIMIT_EXEMPT-127.0.0.0/8 ::1}; do
    [[ "$a" =~ ^[0-9A-Fa-f.:]+(/[0-9]+)?$ ]] || die "FLANGEDYN_LIMIT_EXEMPT: '$a' is not an address or CIDR"
    exempt+="        $a 1;"$'\n'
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
  servers+=$backups
  conf=${conf//@@SERVERS@@/${servers%$'\n'}}
  conf=${conf//@@PER_SERVER_UPSTREAMS@@/${per%$'\n'}}
  conf=${conf//@@COOKIE_ROUTES@@/${routes%$'\n'}}
  conf=${conf//@@PIN_ROUTES@@/${pins%$'\n'}}
  conf=${conf//@@ADDR_NAMES@@/${names%$'\n'}}
  conf=${conf//@@LIMIT_EXEMPT@@/${exempt%$'\n'}}
  printf '%s\n' "$conf" >"$RUN/nginx/nginx.conf"
  local ng=("$NGINX" -p "$RUN/nginx/" -c "$RUN/nginx/nginx.conf" -e "$RUN/logs/nginx-error.log")
  "${ng[@]}" -t -q 2>"$RUN/logs/nginx-test.log" || { cat "$RUN/logs/nginx-test.log" >&2; die "nginx rejected $RUN/nginx/nginx.conf"; }
  "${ng[@]}" </dev/null >>"$RUN/logs/nginx-error.log" 2>&1 &
  echo $! >"$RUN/nginx.pid"
  echo "$port" >>"$RUN/ports"
  if ! http_ok "http://$(probe_host | sed 's/^::1$/[::1]/'):$port/liveness" 20; then
    tail -20 "$RUN/logs/nginx-error.log" >&2 || true
    cmd_stop >&2
    die "nginx on port $port did not answer /liveness"
  fi
  # the prober: K cookies (each server's own upstream) and K asks in turn (fd_all)
  local k=$#
  [ "$sticky" = cookie ] || k=0
  FLANGEDYN_CLUSTER_DIR=$RUN PYTHON=$PYTHON \
    bash "$SELF" _probe "$(probe_host)" "$port" "$k" "$#" </dev/null >>"$RUN/logs/prober.log" 2>&1 &
  echo $! >"$RUN/prober.pid"
}

origins() {  # port -> the allowed websocket origins of the servers
  local o="127.0.0.1:$1,localhost:$1"
  [ -n "${FLANGEDYN_PUBLIC_ORIGIN:-}" ] && o+=",$FLANGEDYN_PUBLIC_ORIGIN"
  echo "$o"
}

busy() {
  local f
  for f in "$RUN"/supervisor-*.pid "$RUN/prober.pid"; do
    [ -e "$f" ] && alive "$f" "cluster.sh _" && return 0
  done
  if alive "$RUN/nginx.pid" nginx; then return 0; fi
  for f in "$RUN"/server-*.pid; do
    [ -e "$f" ] && alive "$f" panel && return 0
  done
  return 1
}

# _supervise N PORT ORIGINS (internal; stdout is the server's log): run server N,
# and run it again whenever it exits, until TERM
cmd_supervise() {
  set +e
  local i=$1 port=$2 origins=$3 stop="" pid rc t0 ran delay=1 why sl=""
  trap 'stop=1; [ -n "$sl" ] && kill "$sl" 2>/dev/null' TERM INT HUP
  while [ -z "$stop" ]; do
    FLANGEDYN_PORT=$port FLANGEDYN_ADDRESS=127.0.0.1 FLANGEDYN_ALLOWED_ORIGIN=$origins \
      "$PYTHON" -m flangedyn serve </dev/null &
    pid=$!
    # written before anything else: stop reads it once this loop is gone
    echo "$pid" >"$RUN/server-$i.pid.new" && mv -f "$RUN/server-$i.pid.new" "$RUN/server-$i.pid"
    t0=$SECONDS
    rc=0
    # (stderr: bash's own "Killed" line; the exit is logged below)
    [ -n "$stop" ] || { wait "$pid"; } 2>/dev/null || rc=$?
    [ -n "$stop" ] && break   # TERM: the server is stop's to end, not ours
    ran=$((SECONDS - t0))
    [ "$ran" -ge 120 ] && delay=1
    if [ "$rc" -gt 128 ]; then why="killed by signal $((rc - 128))"; else why="exit status $rc"; fi
    echo "$(stamp) cluster.sh: server $i (pid $pid, port $port) exited ($why) after ${ran} s; restarting in ${delay} s"
    sleep "$delay" &
    sl=$!
    wait "$sl"
    sl=""
    [ -n "$stop" ] && break
    delay=$((delay * 2 > 30 ? 30 : delay * 2))
    echo "$(stamp) cluster.sh: server $i restarting"
  done
  exit 0
}

probe() {  # host port cookie: GET /liveness through nginx; 0 if it answered 200 within 8 s
  # (HTTP/1.1: nginx keeps the connection, we close it first, so no closed
  # connection waits out TIME_WAIT on nginx's port)
  local line="" cookie=""
  [ -n "$3" ] && cookie="Cookie: fdb=$3"$'\r\n'
  { exec 3<>"/dev/tcp/$1/$2"; } 2>/dev/null || return 1
  printf 'GET /liveness HTTP/1.1\r\nHost: %s:%s\r\n%s\r\n' "$1" "$2" "$cookie" >&3 2>/dev/null
  read -r -t 8 -u 3 line 2>/dev/null
  exec 3<&- 3>&-
  [[ "$line" == HTTP/*" 200"* ]]
}

probe_loop() {  # host port cookie name: a probe every second, each on its own (one
  # that nginx holds 3 s on a hung server does not delay the next); changes logged
  local prev="" rc last=0
  while :; do
    if [ -n "$prev" ] && ! kill -0 "$prev" 2>/dev/null; then
      wait "$prev"; rc=$?
      if [ "$rc" != "$last" ]; then
        if [ "$rc" = 0 ]; then echo "$(stamp) cluster.sh: /liveness through nginx ($4) answers again"
        else echo "$(stamp) cluster.sh: /liveness through nginx ($4) got no answer"; fi
        last=$rc
      fi
      prev=""
    fi
    probe "$1" "$2" "$3" &
    [ -n "$prev" ] || prev=$!
    sleep 1
  done
}

# _probe HOST PORT K N (internal): every second, /liveness through nginx with each of
# the K cookies b1..bK (each server's upstream) and N times without (fd_all, in turn);
# nginx itself marks a server that times out (3 s) or refuses. One loop per ask.
cmd_probe() {
  set +e
  local host=$1 port=$2 k=$3 n=$4 i loops=()
  trap 'kill ${loops[@]+"${loops[@]}"} 2>/dev/null; exit 0' TERM INT HUP
  for ((i = 1; i <= k; i++)); do probe_loop "$host" "$port" "b$i" "fdb=b$i" & loops+=($!); done
  for ((i = 1; i <= n; i++)); do probe_loop "$host" "$port" "" "no cookie, $i" & loops+=($!); done
  wait
}

wait_server() {  # N PORT: until server N answers /liveness; fails on a crash loop
  local i=$1 p=$2 end=$((SECONDS + ${FLANGEDYN_START_TIMEOUT:-300})) exits
  while ! http_ok "http://127.0.0.1:$p/liveness" 2; do
    exits=$(grep -c "cluster.sh: server $i .*exited" "$RUN/logs/server-$i.log" || true)
    if [ "${exits:-0}" -ge 2 ] || [ "$SECONDS" -gt "$end" ]; then
      tail -20 "$RUN/logs/server-$i.log" >&2 || true
      cmd_stop >&2
      [ "${exits:-0}" -ge 2 ] && die "server $i (port $p) exited $exits times while starting"
      die "server $i (port $p) did not answer /liveness"
    fi
  done
}

cmd_start() {
  local k=${1:-} port=${2:-}
  [[ "$k" =~ ^[1-9][0-9]*$ && "$port" =~ ^[0-9]+$ ]] || die "usage: $0 start K PORT"
  mkdir -p "$RUN/logs"
  busy && die "already running in $RUN (scripts/cluster.sh stop first)"
  rm -f "$RUN"/server-*.pid "$RUN"/server-*.port "$RUN"/supervisor-*.pid "$RUN/prober.pid" "$RUN/ports"
  local p i o backends=()
  p=$(port_free $(seq "$port" $((port + k)))) || die "port(s) in use: $p"
  need_nginx
  o=$(origins "$port")
  for ((i = 1; i <= k; i++)); do
    p=$((port + i))
    echo "$p" >"$RUN/server-$i.port"
    echo "$p" >>"$RUN/ports"
    : >"$RUN/logs/server-$i.log"
    FLANGEDYN_CLUSTER_DIR=$RUN PYTHON=$PYTHON \
      bash "$SELF" _supervise "$i" "$p" "$o" </dev/null >>"$RUN/logs/server-$i.log" 2>&1 &
    echo $! >"$RUN/supervisor-$i.pid"
    backends+=("127.0.0.1:$p")
  done
  for ((i = 1; i <= k; i++)); do wait_server "$i" $((port + i)); done
  start_nginx "$port" "${backends[@]}"
  echo "cluster.sh: $k server(s) behind nginx: http://${FLANGEDYN_LISTEN:-127.0.0.1}:$port/dashboard (run dir $RUN)"
}

cmd_proxy() {
  local port=${1:-}
  [[ "$port" =~ ^[0-9]+$ && $# -ge 2 ]] || die "usage: $0 proxy PORT HOST:PORT..."
  shift
  mkdir -p "$RUN/logs"
  busy && die "already running in $RUN (scripts/cluster.sh stop first)"
  rm -f "$RUN"/server-*.pid "$RUN"/server-*.port "$RUN"/supervisor-*.pid "$RUN/prober.pid" "$RUN/ports"
  local b
  for b in "$@"; do
    http_ok "http://$b/liveness" 10 || echo "cluster.sh: warning: $b does not answer /liveness" >&2
  done
  start_nginx "$port" "$@"
  echo "cluster.sh: nginx on port $port in front of $* (run dir $RUN)"
}

cmd_status() {
  local f i p ok=0 sup
  for f in "$RUN"/server-*.port; do
    [ -e "$f" ] || continue
    i=${f##*/server-}; i=${i%.port}
    p=$(cat "$f")
    sup=""
    alive "$RUN/supervisor-$i.pid" _supervise && sup="supervisor pid $(cat "$RUN/supervisor-$i.pid")"
    if alive "$RUN/server-$i.pid" panel && http_ok "http://127.0.0.1:$p/liveness" 3; then
      echo "server $i: pid $(cat "$RUN/server-$i.pid") port $p live${sup:+ ($sup)}"
    else
      echo "server $i: port $p DOWN${sup:+ ($sup: restarting it)}"; ok=1
    fi
  done
  if alive "$RUN/nginx.pid" nginx; then
    p=$(grep -oE 'listen [^;]+' "$RUN/nginx/nginx.conf" | head -1 | awk '{print $2}')
    if http_ok "http://$(probe_host | sed 's/^::1$/[::1]/'):${p##*:}/liveness" 3; then echo "nginx: pid $(cat "$RUN/nginx.pid") $p live"
    else echo "nginx: pid $(cat "$RUN/nginx.pid") $p NOT answering"; ok=1; fi
    alive "$RUN/prober.pid" _probe || { echo "prober: not running"; ok=1; }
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
  _supervise) shift; cmd_supervise "$@" ;;
  _probe) shift; cmd_probe "$@" ;;
  *) echo "usage: $0 start K PORT | proxy PORT HOST:PORT... | status | stop" >&2; exit 2 ;;
esac
