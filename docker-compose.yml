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
    restart: unless-stopped
    stop_signal: SIGTERM
    stop_grace_period: 10s

volumes:
  reach-db:
