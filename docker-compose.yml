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

volumes:
  reach-db:
