# osl-sitl: one image for the simulated boat (osl sitl) and the autonomy (osl mission).
# Build from the repository root:  docker build -f docker/Dockerfile -t osl-sitl .
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PIP_NO_CACHE_DIR=1 NUMBA_CACHE_DIR=/tmp/numba-cache MPLBACKEND=Agg
WORKDIR /opt/osl-sitl

COPY pyproject.toml README.md ./
COPY vehicle_model ./vehicle_model
COPY sitl ./sitl
COPY autonomy ./autonomy
COPY scenarios ./scenarios
RUN pip install '.[dask]' mavproxy \
    && useradd --create-home osl && mkdir -p /runs && chown osl /runs

USER osl
VOLUME ["/runs"]
ENTRYPOINT ["osl"]
CMD ["--help"]
