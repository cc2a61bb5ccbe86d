# Dockerfile — polydepd and the polydep CLI in a slim Debian 12 image.
#
#   docker build -f deploy/Dockerfile --build-arg GIT_REV=$(git rev-parse --short=12 HEAD) -t polydep .
#   docker run -p 8080:8080 -v polydep-data:/var/lib/polydep polydep
#   docker run -v "$PWD/shards:/var/lib/polydep" polydep-cli ... (see deploy/k8s/precompute-job.yaml)
#
# NOT BUILT OR RUN IN THIS PROJECT'S CI: the development machines have no container engine. It is kept in
# step with deploy/polydepd.service by tests/api/test_deploy.c (binary path, database path, volume, USER).
# Build context: the repository root (deploy/Dockerfile.dockerignore keeps build outputs out).

# ---- build stage: compilers and the -dev packages ---------------------------------------------------
FROM debian:12 AS build
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        gcc make pkg-config libc6-dev \
        libmicrohttpd-dev libcjson-dev libsqlite3-dev libgsl-dev libcurl4-openssl-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
ARG GIT_REV=unknown
RUN make -j2 GIT_REV="$GIT_REV" build/polydepd build/polydep \
 && build/polydepd --version

# ---- runtime stage: only the shared libraries ---------------------------------------------------------
FROM debian:12-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        libmicrohttpd12 libcjson1 libsqlite3-0 libgsl27 libgslcblas0 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --user-group --home-dir /var/lib/polydep --shell /usr/sbin/nologin polydep \
 && install -d -o polydep -g polydep -m 0700 /var/lib/polydep
COPY --from=build /src/build/polydepd /src/build/polydep /usr/local/bin/
# The database (the map cache) lives on a volume, as StateDirectory=polydep does under systemd.
VOLUME ["/var/lib/polydep"]
WORKDIR /var/lib/polydep
USER polydep
EXPOSE 8080
STOPSIGNAL SIGTERM
# In a container the daemon listens on all interfaces; the unit keeps it on loopback behind nginx.
ENTRYPOINT ["/usr/local/bin/polydepd"]
CMD ["--listen", "0.0.0.0:8080", "--db", "/var/lib/polydep/polydep.db"]
