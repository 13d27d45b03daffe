"""The sampler's configuration: paper defaults, the simulator's role table, the YAML shorthand."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from pydantic import ValidationError

from schemas.classes import CLASSES
from services.sampler.config import SamplerConfig

ROLES = Path(__file__).parents[2] / "deploy" / "config" / "sampler_roles.yaml"


def test_paper_defaults_and_the_simulator_roles():
    c = SamplerConfig()
    assert (c.c_a, c.c_b, c.c_c, c.c_d, c.m) == (3.0, 5.0, 0.2, 8.0, 8)
    assert c.distance_metric == "opencv_l2"
    by_role = {}
    for name, role in c.roles.items():
        by_role.setdefault(role.role, set()).add(name)
    assert by_role == {
        "traversable": {"ground", "trail", "tunnel_floor"},
        "baseline": {"grass", "vegetation"},
        "obstacle": {"mud", "rock", "wall", "door", "tree_trunk", "ceiling"},
        "interest": {"sign"},
        "ignore": {"none"},
    }
    assert set(c.roles) == set(CLASSES)


def test_the_deploy_roles_file_is_the_default_table():
    assert SamplerConfig.load(ROLES).roles == SamplerConfig().roles


def test_shorthand_partial_updates_and_rejections():
    c = SamplerConfig(roles={"floor": "traversable", "lava": {"role": "obstacle", "c_b": 9}})
    assert c.roles["floor"].role == "traversable" and c.roles["lava"].c_b == 9
    partial = SamplerConfig(roles={"trail": {"role": "traversable", "interest": True}})
    assert partial.roles["trail"].is_interest and partial.roles["ground"].role == "traversable"
    assert set(partial.roles) == set(CLASSES)  # the rest of the simulator's table is kept
    favour = SamplerConfig().updated({"roles": {"trail": {"interest": True}}})
    assert favour.roles["trail"].role == "traversable" and favour.roles["trail"].is_interest
    for bad in ({"c_c": -1.0}, {"c_a": float("nan")}, {"roles": {"ground": "lava"}}, {"m": 0}, {"mode": "greedy"},
                {"distance_metric": "euclidean"}):
        with pytest.raises(ValidationError):
            SamplerConfig().updated(bad)


def test_the_service_prints_its_effective_configuration():
    out = subprocess.run([sys.executable, "-m", "services.sampler", "--config", str(ROLES), "--dump-config"],
                         capture_output=True, text=True, timeout=60, cwd=Path(__file__).parents[2])
    assert out.returncode == 0, out.stderr
    assert yaml.safe_load(out.stdout)["roles"]["sign"]["role"] == "interest"
