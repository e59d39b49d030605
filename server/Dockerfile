# Two stages: build with the project's own dependency script, run on a slim Debian 12.
FROM debian:12 AS build
WORKDIR /src
COPY scripts/install-deps scripts/install-deps
RUN scripts/install-deps
COPY . .
RUN make build BUILD=/build

FROM debian:12-slim
RUN apt-get update && apt-get install -y --no-install-recommends \
      libmatio11 libbiosig3 libsqlite3-0 libpq5 libbullet3.24 liburdfdom-model3.0 libssl3 ca-certificates \
      libopencv-core406 libopencv-imgproc406 \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /build/bin/reach /usr/local/bin/reach
# The arm's URDF and the web client, where the binary looks for them (<prefix>/share/reach).
COPY --from=build /src/sim/urdf/ur5.urdf /usr/local/share/reach/urdf/ur5.urdf
COPY --from=build /build/web /usr/local/share/reach/web
RUN useradd --system --home /var/lib/reach reach && mkdir -p /var/lib/reach && chown reach /var/lib/reach
USER reach
WORKDIR /var/lib/reach
EXPOSE 8080
ENTRYPOINT []
CMD ["reach", "serve", "--bind", "0.0.0.0", "--port", "8080", "--db", "/var/lib/reach/reach.db"]
