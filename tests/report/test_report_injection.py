"""Text a results directory supplies reaches a report only escaped: a commit, a code digest or a package
version holding a newline and a heading, a pipe, backticks, an escape byte or HTML becomes neither a heading,
a table column, code, a terminal command nor an element."""

import json

from conftest import write_finished_run
from suite.matrix import experiment
from suite.report.build import build_report
from suite.run import store

HOSTILE = "x\n## Injected heading | split `code` \x1b[2J <img src=x onerror=alert(1)>"


def test_stored_provenance_text_is_escaped_in_every_line_of_the_report(tmp_path):
    results = tmp_path / "results"
    for algo in ("amtd", "td3"):
        for seed in range(3):
            run_dir = write_finished_run(results, "Hopper-v5", algo, seed, [0, 100 * seed, 200, 300 + seed])
            config = json.loads((run_dir / "config.json").read_text())
            config["provenance"] = {"commit": HOSTILE, "code_digest": HOSTILE}
            store.write_json(run_dir / "config.json", config)
            store.write_json(run_dir / "segments.json", [{"start": 1, "from_step": 0, "commit": HOSTILE,
                                                          "code_digest": HOSTILE,
                                                          "packages": {"torch": HOSTILE, "numpy": HOSTILE}}])
    chosen = experiment.parse({"profile": "quick", "compare": [["amtd", "td3"]],
                               "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"]}],
                               "claims": [{"env": "Hopper-v5", "method": "amtd", "baseline": "td3", "paper": "gain"}]},
                              "hostile")
    build_report(results, chosen, tmp_path / "report")
    readme = (tmp_path / "report" / "README.md").read_text()
    assert "\x1b" not in readme and "<img" not in readme
    assert not [line for line in readme.splitlines() if line.startswith("## Injected")]
    assert "Injected heading \\| split \\`code\\`" in readme         # the versions: shown, escaped, on one line
    for line in readme.splitlines():
        if line.startswith("| s1 |"):                                 # the package-version set's row: 3 columns
            assert line.replace("\\|", "").count("|") == 4
