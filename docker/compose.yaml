# docker compose -f docker/compose.yaml up --build
services:
  terrain-lod:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "8080:8080"
    volumes:
      - terrain-data:/data
    environment:
      TERRAIN_LOD_TOKEN: ${TERRAIN_LOD_TOKEN:-}
    restart: unless-stopped
volumes:
  terrain-data:
