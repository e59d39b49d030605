# SSVEP Reach as a container: the server with its SQLite database on a named volume and the
# web port published. Build context is the repository; the image builds with the same
# `scripts/install-deps` and CMake as a developer machine.
services:
  reach:
    build:
      context: .
      dockerfile: server/Dockerfile
    image: ssvep-reach:latest
    # The server binds 0.0.0.0 inside the container; the host publishes it on loopback only.
    command: ["reach", "serve", "--bind", "0.0.0.0", "--port", "8080", "--db", "/var/lib/reach/reach.db"]
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - reach-db:/var/lib/reach
      - ${REACH_DATA_DIR:-../shared/data}:/data:ro
    environment:
      REACH_DATA_DIR: /data
      # Browser origins allowed to open WebSockets besides the service's own (set it to the
      # proxy's https origin when the tls profile runs).
      REACH_ALLOWED_ORIGINS: ${REACH_ALLOWED_ORIGINS:-}
    restart: unless-stopped
    stop_signal: SIGTERM
    stop_grace_period: 10s

  # TLS termination for access from other machines: `docker-compose --profile tls up`.
  # The service keeps its loopback-only port; remote browsers use https://<host>:8443.
  tls-proxy:
    image: nginx:1.22
    profiles: ["tls"]
    depends_on: [reach]
    ports:
      - "8443:8443"
    volumes:
      - ./deploy/nginx-tls.conf:/etc/nginx/nginx.conf:ro
      - ./deploy/tls:/etc/nginx/tls:ro
    restart: unless-stopped

  # Several stations on one database: `REACH_PG_PASSWORD=... docker-compose --profile cluster up`
  # runs PostgreSQL, two servers (station-a, station-b) and a TLS proxy with one port per
  # station. Each server advertises its proxy address as its public URL, so a session's owner is
  # reached at the owner_url that GET /sessions lists and that a 409 session.elsewhere names.
  postgres:
    image: postgres:15
    profiles: ["cluster"]
    environment:
      POSTGRES_DB: reach
      POSTGRES_USER: reach
      POSTGRES_PASSWORD: ${REACH_PG_PASSWORD:-}  # required: the postgres image refuses to start without
    volumes:
      - reach-pg:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "reach", "-d", "reach"]
      interval: 2s
      retries: 30
    restart: unless-stopped

  reach-a: &station
    image: ssvep-reach:latest
    profiles: ["cluster"]
    depends_on:
      postgres: {condition: service_healthy}
    command: ["reach", "serve", "--bind", "0.0.0.0", "--port", "8080", "--var", "/var/lib/reach",
              "--server-id", "station-a", "--public-url", "https://${REACH_HOST:-reach.lab}:8444"]
    environment: &station_env
      REACH_DB: postgresql://reach:${REACH_PG_PASSWORD}@postgres:5432/reach
      REACH_DATA_DIR: /data
      REACH_ALLOWED_ORIGINS: https://${REACH_HOST:-reach.lab}:8444,https://${REACH_HOST:-reach.lab}:8445
    volumes:
      - reach-a-var:/var/lib/reach  # its recordings and, on the first start, admin.token
      - ${REACH_DATA_DIR:-../shared/data}:/data:ro
    restart: unless-stopped
    stop_signal: SIGTERM
    stop_grace_period: 10s

  reach-b:
    <<: *station
    command: ["reach", "serve", "--bind", "0.0.0.0", "--port", "8080", "--var", "/var/lib/reach",
              "--server-id", "station-b", "--public-url", "https://${REACH_HOST:-reach.lab}:8445"]
    environment: *station_env
    volumes:
      - reach-b-var:/var/lib/reach
      - ${REACH_DATA_DIR:-../shared/data}:/data:ro

  cluster-proxy:
    image: nginx:1.22
    profiles: ["cluster"]
    depends_on: [reach-a, reach-b]
    ports:
      - "8444:8444"
      - "8445:8445"
    volumes:
      - ./deploy/nginx-cluster.conf:/etc/nginx/nginx.conf:ro
      - ./deploy/tls:/etc/nginx/tls:ro
    restart: unless-stopped

volumes:
  reach-db:
  reach-pg:
  reach-a-var:
  reach-b-var:
