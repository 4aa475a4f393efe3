# flangedyn dashboard. Build: docker build -t flangedyn .   Run: docker run -p 5006:5006 flangedyn
# and open http://localhost:5006/dashboard (the image runs `flangedyn serve`)
# On machines without a registry: podman build --build-arg BASE=localhost/debian:bookworm
# (scripts/container.sh makes that base with debootstrap).
ARG BASE=python:3.12-slim
FROM ${BASE}

ENV DEBIAN_FRONTEND=noninteractive \
    PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# python3 and venv only where the base lacks them (a bare Debian base does);
# jemalloc, which flangedyn serve preloads so that closed sessions give memory back
RUN pkgs="libjemalloc2"; \
    if ! python3 -c "import venv, ensurepip" 2>/dev/null; then pkgs="$pkgs python3 python3-venv"; fi; \
    apt-get update && apt-get install -y --no-install-recommends $pkgs \
    && apt-get clean && rm -rf /var/lib/apt/lists/* /var/cache/apt/* \
    && python3 -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH

# The dependencies first, at the versions the suite last passed with
# (constraints.txt): a layer that a change of the code alone does not rebuild
WORKDIR /tmp/flangedyn
COPY pyproject.toml constraints.txt ./
RUN python3 -c "import tomllib; p = tomllib.load(open('pyproject.toml', 'rb'))['project']; \
print('\n'.join(p['dependencies'] + p['optional-dependencies']['app']))" > requirements.txt \
    && pip install -c constraints.txt -r requirements.txt
# then the package as a user installs it: the library and the dashboard (flangedyn_app,
# with its static files; app/static/model.md is docs/model.md), no test dependencies;
# the sources are not kept: what runs is what pip installed
COPY README.md ./
COPY flangedyn ./flangedyn
COPY app ./app
COPY docs/model.md ./docs/model.md
RUN pip install --no-deps . && pip check && cd / && rm -rf /tmp/flangedyn

RUN useradd --create-home --uid 10001 flangedyn
USER flangedyn
WORKDIR /home/flangedyn
# numba's JIT cache in a writable place, filled at build time so the server's
# warm-up (flangedyn_app/warm.py, before it accepts a connection) loads rather than compiles
ENV NUMBA_CACHE_DIR=/home/flangedyn/.cache/numba \
    FLANGEDYN_ALLOWED_ORIGIN=localhost:5006 \
    FLANGEDYN_ADDRESS=0.0.0.0 \
    FLANGEDYN_PORT=5006
RUN python -c "import flangedyn; print('JIT warm-up', round(flangedyn.warmup(), 2), 's')"

EXPOSE 5006
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/liveness' % os.environ.get('FLANGEDYN_PORT', '5006'), timeout=4)"]
# exec form: the server is PID 1 and receives SIGTERM itself (flangedyn serve
# becomes the server: two execs, no process left in between)
CMD ["flangedyn", "serve"]
