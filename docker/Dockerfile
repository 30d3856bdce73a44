# towerpatrol service image: `docker build -f docker/Dockerfile -t towerpatrol .` from the repository root.
# Commands (see docker/entrypoint.sh): api (migrate, then serve on :8000) and worker [--queues ...].
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

RUN useradd --create-home --uid 10001 towerpatrol
WORKDIR /opt/towerpatrol

# A plain install of the wheel built from the source, its dependencies pinned by the lock file
# (constraints.txt); the wheel carries the migrations (app/migrations) and the dashboard's files.
COPY pyproject.toml README.md constraints.txt ./
COPY app ./app
COPY planner ./planner
COPY mission ./mission
RUN pip install -c constraints.txt . && rm -rf app planner mission
COPY docker/entrypoint.sh /usr/local/bin/towerpatrol-entrypoint
RUN chmod 0755 /usr/local/bin/towerpatrol-entrypoint

# The image is baked warm: the planner's numba kernels compiled at build time by the service's own user
# into a cache it owns (the source tree is root's), so that a container is ready in seconds, not 15-34 s.
ENV NUMBA_CACHE_DIR=/var/cache/towerpatrol/numba
RUN mkdir -p "$NUMBA_CACHE_DIR" && chown towerpatrol:towerpatrol "$NUMBA_CACHE_DIR"
USER towerpatrol
RUN towerpatrol warmup
ENV TOWERPATROL_HOST=0.0.0.0 \
    TOWERPATROL_PORT=8000
EXPOSE 8000
# Ready (200) once the planner kernels are loaded; the start period covers compiling them on a CPU other
# than the build machine's, for which numba's cache does not hold them.
HEALTHCHECK --interval=15s --timeout=5s --start-period=60s --retries=3 \
    CMD python -c "import os, urllib.request; urllib.request.urlopen(f'http://127.0.0.1:{os.environ[\"TOWERPATROL_PORT\"]}/health/ready', timeout=4)"
ENTRYPOINT ["towerpatrol-entrypoint"]
CMD ["api"]
