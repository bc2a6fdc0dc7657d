import pytest

from eval.suite import SuiteError, cell_scenario, expand_suite, list_suites, load_suite


def test_every_shipped_suite_loads():
    names = list_suites()
    for want in ("confidence", "distance", "speed", "false-target", "ablation", "paper", "cross-domain", "smoke"):
        assert want in names
    for n in names:
        load_suite(n)
    assert [s.name for s in expand_suite(load_suite("paper"))] == ["confidence", "distance", "speed", "false-target", "ablation"]


@pytest.mark.parametrize(
    "text, key",
    [
        ("name: x\ntable: smoke\ncells: [{name: a}]\nepisodez: {quick: 1}\n", "episodez: unknown key"),
        ("name: x\ntable: smoke\ncells: [{name: a}]\ndetectors: [yolo5]\n", "detectors: unknown detector 'yolo5'"),
        ("name: x\ntable: smoke\ncells: [{name: a}]\nseed: many\n", "seed"),
        ("name: x\ntable: smoke\ncells: [{name: a, scenario: {hour: 30}}]\n", "cells.a.scenario.hour"),
        ("name: x\ntable: smoke\ncells: [{name: a}]\npolicies: [dqm]\n", "did you mean 'dqn'"),
        ("name: x\ntable: chart\ncells: [{name: a}]\n", "table"),
        ("- not a mapping\n", "mapping"),
    ],
)
def test_bad_suite_files_name_the_key(tmp_path, text, key):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(SuiteError) as e:
        load_suite(str(p))
    assert key in str(e.value)


def test_unknown_suite_suggests():
    with pytest.raises(SuiteError, match="did you mean 'speed'"):
        load_suite("sped")


def test_cells_are_seeded_and_paired():
    s = load_suite("false-target")
    a, b = cell_scenario(s, 0, 0), cell_scenario(s, 0, 0)
    assert a == b and a.decoys[0].kind == "cutout" and a.initial_pan_deg is not None
    assert cell_scenario(s, 0, 1) != a
    lost = load_suite("ablation")
    spec = cell_scenario(lost, 4, 0)
    assert spec.initial_pan_deg is not None
