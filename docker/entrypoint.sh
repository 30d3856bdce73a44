#!/usr/bin/env bash
# Container entry point. `api`: apply the migrations, then serve the REST API (and dashboard);
# `worker [--queues ...]`: wait for the schema, then run the job engine's worker on those queues (or,
# on SQLite, the nightly scheduler and its planning processes); anything else is run as given. Configuration is only environment variables (TOWERPATROL_*, see README.md).
set -euo pipefail

: "${TOWERPATROL_DATABASE_URL:?set TOWERPATROL_DATABASE_URL, e.g. postgresql+psycopg://user:password@db/towerpatrol}"
# How to call the CLI; outside a container e.g. "python -m app.cli".
read -r -a CLI <<< "${TOWERPATROL_CLI:-towerpatrol}"
TRIES=${TOWERPATROL_DB_WAIT_TRIES:-30}

# Retry while the database is still starting; give up after $TRIES attempts, 2 s apart.
retry() {
    local n=1
    until "$@"; do
        if (( n >= TRIES )); then
            echo "entrypoint: '$*' failed $n times; giving up" >&2
            return 1
        fi
        echo "entrypoint: '$*' failed (attempt $n of $TRIES); retrying in 2 s" >&2
        n=$((n + 1))
        sleep 2
    done
}

case "${1:-api}" in
    api)
        retry "${CLI[@]}" db upgrade
        exec "${CLI[@]}" serve --host "${TOWERPATROL_HOST:-0.0.0.0}" --port "${TOWERPATROL_PORT:-8000}"
        ;;
    worker)
        # The api service applies the migrations; the worker starts once the schema is current.
        retry bash -c '"$@" db current | grep -Eq "database: (\S+)  code: \1$"' _ "${CLI[@]}"
        exec "${CLI[@]}" worker "${@:2}"
        ;;
    *)
        exec "$@"
        ;;
esac
