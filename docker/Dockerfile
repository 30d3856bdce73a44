# towerpatrol service image: `docker build -f docker/Dockerfile -t towerpatrol .` from the repository root.
# Commands (see docker/entrypoint.sh): api (migrate, then serve on :8000) and worker (scheduler).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

RUN useradd --create-home --uid 10001 towerpatrol
WORKDIR /opt/towerpatrol

# Editable install: app/db.py finds the Alembic migrations beside the source, which a wheel leaves out.
COPY pyproject.toml README.md alembic.ini ./
COPY app ./app
COPY planner ./planner
COPY mission ./mission
COPY migrations ./migrations
RUN pip install -e . && python -m compileall -q app planner mission
COPY docker/entrypoint.sh /usr/local/bin/towerpatrol-entrypoint
RUN chmod 0755 /usr/local/bin/towerpatrol-entrypoint

USER towerpatrol
ENV TOWERPATROL_HOST=0.0.0.0 \
    TOWERPATROL_PORT=8000
EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=5s --start-period=30s --retries=3 \
    CMD python -c "import os, urllib.request; urllib.request.urlopen(f'http://127.0.0.1:{os.environ[\"TOWERPATROL_PORT\"]}/health', timeout=4)"
ENTRYPOINT ["towerpatrol-entrypoint"]
CMD ["api"]
