"""``victimfusion learn RUN_DIR...``: the rates of eq. E1 from labelled runs.

The contrary-evidence classifier (:func:`victimfusion.classify.classify_evidence`)
needs, per feature type X, the detection rate d_X and the false-alarm rate
f_X of one look, and per object type o the presence π_o,X. A labelled run
(a ``victimfusion run`` folder: ``features.jsonl``, ``config.yaml`` and the
simulator's ``ground_truth.json``) tells them: each run is replayed through a
world model with the evidence method, every object found is matched to the
ground truth (chapter 6 matching), and its evidence (looks n_X, sightings
k_X, :func:`victimfusion.evidence.object_evidence`) is booked under the true
object type. X counts as *present* at an object when k/n is above the rate
at which E1 prefers presence (d and f of the current config); then

* d_X = sum k / sum n over the present cases, f_X = sum k / sum n over the absent ones;
* π_o,X = (present cases + 1) / (objects of type o with looks of X + 2)
  (Laplace's rule, so one run never gives 0 or 1).

The result is a config fragment (YAML) to merge onto a profile.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .config import Config, config_from_mapping, load_config
from .errors import VictimFusionError
from .evaluation import match_objects
from .world import WorldModel

__all__ = ["learn_rates"]


def _presence_threshold(d: float, f: float) -> float:
    """k/n above which E1's "present" binomial beats the "absent" one."""
    a = math.log(d / f)
    b = math.log((1.0 - f) / (1.0 - d))
    return b / (a + b)


def _run_evidence(run_dir: Path, base: Config) -> list[tuple[str, dict[str, tuple[int, int]]]]:
    """(true object type, evidence per feature type) for every matched object of one run."""
    for name in ("features.jsonl", "ground_truth.json"):
        if not (run_dir / name).is_file():
            raise VictimFusionError(f"{run_dir}: no {name}; learn needs the folder of a run")
    config = base
    if (run_dir / "config.yaml").is_file():
        run_cfg = load_config(run_dir / "config.yaml")
        data = run_cfg.model_dump(mode="json")
        data["classify"] = {**data.get("classify", {}), "method": "evidence"}
        config = config_from_mapping(data, str(run_dir / "config.yaml"))
    wm = WorldModel.from_config(config)
    with (run_dir / "features.jsonl").open(encoding="utf-8") as fh:
        for line in fh:
            if line.strip():
                wm.handle(json.loads(line))
    objects = [o.to_dict() for o in wm.objects()]
    truth = json.loads((run_dir / "ground_truth.json").read_text("utf-8"))
    truth.setdefault("frames", [])
    for i, obj in enumerate(truth["objects"]):
        obj.setdefault("index", i)
        obj.setdefault("features", [])
    _, errors = match_objects(objects, truth, config)
    by_id = {o["id"]: o for o in objects}
    out = []
    for e in errors:
        if e["found"] is None:
            continue
        o = by_id[e["found"]]
        out.append((e["type"], wm.object_evidence(o["tracks"])))
    return out


def learn_rates(run_dirs: Sequence[Path], config: Config | None = None) -> dict[str, Any]:
    """The config fragment of d_X, f_X and π_o,X estimated from ``run_dirs``.

    Raises:
        VictimFusionError: a folder is not a run folder or its files are invalid.
    """
    config = config if config is not None else load_config()
    cases: list[tuple[str, dict[str, tuple[int, int]]]] = []
    for run_dir in run_dirs:
        cases.extend(_run_evidence(Path(run_dir), config))
    present: dict[str, list[int]] = {}  # X -> [k, n] where present
    absent: dict[str, list[int]] = {}
    presence: dict[str, dict[str, list[int]]] = {}  # o -> X -> [present, looked]
    for otype, evidence in cases:
        for ftype, (n, k) in evidence.items():
            ft = config.feature_types.get(ftype)
            if ft is None or ft.verification or n <= 0:
                continue
            here = k / n > _presence_threshold(ft.detection_rate, ft.false_alarm_rate)
            book = present if here else absent
            c = book.setdefault(ftype, [0, 0])
            c[0] += k
            c[1] += n
            p = presence.setdefault(otype, {}).setdefault(ftype, [0, 0])
            p[0] += int(here)
            p[1] += 1
    feature_types: dict[str, Any] = {}
    for ftype in config.feature_types:
        entry = {}
        if ftype in present and present[ftype][1]:
            entry["detection_rate"] = _clamp(present[ftype][0] / present[ftype][1])
        if ftype in absent and absent[ftype][1]:
            entry["false_alarm_rate"] = _clamp(absent[ftype][0] / absent[ftype][1])
        if entry:
            feature_types[ftype] = entry
    object_types: dict[str, Any] = {}
    for otype, per in presence.items():
        if otype not in config.object_types:
            continue
        object_types[otype] = {
            "presence": {ft: round((a + 1) / (b + 2), 3) for ft, (a, b) in sorted(per.items())}
        }
    return {"feature_types": feature_types, "object_types": object_types}


def _clamp(rate: float) -> float:
    return round(min(max(rate, 0.005), 0.995), 4)
