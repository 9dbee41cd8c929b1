"""Generated sites of unseen kinds (sim/sites.py, `victimfusion sim generate --site`)."""

from __future__ import annotations

import subprocess
import sys

import yaml

from victimfusion.sim.sites import HELD_OUT_SEED, generate_site, site_mapping


def test_the_same_seed_gives_the_same_site():
    assert site_mapping(7) == site_mapping(7)
    assert site_mapping(7) != site_mapping(8)


def test_families_and_the_held_out_range():
    tuned = {site_mapping(s)["family"] for s in range(1, 30)}
    held = {site_mapping(s)["family"] for s in range(HELD_OUT_SEED, HELD_OUT_SEED + 30)}
    assert tuned == {"rubble", "rooms"}  # the corridor family is never tuned on
    assert "corridor" in held
    assert all(site_mapping(s)["held_out"] for s in range(HELD_OUT_SEED, HELD_OUT_SEED + 5))
    assert not any(site_mapping(s)["held_out"] for s in range(1, 5))


def test_sites_hold_the_failure_classes():
    states, decoys = set(), set()
    for seed in range(1, 25):
        scenario, _, _ = generate_site(seed)  # validates
        states |= {o.name.split("(")[1].rstrip(")") for o in scenario.objects}
        decoys |= {d["name"] for d in site_mapping(seed)["false_features"]["persistent"]}
        assert len(scenario.robots) == 2
        assert all(r.life_sensors for r in scenario.robots)
    assert {"unconscious", "calling", "child", "trapped", "crawling", "pair"} <= states
    assert {"dog", "mannequin", "poster", "engine", "pipe", "sunlit rubble", "tarp"} <= decoys
    hot = [d for s in range(1, 25) for d in site_mapping(s)["false_features"]["persistent"]
           if d["name"] in ("engine", "pipe")]
    assert all(60.0 <= d["temperature_c"] <= 90.0 for d in hot)


def test_sim_generate_site_writes_a_runnable_scenario(tmp_path):
    out = tmp_path / "site.yaml"
    proc = subprocess.run(
        [sys.executable, "-m", "victimfusion", "sim", "generate", "--site", "--seed", "1003",
         "-o", str(out)], capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    text = out.read_text()
    assert text.startswith("# victimfusion sim generate --site --seed 1003: family")
    assert "(held out)" in text.splitlines()[0]
    assert yaml.safe_load(text)["name"] == "site-1003"
