#!/usr/bin/env bash
# Install everything the whole test suite needs on a fresh machine, then run it.
# README's test command; .ci/run calls exactly this. Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."

# Debian packages: chromium for the browser tests, podman (+ runc, debootstrap)
# to build and run the Docker image without a Docker daemon, jemalloc for the
# server (app/serve.py preloads it: closed sessions give their memory back).
need=()
command -v chromium >/dev/null || need+=(chromium)
command -v podman >/dev/null || need+=(podman)
command -v runc >/dev/null || need+=(runc)
command -v debootstrap >/dev/null || need+=(debootstrap)
ldconfig -p | grep -q libjemalloc.so.2 || need+=(libjemalloc2)
if [ ${#need[@]} -gt 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -qq "${need[@]}" >/dev/null 2>&1 \
    || { apt-get update -qq && apt-get install -y -qq "${need[@]}"; }
fi

# the Docker image (tests/ui/test_docker.py) is built beside the install and the
# first tests: mostly downloads (a debootstrapped base, the image's own pip
# install). The test waits for it; its log is in $FLANGEDYN_IMAGE_BUILD/log.
export FLANGEDYN_PODMAN_DIR=${FLANGEDYN_PODMAN_DIR:-/var/tmp/flangedyn-podman}
export FLANGEDYN_IMAGE_BUILD=$(mktemp -d /tmp/flangedyn-image.XXXXXX)
( bash scripts/container.sh build localhost/flangedyn:test >"$FLANGEDYN_IMAGE_BUILD/log" 2>&1
  echo $? >"$FLANGEDYN_IMAGE_BUILD/rc" ) &

# the project as users install it (no -e: the installed package, its static files
# and its metadata are what the tests import and serve), with its test extras, at
# the versions the suite last passed with (constraints.txt); pip check: nothing
# installed conflicts with what another package declares
[ -x .venv/bin/python ] || python3 -m venv .venv
# (--no-compile: no bytecode for the modules nothing imports; what is imported is
# compiled then, once. It took the install from 85 s to 29 s on this machine)
.venv/bin/python -m pip install -q --no-compile -c constraints.txt ".[test]"
.venv/bin/python -m pip check
# numba's on-disk cache filled now, once per install: no test (and no server's
# warm-up) waits for the kernels to compile
.venv/bin/python -P -c "import flangedyn; print('JIT warm-up', round(flangedyn.warmup(), 2), 's')"

# three workers on 2 cores: the browser tests spend part of their time waiting (a
# page drawn, a server started, a study queued), so a third file overlaps those
# waits (measured on a clean clone: 2 workers 764 s, 3 workers 611 s, 4 workers
# 756 s: both cores are then busy from the first test to the last, and load-bound
# asserts fail); a file stays on one worker (its module fixtures: one server, one
# image), the dearest files first (tests/conftest.py, FILE_COST).
# PYTHONSAFEPATH (python -P, for the workers and every server a test starts too): the
# checkout is not on the import path; the tests import the installed package
export PYTHONSAFEPATH=1
exec .venv/bin/python -m pytest -n 3 --dist loadfile --durations=25 "$@"
