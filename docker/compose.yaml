# The tilt service on a closed Dask cluster: the API and viewer, a Dask
# scheduler, two Dask workers, and a volume for the SQLite database.
#
#   python3 -c "import secrets; print('admin admin', secrets.token_urlsafe(32))" > docker/tokens.txt
#   docker compose -f docker/compose.yaml up --build           # from the repository root
#   docker compose -f docker/compose.yaml up --scale worker=4  # more workers
#
# Only the API's port is published: API http://localhost:8000/api, viewer
# http://localhost:8000/viewer (its scene comes through the same port). The
# scheduler and the workers live on an internal network that nothing outside
# reaches; the service asks for the tokens in docker/tokens.txt (README, Service).
name: tilt

services:
  scheduler:
    image: tilt:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--no-dashboard"]
    networks: ["cluster"]

  worker:
    image: tilt:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
    # One planner run at a time per worker thread; the runs' memory caps are
    # the service's (TILT_JOB_MAX_MB) or a share of the worker's RAM.
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--memory-limit", "0", "--no-dashboard", "--preload", "tiltcore.runs.worker"]
    networks: ["cluster"]
    depends_on:
      - scheduler
    deploy:
      replicas: 2

  api:
    image: tilt:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["tilt", "serve"]
    environment:
      TILT_HOST: "0.0.0.0"
      TILT_PORT: "8000"
      TILT_DB: "/data/tilt.db"
      TILT_DASK_SCHEDULER: "tcp://scheduler:8786"
      TILT_API_TOKENS: "/run/secrets/tilt_tokens"
    secrets: ["tilt_tokens"]
    ports:
      - "8000:8000"
    networks: ["cluster", "public"]
    volumes:
      - "tilt-data:/data"
    depends_on:
      - scheduler
      - worker
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=3)"]
      interval: 30s
      timeout: 5s
      retries: 3
      start_period: 30s

networks:
  cluster:
    internal: true
  public: {}

secrets:
  tilt_tokens:
    file: ./tokens.txt

volumes:
  tilt-data: {}
