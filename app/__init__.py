"""towerpatrol service: configuration, database, REST API, jobs, dashboard, and the CLI."""
