# osl-sitl: one image for the simulated boat (osl sitl) and the autonomy (osl mission).
# Build from the repository root:  docker build -f docker/Dockerfile -t osl-sitl .
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PIP_NO_CACHE_DIR=1 NUMBA_CACHE_DIR=/opt/osl-sitl/numba-cache MPLBACKEND=Agg
WORKDIR /opt/osl-sitl

COPY pyproject.toml README.md ./
COPY vehicle_model ./vehicle_model
COPY sitl ./sitl
COPY autonomy ./autonomy
COPY scenarios ./scenarios
# the belief's numba kernels are compiled here, into the image: the boat's first mission starts warm
RUN pip install '.[dask]' mavproxy \
    && osl mission --warm-up \
    && useradd --create-home osl && mkdir -p /runs && chown osl /runs && chown -R osl "$NUMBA_CACHE_DIR"

USER osl
VOLUME ["/runs"]
ENTRYPOINT ["osl"]
CMD ["--help"]
