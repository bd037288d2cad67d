# terrain-lod image: build with the same install script CI uses, run slim as a non-root user.
#   docker build -f docker/Dockerfile -t terrain-lod .
#   docker run -p 8080:8080 -v terrain-data:/data terrain-lod
FROM debian:bookworm AS build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN bash scripts/install-deps.sh
COPY . .
RUN bash scripts/build.sh release && cmake --install build/release --prefix /opt/terrain-lod

FROM debian:bookworm-slim AS runtime
COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN bash /tmp/install-deps.sh runtime && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh \
 && useradd --system --create-home --uid 10001 terrain \
 && mkdir -p /data && chown terrain /data
COPY --from=build /opt/terrain-lod /opt/terrain-lod
USER terrain
# The heap terrain-lod would give itself by re-executing (terrain/mesh/huge_pages.h), set up front.
ENV GLIBC_TUNABLES=glibc.malloc.hugetlb=1
VOLUME /data
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=3s --start-period=10s CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
ENTRYPOINT ["/opt/terrain-lod/bin/terrain-lod"]
CMD ["serve", "--data", "/data", "--port", "8080", "--bind", "0.0.0.0"]
