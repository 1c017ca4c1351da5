"""A report of any gymnasium id: a task without score references gets every section that needs none, and the
aggregate says, in one line, which tasks it leaves out and why (it crashed in pandas' arithmetic on the empty
normalised frame)."""

from conftest import SMALL_NETS, suite_cli

EXPERIMENT = """
profile = {{ name = "pendulum", extends = "smoke", budgets = {{ "Pendulum-v1" = 400 }} }}
compare = {compare}
[[matrix]]
envs = ["Pendulum-v1"]
methods = {methods}
"""


def test_an_experiment_on_a_task_without_score_references_is_reported(tmp_path):
    for name, methods, compare in (("both", '["td3", "ddpg"]', '[["td3", "ddpg"]]'), ("alone", '["td3"]', "[]")):
        experiment = tmp_path / f"{name}.toml"
        experiment.write_text(EXPERIMENT.format(methods=methods, compare=compare))
        suite_cli("run", "--all", "--experiment", str(experiment), "--results", str(tmp_path / "r"), "--workers", "2",
                  "--set", *SMALL_NETS, check=True)
        report = suite_cli("report", "--experiment", str(experiment), "--results", str(tmp_path / "r"),
                           "--out", str(tmp_path / name))
        assert report.returncode == 0 and "Traceback" not in report.stderr, report.stderr
        readme = (tmp_path / name / "README.md").read_text()
        assert "No aggregate: normalising a final score needs a task's fixed 0 and 1 points" in readme
        assert "has none for Pendulum" in readme and "| TD3 |" in readme
        assert not (tmp_path / name / "fig_aggregate.png").exists()
        assert "## Figures" not in readme                  # the experiment lists none: no empty section
    assert "| DDPG |" in (tmp_path / "both" / "README.md").read_text()
