# PostgreSQL; the API (migrations applied on start; it plans and flies nothing itself); planning workers
# (one plan at a time each: scale them with `--scale planner=N`, on this machine or others against the
# same database); and a dispatch worker that holds the vehicles' MAVLink links. Jobs go through the job
# engine (Procrastinate) in PostgreSQL (README.md, "Where jobs run").
# `docker compose -f docker/compose.yaml up --build`, then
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
  TOWERPATROL_JOB_ENGINE: procrastinate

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
      TOWERPATROL_PORT: "8000"
    ports:
      - "127.0.0.1:${TOWERPATROL_PUBLISH_PORT:-8000}:8000"
    healthcheck:
      # ready once it answers with the database up (the workers start then)
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/health/ready', timeout=4)"]
      interval: 15s
      timeout: 5s
      start_period: 60s
      retries: 3

  planner:
    <<: *service
    command: ["worker", "--queues", "planning,schedule"]
    environment:
      <<: *env
      TOWERPATROL_REPLICA_NAME: planner
    deploy:
      replicas: 2
    depends_on:
      db:
        condition: service_healthy
      api:
        condition: service_healthy
    healthcheck:
      disable: true

  dispatcher:
    <<: *service
    command: ["worker", "--queues", "dispatch"]
    environment:
      <<: *env
      TOWERPATROL_REPLICA_NAME: dispatcher-1
    # the vehicles' MAVLink endpoints (UDP) must be reachable from here; with vehicles on the host's
    # network, `network_mode: host` is the simple way
    depends_on:
      db:
        condition: service_healthy
      api:
        condition: service_healthy
    healthcheck:
      disable: true

volumes:
  pgdata:
