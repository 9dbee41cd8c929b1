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

A run without ground truth is labelled by its operator instead: the
verifications (``verified_victim`` / ``false_victim``, thesis 4.6) in the
folder's ``journal.sqlite`` (a console run) or in its ``features.jsonl`` are
replayed with the features, and every object that ends up holding one is a
case: a verified victim is a ``victim``; a false victim is *not* one, and is
booked as the object type the evidence makes most likely apart from
``victim`` (the operator said what it is not, not what it is). Objects the
operator did not judge teach nothing.

The result is a config fragment (YAML) to merge onto a profile.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .classify import EvidenceClassifier, classifier
from .config import Config, config_from_mapping, load_config
from .errors import VictimFusionError
from .evaluation import match_objects
from .ids import id_type
from .runtime import read_messages
from .sim.runs import read_document
from .world import WorldModel

#: The classification method learn fits (its presences, priors and bands).
EVIDENCE = EvidenceClassifier.name

__all__ = ["learn_rates"]


def _presence_threshold(d: float, f: float) -> float:
    """k/n above which E1's "present" binomial beats the "absent" one."""
    a = math.log(d / f)
    b = math.log((1.0 - f) / (1.0 - d))
    return b / (a + b)


def operator_labels(config: Config) -> dict[str, str | None]:
    """What each of the operator's verification types (the config's ``operator``) says an
    object is: ``victim`` for the confirming one, None (not a victim) for the rejecting one."""
    return {config.operator.confirm: "victim", config.operator.reject: None}


def _run_evidence(run_dir: Path, base: Config) -> list[tuple[str, dict[str, tuple[int, int]]]]:
    """(true object type, evidence per feature type) for every labelled object of one run."""
    from .runtime.journal import JOURNAL_FILE

    has_journal = (run_dir / JOURNAL_FILE).is_file()
    if not (run_dir / "features.jsonl").is_file() and not has_journal:
        raise VictimFusionError(
            f"{run_dir}: no features.jsonl (nor {JOURNAL_FILE}); learn needs the folder of a run"
        )
    if not (run_dir / "ground_truth.json").is_file():
        return _operator_evidence(run_dir, base, has_journal)
    config = base
    if (run_dir / "config.yaml").is_file():
        run_cfg = load_config(run_dir / "config.yaml")
        data = run_cfg.model_dump(mode="json")
        data["classify"] = {**data.get("classify", {}), "method": EVIDENCE}
        config = config_from_mapping(data, str(run_dir / "config.yaml"))
    wm = WorldModel.from_config(config)
    for message in read_messages(run_dir / "features.jsonl"):
        wm.handle(message)
    objects = [o.to_dict() for o in wm.objects()]
    truth = read_document(run_dir / "ground_truth.json", ("objects",))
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


def _run_config(run_dir: Path, base: Config) -> Config:
    """The run's own config (its ``config.yaml``) with the evidence method, else ``base``."""
    if not (run_dir / "config.yaml").is_file():
        if classifier(base).counts_evidence:
            return base
        data = base.model_dump(mode="json")
        data["classify"] = {**data.get("classify", {}), "method": EVIDENCE}
        return config_from_mapping(data, base.source)
    run_cfg = load_config(run_dir / "config.yaml")
    data = run_cfg.model_dump(mode="json")
    data["classify"] = {**data.get("classify", {}), "method": EVIDENCE}
    return config_from_mapping(data, str(run_dir / "config.yaml"))


def _operator_evidence(
    run_dir: Path, base: Config, has_journal: bool
) -> list[tuple[str, dict[str, tuple[int, int]]]]:
    """The cases an operator labelled: objects holding a verified_victim or false_victim track."""
    from .classify import classify_evidence
    from .runtime.journal import journal_inputs

    config = _run_config(run_dir, base)
    labels = operator_labels(config)
    wm = WorldModel.from_config(config)
    n_verifications = 0
    if has_journal:
        messages = (item.message for item in journal_inputs(run_dir))
    else:
        messages = read_messages(run_dir / "features.jsonl")
    for message in messages:
        if isinstance(message, dict) and "verification" in message:
            n_verifications += 1
        wm.handle(message)
    wm.flush()
    out = []
    for obj in wm.objects():
        kinds = {id_type(t) for t in obj.tracks} & set(labels)
        if len(kinds) != 1:
            continue
        (kind,) = kinds
        own = [t for t in obj.tracks if id_type(t) not in labels]
        if not own:
            continue  # a verification at a place where nothing was detected
        evidence = wm.object_evidence(own)
        label = labels[kind]
        if label is None:  # not a victim: the most likely of the other types
            _, scores = classify_evidence(config, evidence)
            others = {k: v for k, v in scores.items() if k != "victim" and k in config.object_types}
            others = {k: v for k, v in others.items() if k not in labels}
            label = max(others, key=lambda k: others[k])
        out.append((label, evidence))
    if not n_verifications:
        raise VictimFusionError(
            f"{run_dir}: no ground_truth.json and no operator verification "
            f"({' / '.join(labels)}) in it; learn needs labelled runs"
        )
    return out


def learn_rates(run_dirs: Sequence[Path], config: Config | None = None,
                progress: Callable[[int, int, Path], None] | None = None) -> dict[str, Any]:
    """The config fragment of d_X, f_X and π_o,X estimated from ``run_dirs``.

    Args:
        progress: Called as ``progress(i, n, run_dir)`` before the i-th of n folders is read.

    Raises:
        VictimFusionError: a folder is not a run folder or its files are invalid.
    """
    config = config if config is not None else load_config()
    cases: list[tuple[str, dict[str, tuple[int, int]]]] = []
    for i, run_dir in enumerate(run_dirs):
        if progress is not None:
            progress(i, len(run_dirs), Path(run_dir))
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
