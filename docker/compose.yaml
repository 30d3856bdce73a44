# PostgreSQL, the API (migrations applied on start, in-process scheduler off) and one worker that runs
# the nightly schedules. `docker compose -f docker/compose.yaml up --build`, then
# `docker compose -f docker/compose.yaml exec api towerpatrol apikey create --role admin`.
# Every setting is an environment variable (README.md, "Configuration").
name: towerpatrol

x-service: &service
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: towerpatrol:latest
  restart: unless-stopped
  depends_on:
    db:
      condition: service_healthy

x-env: &env
  TOWERPATROL_DATABASE_URL: postgresql+psycopg://towerpatrol:${POSTGRES_PASSWORD:-towerpatrol}@db:5432/towerpatrol
  TOWERPATROL_JOB_WORKERS: "2"

services:
  db:
    image: postgres:15
    restart: unless-stopped
    environment:
      POSTGRES_USER: towerpatrol
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-towerpatrol}
      POSTGRES_DB: towerpatrol
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U towerpatrol -d towerpatrol"]
      interval: 5s
      timeout: 5s
      retries: 12

  api:
    <<: *service
    command: ["api"]
    environment:
      <<: *env
      TOWERPATROL_REPLICA_NAME: api-1
      TOWERPATROL_SCHEDULER_ENABLED: "false"
      TOWERPATROL_PORT: "8000"
    ports:
      - "127.0.0.1:${TOWERPATROL_PUBLISH_PORT:-8000}:8000"
    healthcheck:
      # ready once the planner kernels are loaded (the worker starts then)
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/health/ready', timeout=4)"]
      interval: 15s
      timeout: 5s
      start_period: 60s
      retries: 3

  worker:
    <<: *service
    command: ["worker"]
    environment:
      <<: *env
      TOWERPATROL_REPLICA_NAME: worker-1
    depends_on:
      db:
        condition: service_healthy
      api:
        condition: service_healthy
    healthcheck:
      disable: true

volumes:
  pgdata:
