# SITL mission in containers: the simulated boat and the autonomy as two services, talking
# MAVLink over UDP and the conductivity probe over TCP, exactly as on the real boat except
# for the URLs (see the README's hardware section).
#
#   docker compose -f docker/compose.yaml up --build            # mission on mondego, logs in ./runs
#   docker compose -f docker/compose.yaml --profile gcs up      # plus a MAVProxy relay to the host's UDP 14550
name: osl-sitl

x-image: &image
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: osl-sitl:latest
  volumes:
    - ../runs:/runs

services:
  sitl:
    <<: *image
    # listens: the autonomy (and the optional relay) connect to it, whichever starts first
    command: ["sitl", "--scenario", "mondego", "--speed", "1",
              "--mavlink", "udpin://0.0.0.0:14540",
              "--gcs", "udpin://0.0.0.0:14551",
              "--sensor-out", "tcp://0.0.0.0:5760",
              "--log", "/runs/sitl"]
    expose: ["14540/udp", "14551/udp", "5760/tcp"]

  autonomy:
    <<: *image
    depends_on: [sitl]
    # on the boat: --connect serial:///dev/ttyACM0:921600 --sensor /dev/ttyUSB0 (README, hardware)
    command: ["mission", "--connect", "udpout://sitl:14540",
              "--sensor", "socket://sitl:5760",
              "--strategy", "hybrid", "--field", "mondego",
              "--log", "/runs/mission"]

  mavproxy:
    <<: *image
    profiles: ["gcs"]
    entrypoint: ["mavproxy.py"]
    command: ["--master=udpout:sitl:14551", "--out=udpout:host.docker.internal:14550",
              "--daemon", "--non-interactive", "--state-basedir=/runs/mavproxy"]
    extra_hosts: ["host.docker.internal:host-gateway"]
