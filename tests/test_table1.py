"""A tiny Table 1 run on the acrobot: outputs exist and agree with each other; resume and config checks."""

import csv
import json

import pytest


@pytest.fixture(scope="module")
def table1():
    from experiments import table1 as t1

    return t1


def _args(out, *extra):
    # env=acrobot (the state ball): plans solve within seconds there, so the solved trials' records are checked;
    # Table 1's default, the tip goal (env=acrobot_swingup), finds none in 3 s.
    return ["experiment=table1_smoke", "env=acrobot", "experiment.time_limit=3", "experiment.rollouts=6", f"out={out}",
            *extra]


def test_table1_tiny_run_outputs_consistent(tmp_path, table1, capsys):
    assert table1.main(_args(tmp_path)) == 0
    recs = {a: [json.loads(p.read_text()) for p in sorted((tmp_path / "trials" / a).glob("trial_*.json"))]
            for a in ("standard", "robust")}
    assert [len(v) for v in recs.values()] == [2, 2]
    for a, rs in recs.items():
        for r in rs:
            assert r["algorithm"] == a and r["env"] == "acrobot"
            if r["solved"]:
                # a solved trial has its plan and 6 rollouts of it; reached implies valid
                ro = r["rollouts"]
                assert r["num_rollouts"] == 6 and len(ro["valid"]) == 6
                assert len(ro["states"][0]) == len(r["path"]["actions"]) + 1
                assert all(v or not g for v, g in zip(ro["valid"], ro["reached"]))
                assert r["reached_rate"] == pytest.approx(sum(ro["reached"]) / 6)
                assert r["initial_solution_time"] <= 3.0 + 1.0
            else:
                assert r["num_rollouts"] == 0 and r["reached_rate"] is None
    # trials.csv has one row a trial, and table1.md shows the aggregates of table1.csv
    rows = list(csv.DictReader((tmp_path / "trials.csv").open()))
    assert len(rows) == 4 and {r["algorithm"] for r in rows} == {"standard", "robust"}
    summary = {r["algorithm"]: r for r in csv.DictReader((tmp_path / "table1.csv").open())}
    md = (tmp_path / "table1.md").read_text()
    assert "ROBUST (paper, 300 s)" in md and "| Validity Rate |" in md
    line = next(x for x in md.splitlines() if x.startswith("| Planning Solved Rate |"))
    cells = [c.strip() for c in line.strip("|").split("|")][1:]
    for a, cell in zip(("standard", "robust"), cells[:2]):
        assert cell == f"{float(summary[a]['solved_rate']):.2f}"
        n_solved = sum(r["solved"] for r in recs[a])
        assert float(summary[a]["solved_rate"]) == pytest.approx(n_solved / 2)
    assert cells[2:] == ["0.68", "0.64"]  # the paper's column
    assert (tmp_path / "fig3.png").stat().st_size > 0
    # A re-run skips the finished trials; another config in the same out is refused.
    before = {p: p.stat().st_mtime_ns for p in (tmp_path / "trials").rglob("trial_*.json")}
    assert table1.main(_args(tmp_path)) == 0
    assert before == {p: p.stat().st_mtime_ns for p in (tmp_path / "trials").rglob("trial_*.json")}
    assert table1.main(_args(tmp_path, "experiment.rollouts=7")) == 2
    assert "another config" in capsys.readouterr().err


def test_table1_deterministic_given_seed(tmp_path, table1):
    # 40 iterations end the search (on the tip goal it finds no solution), not the clock: a generous limit.
    args = ["experiment=table1_smoke", "experiment.time_limit=120", "experiment.rollouts=6",
            "experiment.algorithms=[standard]", "experiment.trials=1", "+experiment.planner.max_iterations=40"]
    for d in ("a", "b"):
        assert table1.main([*args, f"out={tmp_path / d}"]) == 0
    a, b = (json.loads((tmp_path / d / "trials" / "standard" / "trial_000.json").read_text()) for d in ("a", "b"))
    assert a["iterations"] == b["iterations"] and a["tree_size"] == b["tree_size"]
    assert a["path"] == b["path"]


def test_table1_bad_config(table1, tmp_path):
    assert table1.main(["models=nonsense"]) == 2
    assert table1.main(["experiment.algorithms=[mean_only]", f"out={tmp_path}"]) == 2
    assert table1.main(["models=acrobot_bnn", "models.transition=/nonexistent.msgpack", f"out={tmp_path}"]) == 2
    assert table1.main(["+experiment.by_algorithm.fastest.env.tau_max=1.0", f"out={tmp_path}"]) == 2
    assert table1.main(["+experiment.by_algorithm.robust.models.kind=gp", f"out={tmp_path}"]) == 2
    assert table1.main(["experiment.by_algorithm.robust.env.noiseless_candidate_fraction=2.0", f"out={tmp_path}"]) == 2


def test_table1_sst_column(tmp_path, table1):
    pytest.importorskip("ompl", reason="the SST peer needs ompl (pip install -e '.[peers]')")
    args = _args(tmp_path, "experiment.algorithms=[standard]", "experiment.trials=1", "experiment.sst=true",
                 "experiment.time_limit=3")
    assert table1.main(args) == 0
    rec = json.loads((tmp_path / "trials" / "sst" / "trial_000.json").read_text())
    assert rec["algorithm"] == "sst" and rec["seed"] == 0
    assert (rec["num_rollouts"] == 6) == bool(rec["solved"])
    head = (tmp_path / "table1.md").read_text().splitlines()[0]
    assert "| STANDARD | SST |" in head
    rows = list(csv.DictReader((tmp_path / "table1.csv").open()))
    assert [r["algorithm"] for r in rows] == ["standard", "sst"]
