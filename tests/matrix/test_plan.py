"""The planner, in process: which runs an experiment asks for under the command line's filters, what reaches
each run from the profile, the method and the command line (and in which order), and what the estimate
counts as left of a partial run."""

import dataclasses

import pytest

from suite.core.errors import UsageError
from suite.envs.registry import profile
from suite.matrix import experiment as experiments
from suite.matrix import plan as planner
from suite.run import store
from suite.run.runner import build_spec
from suite.run.spec import RunRequest
from suite.run.state import RunState

SMALL = {"actor_hidden": [8], "critic_hidden": [8]}
MATRIX = {
    "profile": "smoke", "seeds": [0, 1],
    "methods": {"td3-wide": {"algo": "td3", "set": {"actor_hidden": [32], "critic_hidden": [8]}}},
    "matrix": [
        {"envs": ["InvertedPendulum-v5", "Pendulum-v1"], "methods": ["td3", "td3-wide"]},
        {"envs": ["CartPole-v1"], "methods": ["ac", "dqn"], "seeds": [0, 1, 2]},
        {"envs": ["InvertedPendulum-v5"], "methods": ["td3"]},      # the first block's cells again
    ],
}


def _experiment(data=MATRIX):
    return experiments.parse(data, "planned")


def _keys(runs):
    return [(r.key.env, r.key.algo, r.key.seed) for r in runs]


def test_the_plan_is_each_blocks_environments_methods_and_seeds_in_order_every_run_once(tmp_path):
    """Catches: a block's own seeds ignored (or the experiment's dropped), a run two blocks plan kept twice,
    the order changed (the executor runs it in this order), a planned run without its stored state."""
    runs = planner.plan(_experiment(), tmp_path)
    assert _keys(runs) == [
        ("InvertedPendulum-v5", "td3", 0), ("InvertedPendulum-v5", "td3", 1),
        ("InvertedPendulum-v5", "td3-wide", 0), ("InvertedPendulum-v5", "td3-wide", 1),
        ("Pendulum-v1", "td3", 0), ("Pendulum-v1", "td3", 1),
        ("Pendulum-v1", "td3-wide", 0), ("Pendulum-v1", "td3-wide", 1),
        ("CartPole-v1", "ac", 0), ("CartPole-v1", "ac", 1), ("CartPole-v1", "ac", 2),
        ("CartPole-v1", "dqn", 0), ("CartPole-v1", "dqn", 1), ("CartPole-v1", "dqn", 2),
    ]
    assert {r.state for r in runs} == {RunState.NEW}


def test_the_filters_narrow_the_plan_and_seeds_replace_the_experiments_but_only_filter_a_blocks_own(tmp_path):
    """Catches: a filter ignored or inverted, --seeds adding seeds to a block that declares its own (an
    ablation of 3 seeds stays at most those 3) or not replacing the experiment's."""
    chosen = planner.plan(_experiment(), tmp_path, methods=["td3-wide"], envs=["Pendulum-v1"], seeds=[1, 5])
    assert _keys(chosen) == [("Pendulum-v1", "td3-wide", 1), ("Pendulum-v1", "td3-wide", 5)]
    own = planner.plan(_experiment(), tmp_path, envs=["CartPole-v1"], seeds=[2, 7])
    assert _keys(own) == [("CartPole-v1", "ac", 2), ("CartPole-v1", "dqn", 2)]
    assert _keys(planner.plan(_experiment(), tmp_path, methods=["dqn"])) == [
        ("CartPole-v1", "dqn", 0), ("CartPole-v1", "dqn", 1), ("CartPole-v1", "dqn", 2)]


@pytest.mark.parametrize("filters, message", [
    ({"methods": ["sac"]}, "unknown method of experiment 'planned' 'sac'; valid choices: ac, dqn, td3, td3-wide"),
    ({"envs": ["Hopper-v5"]}, "unknown environment of experiment 'planned' 'Hopper-v5'; valid choices: "
                              "CartPole-v1, InvertedPendulum-v5, Pendulum-v1"),
    ({"methods": ["ac"], "envs": ["Pendulum-v1"]},
     "the filters leave no run of experiment 'planned': its methods run on InvertedPendulum-v5, Pendulum-v1: "
     "td3, td3-wide; CartPole-v1: ac, dqn; InvertedPendulum-v5: td3"),
])
def test_a_filter_that_names_nothing_of_the_experiment_is_refused_with_what_it_holds(tmp_path, filters, message):
    """Catches: an unknown name planned as nothing (a silent empty matrix), a message without the name, the
    experiment or the valid choices."""
    with pytest.raises(UsageError) as refused:
        planner.plan(_experiment(), tmp_path, **filters)
    assert str(refused.value) == message


def test_a_plan_over_the_run_limit_is_refused_before_any_run_is_built_and_one_at_it_is_not(tmp_path, monkeypatch):
    """The limit counts the cells the matrix plans (16 here: the third block's two repeat the first's).
    Catches: `>` as `>=`, another count, the check made after the (slow) building of every run."""
    monkeypatch.setattr(planner, "MAX_PLANNED_RUNS", 16)
    assert len(planner.plan(_experiment(), tmp_path)) == 14
    monkeypatch.setattr(planner, "MAX_PLANNED_RUNS", 15)
    built = []
    monkeypatch.setattr(planner, "build_spec", lambda *args: built.append(args))
    with pytest.raises(UsageError, match=r"^the plan holds 16 runs, more than the limit of 15: narrow --seeds, "
                                         r"--algos or --envs$"):
        planner.plan(_experiment(), tmp_path)
    assert built == []


def test_the_run_limit_counts_the_runs_the_filters_leave(tmp_path, monkeypatch):
    """Catches: the limit applied to the whole matrix whatever --algos, --envs or --seeds leave of it (a
    narrowed plan refused)."""
    monkeypatch.setattr(planner, "MAX_PLANNED_RUNS", 1)
    narrowed = planner.plan(_experiment(), tmp_path, methods=["td3"], envs=["Pendulum-v1"], seeds=[1])
    assert _keys(narrowed) == [("Pendulum-v1", "td3", 1)]


def test_a_command_line_override_reaches_the_methods_that_have_the_field_and_replaces_a_variants_own(tmp_path):
    """Catches: an override given to a method without the field (its config refuses it), or to none, or under
    a variant's own value instead of over it; a key no selected method has accepted silently."""
    request = RunRequest(overrides={"policy_noise": 0.3, "actor_hidden": [16]})
    runs = {(r.key.env, r.key.algo, r.key.seed): r.spec for r in planner.plan(_experiment(), tmp_path,
                                                                              request=request)}
    td3, wide, ac = (runs["Pendulum-v1", "td3", 0], runs["Pendulum-v1", "td3-wide", 1],
                     runs["CartPole-v1", "ac", 2])
    assert (td3.config.policy_noise, td3.config.actor_hidden) == (0.3, (16,))
    assert (wide.config.policy_noise, wide.config.actor_hidden, wide.config.critic_hidden) == (0.3, (16,), (8,))
    assert not hasattr(ac.config, "policy_noise")
    plain = {r.key.algo: r.spec for r in planner.plan(_experiment(), tmp_path, envs=["Pendulum-v1"], seeds=[0])}
    assert plain["td3-wide"].config.actor_hidden == (32,) and plain["td3"].config.actor_hidden == (400, 300)
    with pytest.raises(UsageError) as refused:
        planner.plan(_experiment(), tmp_path, methods=["ac"], request=RunRequest(overrides={"policy_noise": 0.3}))
    message = str(refused.value)
    assert message.startswith("unknown config key for the selected methods 'policy_noise'; valid choices: ")
    assert set(message.split("valid choices: ")[1].split(", ")) == {f.name for f in dataclasses.fields(ac.config)}


def test_the_command_lines_environment_arguments_go_on_top_of_a_blocks_own(tmp_path):
    """Catches: the block's arguments lost, the command line's under them instead of over them."""
    data = {"profile": "smoke", "seeds": [0], "matrix": [{
        "envs": ["Hopper-v5"], "methods": ["td3"],
        "env_kwargs": {"terminate_when_unhealthy": False, "reset_noise_scale": 0.01}}]}
    [run] = planner.plan(_experiment(data), tmp_path, request=RunRequest(env_kwargs={"reset_noise_scale": 0.02}))
    assert dict(run.spec.plan.spec.kwargs) == {"terminate_when_unhealthy": False, "reset_noise_scale": 0.02}
    [alone] = planner.plan(_experiment(data), tmp_path)
    assert dict(alone.spec.plan.spec.kwargs) == {"terminate_when_unhealthy": False, "reset_noise_scale": 0.01}


def test_a_field_is_the_profiles_then_the_variants_then_the_command_lines_each_replacing_the_one_before():
    """The precedence `suite list algos NAME` states (runner.PRECEDENCE). A profile's `set` names fields of
    every algorithm; those this one lacks are left out. Catches: any two of the three in the other order, a
    profile's field this algorithm lacks reaching its config (which refuses it)."""
    prof = dataclasses.replace(profile("smoke"), set={"tau": 0.01, "policy_noise": 0.1, "noise_clip": 0.4,
                                                      "entropy_coef": 0.5})
    method = _experiment({"profile": "smoke", "methods": {"td3-x": {"algo": "td3", "set": {
        "policy_noise": 0.15, "noise_clip": 0.45}}}, "matrix": [{"envs": ["Pendulum-v1"], "methods": ["td3-x"]}]}
                         ).methods["td3-x"]
    spec = build_spec(method, "Pendulum-v1", 0, prof, RunRequest(overrides={"noise_clip": 0.3}))
    assert (spec.config.tau, spec.config.policy_noise, spec.config.noise_clip) == (0.01, 0.15, 0.3)
    assert build_spec("td3", "Pendulum-v1", 0, prof).config.policy_noise == 0.1


@pytest.mark.parametrize("env, algo, status, left", [
    ("CartPole-v1", "ac", {"state": "running", "episodes": 7, "env_steps": 900}, 7),
    ("Pendulum-v1", "td3", {"state": "running", "episodes": 7, "env_steps": 900}, 900),
    ("Pendulum-v1", "td3", {"state": "running", "env_steps": 1}, 1),
    ("Pendulum-v1", "td3", {"state": "running", "env_steps": True}, 0),
    ("Pendulum-v1", "td3", {"state": "running", "env_steps": -40}, 0),
    ("Pendulum-v1", "td3", {"state": "running", "env_steps": "900"}, 0),
    ("Pendulum-v1", "td3", {"state": "running", "env_steps": 10 ** 9}, 10 ** 9),    # past its budget: none left
    ("Pendulum-v1", "td3", "{not json", 0),
])
def test_the_estimate_counts_off_what_a_partial_run_has_done_in_its_budgets_unit(tmp_path, env, algo, status, left):
    """Catches: the other unit read (episodes for a step budget), a flag, a negative count or an unreadable
    status taken as progress, more than the budget left as a negative or a 1, the progress of a run that is
    not partial counted; a done run or one in conflict (never run) estimated as anything but nothing."""
    [run] = planner.plan(_experiment(), tmp_path, methods=[algo], envs=[env], seeds=[0],
                         request=RunRequest(overrides=SMALL if algo == "td3" else {}))
    run.key.directory(tmp_path).mkdir(parents=True)
    status_file = run.key.directory(tmp_path) / "status.json"
    status_file.write_text(status) if isinstance(status, str) else store.write_json(status_file, status)
    budget = run.spec.plan.budget

    def left_of(state):
        row = planner.estimate([dataclasses.replace(run, state=state)], tmp_path).iloc[0]
        return row.core_seconds * row.rate
    assert left_of(RunState.PARTIAL) == pytest.approx(max(budget - left, 0), abs=1e-9)
    assert left_of(RunState.NEW) == pytest.approx(budget)
    assert left_of(RunState.DONE) == 0 and left_of(RunState.CONFLICT) == 0
