"""founds_object (default profile: CO2): an area report joins objects but never makes another
object of tracks that one already holds; literal Algorithm 2 and the search agree."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from victimfusion.config import load_config
from victimfusion.fusion.hypothesis import FusionRules, FusionTrack
from victimfusion.fusion.literal import fuse_literal
from victimfusion.fusion.search import fuse

CONFIG = load_config()
RULES = FusionRules.from_config(CONFIG)
TYPES = {name: k for k, name in enumerate(RULES.type_names)}


def _tracks(specs):
    out = []
    for i, (ftype, x, y, r) in enumerate(sorted(specs, key=lambda s: TYPES[s[0]])):
        out.append(FusionTrack(key=i, id=f"{ftype}/{i}", type_index=TYPES[ftype],
                               position=(x, y, 0.3), radius=r, probability=0.9, weight=1.0))
    return out


def _ids(hyps):
    return [tuple(t.id for t in h.tracks) for h in hyps]


def test_one_heat_track_and_two_co2_spheres_are_one_object():
    ts = _tracks([("heat", 0.0, 0.0, 0.15), ("motion", 0.05, 0.0, 0.2),
                  ("co2", 1.0, 0.0, 2.5), ("co2", -1.0, 0.5, 2.5)])  # fmt: skip
    chosen = _ids(fuse(RULES, ts))
    assert chosen == _ids(fuse_literal(RULES, ts))
    assert sum(1 for c in chosen if any(t.startswith("heat/") for t in c)) == 1
    # a CO2 sphere alone is still an object (an area report)
    assert all(c for c in chosen)


def test_the_thesis_rule_without_founds():
    thesis = FusionRules.from_config(load_config(profile="thesis"))
    assert thesis.founds and all(thesis.founds)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["face", "heat", "co2", "sound"]),
                          st.floats(-2, 2), st.floats(-2, 2), st.floats(0.05, 2.5)),
                min_size=1, max_size=6))
def test_literal_and_search_agree_with_area_reports(specs):
    ts = _tracks(specs)
    assert _ids(fuse(RULES, ts)) == _ids(fuse_literal(RULES, ts))
