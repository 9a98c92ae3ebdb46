# The Panoptes image, built in stages on Debian 12 (docs/deploy.md).
#   build      the packages of deploy/setup.sh; compiles the nodes and tools
#   mosquitto  Debian's MQTT broker, for the alarm node's MQTT sink
#   run        (default) the binaries, only the libraries they link, a non-root user
# From the repository root:
#   docker build -f deploy/Dockerfile -t panoptes:latest .
#   docker build -f deploy/Dockerfile --target mosquitto -t panoptes-mosquitto:latest .
# or `docker-compose -f deploy/docker-compose.yml build`.

ARG DEBIAN=debian:12

# ---------------------------------------------------------------- build
FROM ${DEBIAN} AS build
# Exactly the package list of deploy/setup.sh (tests/deploy fails when the
# two differ), so the image is built with what developers and CI build with.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      build-essential cmake ninja-build pkg-config git \
      libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools \
      cyclonedds-dev cyclonedds-tools \
      libopencv-dev libprotobuf-dev protobuf-compiler \
      libspdlog-dev libfmt-dev \
      libgtest-dev libgmock-dev googletest libbenchmark-dev \
      libcurl4-openssl-dev libmosquitto-dev mosquitto \
      libcpp-httplib-dev libssl-dev openssl zlib1g-dev \
      iproute2 procps docker-compose \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . /src
# The build type CI tests; tests are not built; debug info stripped.
RUN cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBUILD_TESTING=OFF \
 && cmake --build /build --target camera_node tracker_node fusion_node alarm_node console_node panoptes panoptes_site \
 && strip --strip-debug /build/bin/camera_node /build/bin/tracker_node /build/bin/fusion_node \
      /build/bin/alarm_node /build/bin/console_node /build/bin/panoptes /build/bin/panoptes_site

# ---------------------------------------------------------------- mosquitto
FROM ${DEBIAN}-slim AS mosquitto
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends mosquitto \
 && rm -rf /var/lib/apt/lists/*
USER mosquitto
# Without a configuration file mosquitto 2 listens on loopback only.
CMD ["mosquitto", "-p", "1883"]

# ---------------------------------------------------------------- run
FROM ${DEBIAN}-slim AS run
# The packages of the shared libraries the binaries link (readelf -d, then
# dpkg -S; tests/deploy checks the list against the build); apt brings
# their own dependencies (FFmpeg for OpenCV's video I/O, iceoryx for
# Cyclone DDS). ca-certificates: https webhooks.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libfastrtps2.9 libfastcdr1 libddsc0debian \
      libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 \
      libopencv-videoio406 libopencv-video406 libopencv-calib3d406 \
      libprotobuf32 libspdlog1.10 libfmt9 libcurl4 libmosquitto1 libstdc++6 libgcc-s1 libc6 \
      libcpp-httplib0.11 libssl3 libcrypt1 zlib1g \
      ca-certificates \
 && rm -rf /var/lib/apt/lists/*
# The nodes run as this user; docker-compose may run them under other ids
# (PANOPTES_UID), so the claims folder is open to all (sticky, like /tmp).
RUN groupadd --system --gid 10001 panoptes \
 && useradd --system --uid 10001 --gid panoptes --home-dir /var/lib/panoptes --create-home \
      --shell /usr/sbin/nologin panoptes \
 && install -d -m 1777 /var/lib/panoptes/claims \
 && install -d -o panoptes -g panoptes /data
COPY --from=build /build/bin/camera_node /build/bin/tracker_node /build/bin/fusion_node \
     /build/bin/alarm_node /build/bin/console_node /build/bin/panoptes /build/bin/panoptes_site /usr/local/bin/
COPY deploy/dds/ /etc/panoptes/dds/
USER panoptes
WORKDIR /var/lib/panoptes
CMD ["panoptes", "--help"]
