import re

import numpy as np
import pytest

from services.planner import cli
from services.planner.tsplib import (
    TsplibError,
    parse_instance,
    read_instance,
    read_optima,
    read_tour,
    tour_length,
)
from tests.planner.conftest import TSPLIB

LAST_LINE = re.compile(r"^length=(\d+) time_ms=(\d+\.\d) startup_ms=(\d+\.\d) nodes=(\d+) closed=(true|false)$")
SMALL = """NAME : square
TYPE : TSP
DIMENSION : 4
EDGE_WEIGHT_TYPE : EUC_2D
NODE_COORD_SECTION
1 0 0
2 3 0
3 3 4
4 0 4
EOF
"""


@pytest.mark.parametrize("name", ["eil51", "berlin52", "kroA100"])
def test_optimal_tours_have_the_published_length(name):
    instance = read_instance(TSPLIB / f"{name}.tsp")
    tour = read_tour(TSPLIB / f"{name}.opt.tour")
    assert sorted(tour.tolist()) == list(range(len(instance.coords)))
    assert tour_length(instance.distances(), tour) == read_optima(TSPLIB / "optimal-lengths.txt")[name]


def test_euc_2d_rounding():
    instance = parse_instance(SMALL.replace("3 3 4", "3 3.4 4.4"))
    assert instance.distances()[1, 2] == 4  # nint(sqrt(0.16 + 19.36)) = nint(4.418)
    assert instance.name == "square"


@pytest.mark.parametrize(
    "text, message",
    [
        (SMALL.replace("EUC_2D", "GEO"), "unsupported EDGE_WEIGHT_TYPE 'GEO'"),
        (SMALL.replace("EDGE_WEIGHT_TYPE : EUC_2D\n", ""), "unsupported EDGE_WEIGHT_TYPE None"),
        (SMALL.replace("4 0 4\n", ""), "1 of 4 nodes have no coordinates"),
        (SMALL.replace("3 3 4", "3 three 4"), "bad coordinate line"),
        (SMALL.replace("DIMENSION : 4", "DIMENSION : four"), "DIMENSION"),
        (SMALL.replace("NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION"), "unsupported EDGE_WEIGHT_SECTION"),
        ("hello world\n", "expected 'KEY : VALUE'"),
    ],
)
def test_malformed_files_get_a_clear_error(text, message):
    with pytest.raises(TsplibError, match=re.escape(message)):
        parse_instance(text)


def test_cli_solves_eil51_near_the_optimum(capsys):
    # a solution budget, not the wall clock, so that a busy test machine gets the same answer
    assert cli.main(["solve", str(TSPLIB / "eil51.tsp"), "--closed", "--solution-limit", "30"]) == 0
    match = LAST_LINE.match(capsys.readouterr().out.splitlines()[-1])
    assert match, "the last line keeps its stable form"
    length, _, _, nodes, closed = match.groups()
    assert nodes == "51" and closed == "true"
    assert 426 <= int(length) <= 426 * 1.05


def test_cli_time_limited_run_keeps_the_last_line(capsys):
    assert cli.main(["solve", str(TSPLIB / "eil51.tsp"), "--closed", "--time-limit-ms", "50"]) == 0
    length, time_ms, _, nodes, closed = LAST_LINE.match(capsys.readouterr().out.splitlines()[-1]).groups()
    assert nodes == "51" and closed == "true" and 0 < float(time_ms) < 1000  # the solve, start-up apart
    assert 426 <= int(length) <= 426 * 1.3  # even a starved CPU returns at least the insertion tour


def test_cli_open_path_and_tour(capsys, tmp_path):
    path = tmp_path / "square.tsp"
    path.write_text(SMALL)
    assert cli.main(["solve", str(path), "--open", "--show-tour"]) == 0
    lines = capsys.readouterr().out.splitlines()
    tour = [int(v) for v in lines[0].removeprefix("tour=").split()]
    assert tour[0] == 1 and sorted(tour) == [1, 2, 3, 4]
    assert LAST_LINE.match(lines[-1]).group(1) == "10"  # 3 + 4 + 3, no way back
    assert lines[-1].endswith("closed=false")


def test_cli_reports_bad_files(capsys, tmp_path):
    path = tmp_path / "geo.tsp"
    path.write_text(SMALL.replace("EUC_2D", "GEO"))
    assert cli.main(["solve", str(path)]) == 2
    assert "unsupported EDGE_WEIGHT_TYPE 'GEO'" in capsys.readouterr().err
    assert cli.main(["solve", str(tmp_path / "missing.tsp")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_distances_are_symmetric_integers():
    d = read_instance(TSPLIB / "berlin52.tsp").distances()
    assert d.dtype == np.int64 and (d == d.T).all() and (np.diag(d) == 0).all()


def test_cli_bench_reports_every_instance_against_its_optimum(capsys):
    assert cli.main(["bench", str(TSPLIB), "--closed", "--solution-limit", "30"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    optima = read_optima(TSPLIB / "optimal-lengths.txt")
    rows = {line.split()[0]: dict(f.split("=") for f in line.split()[1:]) for line in lines[:-1]}
    assert rows.keys() == optima.keys()
    assert all(int(r["length"]) >= optima[name] for name, r in rows.items())  # no tour beats the optimum
    gaps = [float(r["gap"].rstrip("%")) for r in rows.values()]
    last = dict(f.split("=") for f in lines[-1].split())
    assert float(last["worst_gap"]) == max(gaps) and last["instances"] == str(len(optima))


def test_cli_bench_needs_instances_with_optima(capsys, tmp_path):
    (tmp_path / "optimal-lengths.txt").write_text("absent : 10\n")
    assert cli.main(["bench", str(tmp_path)]) == 2
    assert "no *.tsp" in capsys.readouterr().err
