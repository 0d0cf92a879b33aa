# Remora study service.
#   docker build -t remora .
#   docker run -p 8080:8080 -e REMORA_API_TOKEN=change-me -v remora-data:/data remora
# The server refuses a non-loopback bind without REMORA_API_TOKEN, so the token is required here.

# --- build -------------------------------------------------------------------
FROM rust:1-bookworm AS build
WORKDIR /src
# dependencies first, so source edits do not rebuild them
COPY Cargo.toml Cargo.lock ./
RUN mkdir -p src && echo 'fn main() {}' > src/main.rs && touch src/lib.rs \
    && cargo build --release --locked --bin remora || true
COPY . .
RUN touch src/main.rs src/lib.rs \
    && cargo build --release --locked --bin remora \
    && strip target/release/remora

# --- runtime -----------------------------------------------------------------
FROM debian:bookworm-slim
RUN apt-get update \
    && apt-get install -y --no-install-recommends ca-certificates curl \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --home-dir /data --shell /usr/sbin/nologin remora \
    && mkdir -p /data && chown remora:remora /data
COPY --from=build /src/target/release/remora /usr/local/bin/remora
COPY --from=build /src/examples /usr/share/remora/examples
COPY --from=build /src/benches/data /usr/share/remora/benches
USER remora
WORKDIR /data
VOLUME ["/data"]
EXPOSE 8080
ENV REMORA_LOG=info REMORA_BENCH_DATA=/usr/share/remora/benches
HEALTHCHECK --interval=30s --timeout=3s --start-period=10s --retries=3 \
    CMD curl -fsS http://127.0.0.1:8080/readyz || exit 1
ENTRYPOINT ["remora"]
CMD ["serve", "--bind", "0.0.0.0:8080", "--db", "sqlite:///data/remora.db"]
