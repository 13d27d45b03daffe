"""docker-compose.yml, the GPU compose file, the Dockerfile and the Zenoh configs, checked without a Docker engine.

The launcher and compose describe the same processes with the same commands: both come from
app/services.py through app/launch_config.py, and these tests fail when the files drift from it.
"""

import importlib.util
import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest
import yaml
import zenoh

from app import launch_config as lc
from app.services import EXTRAS, ROUTER, SERVICES, spec

COMPOSE = yaml.safe_load((lc.REPO / "docker-compose.yml").read_text())["services"]
GPU_COMPOSE = yaml.safe_load((lc.REPO / "deploy/docker-compose.gpu.yml").read_text())["services"]
ALL = [(f"compose:{name}", svc) for name, svc in COMPOSE.items()] + [(f"gpu:{n}", s) for n, s in GPU_COMPOSE.items()]


def has_entry_point(module: str) -> bool:
    """``python -m <module>`` would run something of ours: a package with __main__, or a module with a main guard."""
    try:
        found = importlib.util.find_spec(module)
    except ModuleNotFoundError:
        return False
    if found is None or found.origin is None:
        return False
    if found.submodule_search_locations is not None:
        return importlib.util.find_spec(f"{module}.__main__") is not None
    return 'if __name__ == "__main__":' in Path(found.origin).read_text()


def process_of(svc: dict):
    return spec(svc["labels"]["sge.service"])


def container_paths(argv: list[str]) -> list[str]:
    return [a for a in argv if a.startswith(lc.CONTAINER_CONFIG_DIR)]


def test_compose_runs_every_service_of_the_table_and_a_router():
    names = {svc["labels"]["sge.service"] for svc in COMPOSE.values()}
    assert names == set(SERVICES) | set(EXTRAS)
    assert set(SERVICES) <= set(COMPOSE)


@pytest.mark.parametrize("name,svc", ALL, ids=[n for n, _ in ALL])
def test_compose_command_is_the_launchers_argv(name, svc):
    service = process_of(svc)
    [native] = [p.argv for p in lc.topology([service.name]) if p.name == service.name]
    assert svc["command"] == lc.to_container(list(native)) == lc.container_command(service)


@pytest.mark.parametrize("name,svc", ALL, ids=[n for n, _ in ALL])
def test_commands_are_our_entry_points_and_their_files_exist(name, svc):
    health = svc["healthcheck"]["test"]
    assert health[0] == "CMD" and health[1:] == lc.healthcheck_command(process_of(svc))
    for argv in (svc["command"], health[1:]):
        assert argv[:2] == ["python", "-m"]
        assert has_entry_point(argv[2]), f"{name}: {argv[2]} is not an entry point of this repository"
        for path in container_paths(argv):
            assert lc.to_native_path(path).is_file(), f"{name}: {path} has no file in the repository"


def test_one_image_core_services_without_profile_and_the_profiles():
    assert {(svc["image"], svc["build"]["dockerfile"]) for svc in COMPOSE.values()} == {("sge:latest", "deploy/Dockerfile")}
    for name, svc in COMPOSE.items():
        service = process_of(svc)
        expected = ["gpu"] if name == "segmentation-gpu" else [service.profile] if service.profile else None
        assert svc.get("profiles") == expected, name
    assert {p for svc in COMPOSE.values() for p in svc.get("profiles", [])} == {"sim", "viz", "gpu", "baseline", "record", "ros2"}
    gpu = COMPOSE["segmentation-gpu"]["deploy"]["resources"]["reservations"]["devices"][0]
    assert gpu["driver"] == "nvidia" and "gpu" in gpu["capabilities"]


def test_services_are_clients_of_the_router():
    router = COMPOSE["router"]
    assert router["ports"] == [f"127.0.0.1:{lc.ROUTER_PORT}:{lc.ROUTER_PORT}"] and "depends_on" not in router
    for name, svc in COMPOSE.items():
        if name != "router":
            assert svc["environment"] == lc.container_env(process_of(svc)), name
            assert svc["depends_on"] == {"router": {"condition": "service_healthy"}}, name


def test_dockerfile_builds_one_image_offline_with_the_config_mapping():
    text = (lc.REPO / "deploy/Dockerfile").read_text()
    assert re.search(r"^ARG BASE_IMAGE=python:3\.11-slim$", text, re.M)
    assert re.findall(r"^FROM (\S+)", text, re.M) == ["${BASE_IMAGE}", "${BASE_IMAGE}"]
    assert "PIP_NO_INDEX=1" in text and "COPY deploy/wheelhouse /wheels" in text and "torch" not in text
    packages = tomllib.loads((lc.REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]
    for package in (p.rstrip("*") for p in packages["include"]):
        assert f"COPY {package} /src/{package}\n" in text, f"the image lacks {package}"
    assert f"COPY {lc.NATIVE_CONFIG_DIR} {lc.CONTAINER_CONFIG_DIR}\n" in text
    assert f"COPY {lc.NATIVE_ZENOH_DIR} {lc.CONTAINER_ZENOH_DIR}\n" in text


def test_the_image_runs_as_a_user_that_owns_every_folder_it_writes():
    text = (lc.REPO / "deploy/Dockerfile").read_text()
    final = text[text.rindex("FROM ") :]
    env = dict(re.findall(r"(\w+)=(\S+)", final[final.index("ENV ") : final.index("RUN ")]))
    owned = re.search(r"chown -R sge:sge (.+)", final).group(1).split()
    for folder in (env["HOME"], env["NUMBA_CACHE_DIR"], env["MPLCONFIGDIR"], lc.CONTAINER_STATE_DIR):
        assert any(folder == o or folder.startswith(o + "/") for o in owned), folder
    assert re.search(r"^USER sge$", final, re.M) and "RUN python -m app.warm" in final.split("USER sge")[1]
    assert re.search(r"^WORKDIR /var/lib/sge$", final, re.M)  # results/... defaults land on the volumes


FILES = [["docker-compose.yml"], ["deploy/docker-compose.gpu.yml"], ["docker-compose.yml", "deploy/docker-compose.secure.yml"]]


@pytest.mark.parametrize("path", ["docker-compose.yml", "deploy/docker-compose.gpu.yml", "deploy/docker-compose.secure.yml"])
def test_compose_files_have_only_keys_docker_compose_1_29_accepts(path):
    top = yaml.safe_load((lc.REPO / path).read_text())
    assert {k for k in top if not k.startswith("x-")} <= {"services", "volumes", "networks"}, path


@pytest.mark.skipif(shutil.which("docker-compose") is None, reason="Debian's docker-compose is not installed")
@pytest.mark.parametrize("files", FILES, ids=["+".join(f) for f in FILES])
def test_docker_compose_1_29_reads_the_file(files):
    done = subprocess.run(["docker-compose", *(a for f in files for a in ("-f", f)), "config", "-q"], cwd=lc.REPO,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_state_and_results_are_on_named_volumes():
    volumes = yaml.safe_load((lc.REPO / "docker-compose.yml").read_text())["volumes"]
    assert set(volumes) == {"state", "results"}
    for name, svc in COMPOSE.items():
        assert {"state:/var/lib/sge/state", "results:/var/lib/sge/results"} <= set(svc["volumes"]), name
        for key, value in svc.get("environment", {}).items():
            if key.endswith("_STATE_DIR"):
                assert value.startswith(lc.CONTAINER_STATE_DIR + "/"), name


def test_gpu_box_runs_segmentation_alone_over_mutual_tls():
    [(name, svc)] = GPU_COMPOSE.items()
    assert name == "segmentation" and svc["labels"]["sge.service"] == "segmentation"
    env = svc["environment"]
    assert env["SGE_SEGMENTATION_ZENOH__MODE"] == "client" and "tls/" in env["SGE_SEGMENTATION_ZENOH__CONNECT"]
    tls_paths = [v for k, v in env.items() if "__TLS__" in k and v.startswith("/")]
    assert len(tls_paths) == 3 and all(p.startswith("/etc/sge/tls/") for p in tls_paths)
    assert "./tls:/etc/sge/tls:ro" in svc["volumes"]
    assert not list((lc.REPO / "deploy/tls").glob("*.pem")), "certificates must not be in the repository"


def expand(value: str) -> str:
    """Compose's ${VAR:-default} with no such variable set."""
    return re.sub(r"\$\{[A-Z_]+:-([^}]*)\}", r"\1", value)


SERVICE_ENTRIES = [(n, s) for n, s in ALL if process_of(s).name != ROUTER.name]


@pytest.mark.parametrize("name,svc", SERVICE_ENTRIES, ids=[n for n, _ in SERVICE_ENTRIES])
def test_config_file_is_accepted_natively_and_with_the_compose_environment(name, svc, monkeypatch):
    service = process_of(svc)
    cls, path = service.config_class, lc.REPO / lc.NATIVE_CONFIG_DIR / f"{service.name}.yaml"
    native = cls.load(path)
    assert native.zenoh.mode == "peer" and native.zenoh.connect == [lc.NATIVE_ROUTER_LISTEN]
    assert native.zenoh.listen == ["tcp/127.0.0.1:0"]
    for key, value in svc["environment"].items():
        monkeypatch.setenv(key, expand(str(value)))
    behind_router = cls.load(path)
    assert behind_router.zenoh.mode == "client" and behind_router.zenoh.listen == []
    assert behind_router.zenoh.connect == [expand(svc["environment"][f"SGE_{service.name.upper()}_ZENOH__CONNECT"])[2:-2]]
    if name.startswith("gpu:"):
        tls = behind_router.zenoh.tls
        assert tls.enable_mtls and str(tls.root_ca_certificate).startswith("/etc/sge/tls/")


@pytest.mark.parametrize(
    "name,mode,listen,connect",
    [
        ("peer-loopback", "peer", ["tcp/127.0.0.1:0"], [lc.NATIVE_ROUTER_LISTEN]),
        ("router", "router", [f"tcp/0.0.0.0:{lc.ROUTER_PORT}"], []),
        ("client", "client", None, [f"tcp/router:{lc.ROUTER_PORT}"]),
    ],
)
def test_zenoh_configs_load_and_keep_multicast_scouting_off(name, mode, listen, connect):
    config = zenoh.Config.from_file(str(lc.REPO / f"deploy/zenoh/{name}.json5"))
    assert yaml.safe_load(config.get_json("mode")) == mode
    assert yaml.safe_load(config.get_json("scouting/multicast/enabled")) is False
    assert yaml.safe_load(config.get_json("connect/endpoints")) == connect
    if listen is not None:
        assert yaml.safe_load(config.get_json("listen/endpoints")) == listen


SECURE = yaml.safe_load((lc.REPO / "deploy/docker-compose.secure.yml").read_text())["services"]
TLS_SOURCE = "${SGE_TLS_DIR:-./deploy/tls}"


def test_the_secure_override_gives_the_router_mutual_tls_and_access_control():
    router = SECURE["router"]
    config_path = router["command"][-1]
    assert router["command"][:-1] == lc.container_command(ROUTER)[:-1]
    assert lc.to_native_path(config_path) == lc.REPO / "deploy/zenoh/router-secure.json5"
    assert router["ports"] == ["7448:7448"]
    assert router["volumes"] == [f"{TLS_SOURCE}/{f}:/etc/sge/tls/{f}:ro" for f in ("ca.pem", "router-cert.pem", "router-key.pem")]
    config = zenoh.Config.from_file(str(lc.to_native_path(config_path)))
    listen = yaml.safe_load(config.get_json("listen/endpoints"))
    assert [e for e in listen if e.startswith("tcp/")] == [f"tcp/127.0.0.1:{lc.ROUTER_PORT}"], "plain TCP beyond loopback"
    assert yaml.safe_load(config.get_json("access_control/default_permission")) == "deny"


@pytest.mark.parametrize("name", [n for n in COMPOSE if n != ROUTER.name])
def test_the_secure_override_joins_each_service_with_its_own_certificate_only(name, monkeypatch):
    service = process_of(COMPOSE[name])
    svc = SECURE[name]
    assert svc["volumes"] == [f"{TLS_SOURCE}/ca.pem:/etc/sge/tls/ca.pem:ro",
                              f"{TLS_SOURCE}/{service.name}-cert.pem:/etc/sge/tls/cert.pem:ro",
                              f"{TLS_SOURCE}/{service.name}-key.pem:/etc/sge/tls/key.pem:ro"]
    for key, value in {**COMPOSE[name]["environment"], **svc["environment"]}.items():
        monkeypatch.setenv(key, expand(str(value)))
    zenoh_settings = service.config_class.load(lc.REPO / lc.NATIVE_CONFIG_DIR / f"{service.name}.yaml").zenoh
    assert zenoh_settings.mode == "client" and zenoh_settings.connect == ["tls/router:7448"]
    tls = zenoh_settings.tls
    assert tls.enable_mtls and (str(tls.root_ca_certificate), str(tls.certificate), str(tls.private_key)) == (
        "/etc/sge/tls/ca.pem", "/etc/sge/tls/cert.pem", "/etc/sge/tls/key.pem")
