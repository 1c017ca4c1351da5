"""Names that print alike are one name or refused: NFC and NFD spellings, a trailing no-break or ideographic
space, invisible joiners and selectors, a blank Braille pattern, a Cyrillic letter inside a Latin word."""

import pytest

from conftest import suite_cli
from suite.core.errors import UsageError
from suite.matrix import experiment

LOOKALIKES = {"reinforce\u00a0": "invisible", "reinforce\u3000": "invisible", "reinforce\u034f": "invisible",
              "reinforce\ufe0f": "invisible", "reinforce\u2800": "invisible", "cafe\u0301": "composed form (NFC)",
              "r\u0435inforce": "mixes scripts in one word"}


@pytest.mark.parametrize("name", sorted(LOOKALIKES))
def test_a_variant_name_that_prints_like_another_is_refused_before_anything_is_written(tmp_path, name):
    result = suite_cli("run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--name", name, "--steps", "200",
                       "--results", str(tmp_path / "results"))
    assert result.returncode == 2 and LOOKALIKES[name] in result.stderr, result.stderr
    assert not (tmp_path / "results").exists()


def test_two_methods_of_one_experiment_spelled_nfc_and_nfd_are_refused():
    data = {"methods": {"caf\u00e9": {"algo": "td3"}, "cafe\u0301": {"algo": "td3", "set": {"batch_size": 64}}},
            "matrix": [{"envs": ["Hopper-v5"], "methods": ["caf\u00e9", "cafe\u0301"]}]}
    with pytest.raises(UsageError, match="composed form"):
        experiment.parse(data, "lookalike")


@pytest.mark.parametrize("name", ["amtd-k8", "amtd_\u03b2", "caf\u00e9", "\u65e5\u672c\u8a9e\u30ab\u30bf\u30ab\u30ca"])
def test_names_that_read_as_themselves_are_kept(name):
    from suite.core.names import check_path_component
    assert check_path_component(name, "name") == name
