# chuted in a container: built on Debian 12 with the same packages and cmake steps as
# scripts/setup.sh (uPlot for the dashboard from npm, locked in server/dashboard), run with
# the data directory (event log, results, checkpoints) as a volume.
#
#   docker build -f docker/Dockerfile -t chuted .
#   head -c 32 /dev/urandom | base64 > token && chmod 644 token
#   docker run -p 127.0.0.1:8080:8080 -v chute-data:/data -v "$PWD/token:/run/secrets/chute-token:ro" chuted
#   CHUTE_TOKEN=$(cat token) chute submit examples/small.json --wait
#
# Inside the container chuted listens on 0.0.0.0, so it requires the bearer token in
# /run/secrets/chute-token (it refuses to start without one). The dashboard at
# http://127.0.0.1:8080/ loads without it and asks for it. SIGTERM (docker stop)
# checkpoints running jobs; they resume when the container starts again.
# docker/test.sh (ctest: docker_image_builds_and_answers_health) builds and runs this.

FROM debian:12 AS build
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      cmake ninja-build g++ pkgconf libhdf5-dev hdf5-tools libeigen3-dev libcpp-httplib-dev \
      nlohmann-json3-dev libgtest-dev libsqlite3-dev nodejs npm \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
# the dashboard's charting library, as locked (node_modules stays out of the context)
COPY server/dashboard/package.json server/dashboard/package-lock.json server/dashboard/
RUN npm ci --prefix server/dashboard --no-audit --no-fund --loglevel=error
COPY . .
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCHUTE_BUILD_TESTS=OFF -DCHUTE_BUILD_BENCH=OFF \
 && cmake --build build --target chuted chute

FROM debian:12-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libcpp-httplib0.11 libsqlite3-0 libhdf5-103-1 libhdf5-cpp-103-1 libgomp1 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --home-dir /data --shell /usr/sbin/nologin chute \
 && mkdir -p /data && chown chute /data
COPY --from=build /src/build/server/chuted /src/build/client/chute /usr/local/bin/
USER chute
VOLUME /data
EXPOSE 8080
ENV OMP_WAIT_POLICY=passive
ENTRYPOINT ["chuted", "--data", "/data"]
CMD ["--listen", "0.0.0.0:8080", "--token-file", "/run/secrets/chute-token"]
