# One image for every part of the cluster in docker/compose.yaml: the service
# (API and viewer, `tilt serve`), the Dask scheduler and the Dask workers.
# Build from the repository root:
#   docker build -f docker/Dockerfile -t tilt .
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/home/tilt/.cache/numba

# An unprivileged user runs everything; /data holds the SQLite database (a volume).
RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin tilt \
 && mkdir -p /data \
 && chown tilt:tilt /data

WORKDIR /opt/tilt

# Dependencies first, from pyproject.toml alone, so a change to the code
# reuses this layer instead of downloading numpy, numba and the rest again.
COPY pyproject.toml README.md ./
RUN mkdir -p tiltcore app \
 && touch tiltcore/__init__.py app/__init__.py \
 && pip install . \
 && pip uninstall -y tilt \
 && rm -rf tiltcore app build

COPY tiltcore ./tiltcore
COPY app ./app
RUN pip install --no-deps . && rm -rf build

# Compile the search kernels now, as the user who runs them, into numba's
# cache: containers start warm instead of compiling on their first job.
USER tilt
RUN python -m tiltcore.warm

ENV TILT_HOST=0.0.0.0 \
    TILT_DB=/data/tilt.db
VOLUME ["/data"]
# 8000 API, 8080 viewer, 8786 Dask scheduler
EXPOSE 8000 8080 8786
CMD ["tilt", "serve"]
