"""The docker files, checked without an engine: every service runs a valid ``osl`` command."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from scenarios.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())


def test_compose_has_the_sitl_and_autonomy_services():
    assert {"sitl", "autonomy", "mavproxy"} <= set(COMPOSE["services"])
    assert COMPOSE["services"]["mavproxy"]["profiles"] == ["gcs"]
    assert "sitl" in COMPOSE["services"]["autonomy"]["depends_on"]


@pytest.mark.parametrize("service", ["sitl", "autonomy"])
def test_service_command_is_a_valid_osl_invocation(service):
    spec = COMPOSE["services"][service]
    assert spec.get("entrypoint") is None  # the image's entrypoint: osl
    args = build_parser().parse_args(spec["command"])
    assert args.command == {"sitl": "sitl", "autonomy": "mission"}[service]


def test_the_two_services_meet_on_the_same_ports():
    sitl = build_parser().parse_args(COMPOSE["services"]["sitl"]["command"])
    mission = build_parser().parse_args(COMPOSE["services"]["autonomy"]["command"])
    mav_port = sitl.mavlink[0].rsplit(":", 1)[1]
    assert mission.connect == f"udpout://sitl:{mav_port}"
    assert mission.sensor == f"socket://sitl:{sitl.sensor_out.rsplit(':', 1)[1]}"
    assert sitl.scenario == mission.field  # the mission flies the field part of the SITL's scenario


def test_dockerfile_installs_the_project_and_runs_osl():
    text = (ROOT / "docker" / "Dockerfile").read_text()
    assert 'ENTRYPOINT ["osl"]' in text
    for package in ("vehicle_model", "sitl", "autonomy", "scenarios"):
        assert f"COPY {package} ./{package}" in text
