"""scripts/probe_actor.py replays the start of a stored run and probes its actor after every episode: the
replay must compute what the stored run computed, and the probe must read the actor the run trained (its
last row equals the same measurement on the replay's own final checkpoint)."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from conftest import SMALL_NETS, suite_cli
from suite.envs.registry import make_env
from suite.run import checkpoint
from suite.run.policy import load_agent, stored_run

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "probe_actor.py"


def smoke_run(results: Path, algo: str, env: str, *sets: str) -> Path:
    """A finished smoke run's directory (the stored run a probe replays)."""
    suite_cli("run", "--algo", algo, "--env", env, "--profile", "smoke", "--results", str(results), "--set", *sets,
              check=True)
    return results / "smoke" / env / algo / "seed-0"


def probe(run_dir: Path, out: Path, *budget: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), str(run_dir), *budget, "--out", str(out)],
                          capture_output=True, text=True)


def replayed_agent(run_dir: Path, out: Path):
    """The stored run's agent with the state of the replay's final checkpoint (the one run under --out), and
    the scratch directory it needs."""
    agent, *_, scratch = load_agent(run_dir)
    (latest,) = out.glob(f"*/*/*/seed-*/checkpoint/{checkpoint.LATEST}")
    agent.load_state_dict(checkpoint.read(latest)["agent"])
    return agent, scratch


def probe_states(run_dir: Path) -> torch.Tensor:
    env = make_env(stored_run(run_dir)[1])
    return torch.tensor(np.stack([env.reset(seed=s)[0] for s in range(64)]), dtype=torch.float32)


def test_a_softmax_actor_is_probed_after_every_replayed_episode(results, tmp_path):
    run_dir = smoke_run(results, "ac", "CartPole-v1", "hidden=[16]")
    out = tmp_path / "probe"
    done = probe(run_dir, out, "--episodes", "6")
    assert done.returncode == 0, done.stderr
    assert "replayed 6 episodes: identical to the stored run's first 6" in done.stdout
    rows = pd.read_csv(out / "probe.csv")
    assert rows["episode"].tolist() == [1, 2, 3, 4, 5, 6]
    assert rows["entropy_mean"].between(0, np.log(2)).all() and rows["p_greedy_min"].between(0.5, 1).all()
    assert rows["entropy_mean"].nunique() == 6                    # read from the actor as it learns

    agent, scratch = replayed_agent(run_dir, out)
    with torch.no_grad():
        distribution = agent.nets.actor.distribution(probe_states(run_dir))
    greedy = distribution.probs.max(dim=1).values
    last = rows.iloc[-1]
    assert last["entropy_mean"] == float(distribution.entropy().mean())
    assert last["p_greedy_mean"] == float(greedy.mean()) and last["p_greedy_min"] == float(greedy.min())
    assert last["saturated"] == 0.0                               # six episodes cannot saturate a softmax
    assert f"at every one: never; at the end: entropy {last['entropy_mean']:.2e}" in done.stdout
    scratch.cleanup()


def test_a_deterministic_actor_is_probed_through_its_tanh(results, tmp_path):
    run_dir = smoke_run(results, "td3", "InvertedPendulum-v5", *SMALL_NETS)
    out = tmp_path / "probe"
    done = probe(run_dir, out, "--steps", "300")
    assert done.returncode == 0, done.stderr
    assert "identical to the stored run's first" in done.stdout
    rows = pd.read_csv(out / "probe.csv")
    agent, scratch = replayed_agent(run_dir, out)
    with torch.no_grad():
        z = agent.actor.body(probe_states(run_dir))
    assert rows["step"].iloc[-1] == 300
    assert rows["z_abs_max"].iloc[-1] == float(z.abs().max())
    assert rows["tanh_grad_zero"].iloc[-1] == float((torch.tanh(z).abs() == 1.0).double().mean())
    assert f"|z| peaked at {rows['z_abs_max'].max():.1f}" in done.stdout
    scratch.cleanup()


def test_the_probe_refuses_what_it_cannot_read(results, tmp_path):
    run_dir = smoke_run(results, "dqn", "CartPole-v1", "hidden=[16]")
    wrong_unit = probe(run_dir, tmp_path / "a", "--steps", "10")
    assert wrong_unit.returncode != 0 and "budgets in episodes: give its budget with --episodes" in wrong_unit.stderr
    no_softmax = probe(run_dir, tmp_path / "b", "--episodes", "2")
    assert no_softmax.returncode != 0 and "dqn has no softmax policy to probe" in no_softmax.stderr
    assert not (tmp_path / "b").exists()                          # nothing run, nothing written


def test_the_summary_names_the_first_episode_of_each_threshold():
    spec = importlib.util.spec_from_file_location("probe_actor", SCRIPT)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    rows = pd.DataFrame({"episode": [1, 2, 3, 4, 5], "p_greedy_min": [0.6, 0.98, 0.995, 0.9999995, 1.0],
                         "saturated": [0.0, 0.0, 0.0, 0.5, 1.0], "entropy_mean": [0.6, 0.1, 0.03, 1e-5, 2e-7],
                         "logit_gap_median": [0.5, 4.0, 6.0, 14.0, 16.25]})
    assert script.summary(rows) == (
        "greedy probability >= 0.99 at every probed state: from episode 3; saturated (1 - p < 1e-06) at a probed "
        "state: from episode 4, at every one: from episode 5; at the end: entropy 2.00e-07, median logit gap 16.2")
    rows = pd.DataFrame({"step": [100, 200, 300], "z_abs_max": [3.0, 12.5, 11.0], "z_abs_min": [0.1, 9.5, 9.2],
                         "tanh_grad_zero": [0.0, 0.25, 1.0], "dq_da_mean": [0.5, 0.1, -0.06]})
    assert script.summary(rows) == (
        "|z| peaked at 12.5 (step 200); tanh's gradient exactly 0 at a probed state: from step 200, at every one: "
        "from step 300; at the end: |z| >= 9.2 at every probed state, mean dQ/da -0.060")
