"""What a study leaves behind in `<results>/tune/<study>/report/` (or `--out`): the best parameters and the `suite run` line
that uses them, every trial as CSV, and Optuna's own matplotlib plots (history, importances, K × β)."""

from __future__ import annotations

import datetime
import json
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import optuna  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from optuna.trial import TrialState  # noqa: E402

from suite.envs.registry import env_spec  # noqa: E402
from suite.report.staging import staged  # noqa: E402
from suite.run.provenance import git_commit  # noqa: E402
from suite.tune.space import OBJECTIVE_NAMES  # noqa: E402
from suite.tune.study import TuneSpec  # noqa: E402


FEW_TRIALS = 20
"""Below this many complete trials the report says that its plots are a sketch."""


def relabel(figure, objective: str, short: str, integer_x: bool, xlabel: str | None = None) -> None:
    """Optuna's figure with the objective named wherever it says "Objective Value" or "Intermediate Value"
    (axis, colour bar, legend), whole-number ticks on the main axis where its x is trial numbers or an integer
    parameter, and the main axis' x label where given."""
    for ax in figure.axes:
        if ax.get_ylabel() in ("Objective Value", "Intermediate Value"):
            ax.set_ylabel(objective)
        legend = ax.get_legend()
        for text in legend.get_texts() if legend else []:
            if text.get_text() == "Objective Value":
                text.set_text(short)
    if integer_x:
        figure.axes[0].xaxis.set_major_locator(MaxNLocator(integer=True))
    if xlabel:
        figure.axes[0].set_xlabel(xlabel)


def _save(axes, path: Path, *labels) -> Path:
    figure = axes.figure if hasattr(axes, "figure") else axes.flat[0].figure
    relabel(figure, *labels)
    figure.set_size_inches(7.5, 5.0)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


def repeated_settings(study: optuna.Study) -> list[tuple[int, int]]:
    """(later, earlier) for every finished trial whose parameters an earlier finished trial already had; a retry
    of a failed trial is not a repeat."""
    first: dict[tuple, int] = {}
    repeats = []
    for trial in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED)):
        key = tuple(sorted(trial.params.items()))
        if key in first:
            repeats.append((trial.number, first[key]))
        else:
            first[key] = trial.number
    return repeats


def write_outputs(study: optuna.Study, spec: TuneSpec, out: Path) -> list[Path]:
    """The study's report in `out`, written whole or not at all (`suite.report.staging`)."""
    with staged(Path(out)) as folder:
        written = _write(study, spec, folder)
    return [Path(out) / path.relative_to(folder) for path in written]


def _write(study: optuna.Study, spec: TuneSpec, out: Path) -> list[Path]:
    written: list[Path] = []
    trials = study.trials_dataframe(attrs=("number", "value", "state", "params", "user_attrs", "duration"))
    trials.to_csv(out / "trials.csv", index=False)
    written.append(out / "trials.csv")
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    counts = {state.name.lower(): len(study.get_trials(deepcopy=False, states=(state,)))
              for state in (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL, TrialState.RUNNING)}
    notes: list[str] = []
    best = None
    if complete:
        best = study.best_trial
        command = spec.run_command(best.params)
        variant = spec.variant(best.params)
        (out / "best.json").write_text(json.dumps({"trial": best.number, "value": best.value, "params": best.params,
                                                    "objective": spec.objective, "command": command,
                                                    "variant": variant,
                                                    "results": best.user_attrs.get("results")}, indent=2) + "\n")
        (out / "best_command.txt").write_text(command + "\n")
        sets = ", ".join(f"{k} = {json.dumps(v)}" for k, v in variant["overrides"].items())
        (out / "best_variant.toml").write_text(
            f"# The best setting of study {spec.study} (trial {best.number}), as a method for experiments/*.toml\n"
            f"[methods.{variant['name']}]\nalgo = \"{variant['algo']}\"\ndisplay = \"{spec.algo}, tuned ({spec.study})\"\n"
            f"set = {{ {sets} }}\n")
        written += [out / "best.json", out / "best_command.txt", out / "best_variant.toml"]
    names = [d.name for d in spec.dimensions]
    budget = (f"{spec.steps} steps" if spec.steps else f"{spec.episodes} episodes" if spec.episodes
              else f"the {spec.profile} profile's budget")
    short = OBJECTIVE_NAMES[spec.objective].split(" (")[0]
    objective = f"{short}, {budget}"
    unit = "steps" if spec.steps else "episodes" if spec.episodes else env_spec(spec.env).budget_unit
    plots = [("history.png", lambda: optuna.visualization.matplotlib.plot_optimization_history(study), True, None, 1),
             ("intermediate.png", lambda: optuna.visualization.matplotlib.plot_intermediate_values(study), False,
              f"training {unit} (the trial's seeds one after another)", 1),
             ("importances.png", lambda: optuna.visualization.matplotlib.plot_param_importances(
                 study, evaluator=optuna.importance.PedAnovaImportanceEvaluator()), False, None, 2)]
    if {"K", "beta"} <= set(names):
        plots.append(("contour_K_beta.png", lambda: optuna.visualization.matplotlib.plot_contour(
            study, params=["K", "beta"]), True, None, 2))
    drawn: list[Path] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, plot, integer_x, xlabel, needed in plots:
            if len(complete) < needed:
                notes.append(f"`{name}`: not drawn, it needs {needed} complete trials ({len(complete)} so far)")
                continue
            try:
                drawn.append(_save(plot(), out / name, objective, short, integer_x, xlabel))
            except (ValueError, RuntimeError) as error:
                notes.append(f"`{name}`: not drawn ({error})")
    written += drawn
    lines = [f"# Study `{spec.study}`", "",
             f"Written {datetime.datetime.now().isoformat(timespec='seconds')} at commit {git_commit()} from "
             f"storage `{spec.storage}`.", "",
             f"- method: `{spec.algo}` on `{spec.env}`, profile `{spec.profile}`, budget {budget}, seeds "
             f"{', '.join(map(str, spec.seeds))}",
             f"- objective: `{spec.objective}`, the {OBJECTIVE_NAMES[spec.objective]} at {budget} (maximised), "
             f"sampler {spec.sampler}, pruner {spec.pruner}",
             "- space: " + ", ".join(f"{d.name} ~ {d.distribution}{tuple(d.arguments)}" for d in spec.dimensions),
             f"- trials: {', '.join(f'{n} {k}' for k, n in counts.items())} (asked for {spec.trials})"]
    repeats = repeated_settings(study)
    if repeats:
        lines += ["- the same parameters as an earlier trial (not a new setting): "
                  + ", ".join(f"trial {later} as trial {earlier}" for later, earlier in repeats)]
    lines += [""]
    if best is not None:
        lines += [f"Best: trial {best.number}, value {best.value:.3f}, parameters {best.params}. As a variant beside "
                  f"the default (`best_variant.toml` for an experiment file):", "",
                  "```bash", spec.run_command(best.params), "```", ""]
        if len(complete) < FEW_TRIALS:
            lines += [f"Caveat: {len(complete)} complete trial" + ("s" if len(complete) != 1 else "")
                      + f", one budget of {spec.steps or spec.episodes or 'the profile'} and "
                      f"{len(spec.seeds)} seed" + ("s" if len(spec.seeds) != 1 else "") + " per trial: the best "
                      "value is one noisy draw, and the importances and the contour are a sketch, not an estimate.",
                      ""]
    else:
        lines += ["No trial has completed yet.", ""]
    captions = {"history.png": f"Each trial's {short} (the mean over its seeds) and the best so far.",
                "intermediate.png": f"The {short} of each trial's curve so far, at every evaluation: what the pruner "
                                    "compares. A trial's seeds run one after another along the x axis.",
                "importances.png": f"The share of the {short}'s variation over the trials that each parameter "
                                   "explains (Optuna's PED-ANOVA evaluator).",
                "contour_K_beta.png": f"The {short} over K and β, interpolated between the trials (the dots)."}
    for path in drawn:
        lines += [f"### {path.stem}", "", captions[path.name], "", f"![{path.stem}]({path.name})", ""]
    lines += ["Every trial's runs are stored under " f"`{spec.trial_root}/trial-<n>/`; open the study in "
              f"optuna-dashboard with `optuna-dashboard {spec.storage.removeprefix('journal:')}`.", "", "## Files", ""]
    lines += [f"- [`{p.name}`]({p.name})" for p in written] + [f"- {note}" for note in notes]
    (out / "README.md").write_text("\n".join(lines) + "\n")
    written.append(out / "README.md")
    return written
