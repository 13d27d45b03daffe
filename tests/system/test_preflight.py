"""``sge run`` and ``sge launch`` check their arguments, folders and config files before they start any
process: a problem is one line on stderr and exit status 2."""

import shutil
import subprocess
import sys

import pytest

from app import cli
from app.launch_config import REPO
from app.launcher import _Child

FREE_ROUTER = ["--router-listen", "tcp/127.0.0.1:1"]  # never the shared 7447, should a check let one through


def run_sge(argv: list[str], capsys, monkeypatch) -> tuple[int, list[str]]:
    """``sge ARGV`` in this process, failing the test if it starts a process; its exit code and stderr lines."""
    monkeypatch.setattr(_Child, "spawn", lambda child: pytest.fail(f"started {child.spec.name}"))
    try:
        rc = cli.main(argv)
    except SystemExit as e:  # argparse's error
        rc = e.code
    return rc, capsys.readouterr().err.strip().splitlines()


@pytest.fixture
def a_file(tmp_path):
    path = tmp_path / "a_file"
    path.write_text("not a folder")
    return path


@pytest.mark.parametrize(
    "args,said",
    [
        (["--world", "campsu"], "--world: 'campsu' is neither a world (box, campus"),
        (["--world", "no/such/mesh.stl"], "neither a world"),
        (["--rtf", "0"], "argument --rtf: must be a number above 0, got 0"),
        (["--rtf", "inf"], "argument --rtf: must be a number above 0"),
        (["--budget", "-5"], "argument --budget: must be a number above 0, got -5"),
        (["--budget", "lots"], "argument --budget: expected a number, got 'lots'"),
        (["--seed", "-1"], "argument --seed: must be 0 or more, got -1"),
        (["--seed", "1.5"], "argument --seed: expected a whole number"),
        (["--robot", "a/b"], "argument --robot: 'a/b': a key chunk cannot be empty"),
        (["--planner", "greedy"], "argument --planner: invalid choice: 'greedy'"),
        (["--router-config", "no/such.json5"], "--router-config no/such.json5: no such file"),
        (["--planner", "frontier", "--remote", "sampler"], "--remote sampler: not a service of this mission"),
    ],
)
def test_sge_run_rejects_a_bad_argument_in_one_line(args, said, tmp_path, capsys, monkeypatch):
    rc, err = run_sge(["run", "--results", str(tmp_path / "r"), *args], capsys, monkeypatch)
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("sge run: ") and said in err[0], err


def test_sge_run_needs_a_results_folder_it_can_write(a_file, capsys, monkeypatch):
    rc, err = run_sge(["run", "--results", str(a_file / "r")], capsys, monkeypatch)
    assert (rc, err) == (2, [f"sge run: --results {a_file / 'r'}: cannot write there (Not a directory)"])
    rc, err = run_sge(["run", "--results", str(a_file)], capsys, monkeypatch)
    assert (rc, err) == (2, [f"sge run: --results {a_file}: a file, not a folder"])


@pytest.mark.parametrize(
    "args,said",
    [
        (["--max-seconds", "0"], "argument --max-seconds: must be a number above 0"),
        (["--restart-limit", "-1"], "argument --restart-limit: must be 0 or more"),
        (["--restart-window", "nan"], "argument --restart-window: must be a number above 0"),
        (["--router-listen", "localhost"], "argument --router-listen: expected <protocol>/<host>:<port>"),
        (["--services", "sampler,sampler"], "a service named twice"),
        (["--services", "sampler", "--zenoh-dir", "no/such/dir"], "no/such/dir/router.json5: no such file"),
    ],
)
def test_sge_launch_rejects_a_bad_argument_in_one_line(args, said, capsys, monkeypatch):
    rc, err = run_sge(["launch", *FREE_ROUTER, *args], capsys, monkeypatch)
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("sge launch: ") and said in err[0], err


@pytest.fixture
def config_dir(tmp_path):
    """A copy of deploy/config, to break one file of."""
    out = tmp_path / "config"
    shutil.copytree(REPO / "deploy/config", out)
    return out


@pytest.mark.parametrize(
    "file,text,said",
    [
        ("sampler.yaml", "roles:\n  ground: role: obstacle\n", "sampler.yaml:2:15: mapping values are not allowed here"),
        ("planner.yaml", "zenoh: [peer\nrobot: r\n", "planner.yaml:2:6: expected ',' or ']', but got ':'"),
        ("validator.yaml", "no_such_setting: 3\n", "validator.yaml: no_such_setting: Extra inputs are not permitted (got 3)"),
        ("odometry.yaml", "- a list\n", "odometry.yaml: expected a mapping at the top level, got list"),
        ("sim_bridge.yaml", "world: campsu\n",
         "sim_bridge.yaml: world: 'campsu' is neither a world (box, campus, forest_trail, mine, indoor) nor a mesh file"),
    ],
)
def test_sge_launch_checks_every_config_file_first(config_dir, file, text, said, capsys, monkeypatch):
    (config_dir / file).write_text(text)
    rc, err = run_sge(["launch", *FREE_ROUTER, "--config-dir", str(config_dir)], capsys, monkeypatch)
    assert rc == 2
    assert err == [f"sge launch: {config_dir}/{said}"]


def test_the_real_entry_point_exits_2_quickly_and_starts_nothing(tmp_path):
    out = subprocess.run([sys.executable, "-m", "app.cli", "run", "--world", "campsu", "--results", str(tmp_path / "r")],
                         capture_output=True, text=True, timeout=60, cwd=REPO)
    assert out.returncode == 2
    assert out.stderr.splitlines() == [
        "sge run: --world: 'campsu' is neither a world (box, campus, forest_trail, mine, indoor) nor a mesh file"]
    assert not (tmp_path / "r" / "services.log").exists()  # written once the services start
