"""Object classification (thesis 4.5, eq. 4.29/4.30, Table 4.1).

For each object type, the score of an object is

    score = sum_i weight_i * probability_i / weight_total        (eq. 4.29)

over the object's feature types i, with ``probability_i`` the probability of
its most probable track of that type and ``weight_i`` the object type's
weight for it (Table 4.1). ``weight_total`` (eq. 4.30) sums the object type's
positive weights over all feature types, whether or not the object has a
track of them: a lone heat track then scores 1.0 * p for ``heat_source`` but
only p / 3 for ``victim``, whose evidence (face, heat, motion) is mostly
missing. (Summing only over the object's own types would make a lone heat
track tie between heat source, heated hole and victim.) The best score names
the object; ties go to the object type listed first in the config.

:func:`classify_evidence` is the ``evidence`` method (beyond 4.5, the default
profile): a naive-Bayes posterior over object types from how often each
feature type's sensors looked at the object's place and how often they
detected the type there, so missing evidence counts against a type.

Both are classes of the registry :data:`CLASSIFY` (``classify.method``): a
new method is one registered :class:`Classifier`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, ClassVar, Literal

from pydantic import Field

from .registry import Component, ComponentSettings, Registry

if TYPE_CHECKING:
    from .config import Config


def best_probabilities(tracks: list[tuple[str, float]]) -> dict[str, float]:
    """The highest probability per feature type among (feature_type, probability) pairs."""
    best: dict[str, float] = {}
    for feature_type, p in tracks:
        if p > best.get(feature_type, -1.0):
            best[feature_type] = p
    return best


def object_type_scores(config: Config, probabilities: Mapping[str, float]) -> dict[str, float]:
    """Eq. 4.29 for every object type, given the best probability per feature type."""
    scores = {}
    for name, obj in config.object_types.items():
        total = sum(w for w in obj.weights.values() if w > 0.0)  # eq. 4.30
        s = sum(obj.weights.get(ft, 0.0) * p for ft, p in probabilities.items())
        scores[name] = s / total
    return scores


def classify(config: Config, tracks: list[tuple[str, float]]) -> tuple[str, dict[str, float]]:
    """The object type with the highest score, and every type's score."""
    scores = object_type_scores(config, best_probabilities(tracks))
    best = max(scores, key=lambda name: scores[name])  # first listed wins a tie
    return best, scores


# ---------------------------------------------------------------------------- contrary evidence


def evidence_object_types(config: Config) -> list[str]:
    """The object types the evidence method chooses from: all but the operator's.

    An object type whose positive weights are all verification types
    (``verified_victim``, ``false_victim``) is reached only by verification.
    """
    verification = {n for n, t in config.feature_types.items() if t.verification}
    out = []
    for name, obj in config.object_types.items():
        positive = {f for f, w in obj.weights.items() if w > 0.0}
        if positive and positive <= verification:
            continue
        out.append(name)
    return out


def feature_log_likelihood(
    looks: int, seen: int, presence: float, detection_rate: float, false_alarm_rate: float
) -> float:
    """log P(seen of looks | object type) for one feature type, eq. (E1) of the README.

    The feature is at the object's place with probability ``presence``
    (pi_o,X); where it is, each look detects it with ``detection_rate`` (d_X),
    where it is not, with ``false_alarm_rate`` (f_X); looks are independent
    given presence:

        P(k of n | o) = pi * d^k (1-d)^(n-k) + (1-pi) * f^k (1-f)^(n-k)

    (the binomial coefficient is the same for every object type and is left
    out). Without looks the term is 0: no evidence either way.
    """
    if looks <= 0:
        return 0.0
    k, n = seen, looks
    present = k * math.log(detection_rate) + (n - k) * math.log1p(-detection_rate)
    absent = k * math.log(false_alarm_rate) + (n - k) * math.log1p(-false_alarm_rate)
    return _logaddexp(math.log(presence) + present, math.log1p(-presence) + absent)


def attribute_log_likelihood(low: float, high: float, sigma: float, value: float) -> float:
    """log P(value | object type) up to a constant: 0 inside [low, high], a Gaussian tail outside.

    (E3 of the README.) A heat blob at 60 C against a person's band of
    26-40 C with sigma 2 C: -0.5 * (20 / 2)^2 = -50, so a radiator is a heat
    source however often it was seen.
    """
    excess = low - value if value < low else value - high if value > high else 0.0
    return -0.5 * (excess / sigma) ** 2


def classify_evidence(
    config: Config,
    evidence: Mapping[str, tuple[int, int]],
    attributes: Mapping[str, float] | None = None,
) -> tuple[str, dict[str, float]]:
    """The object type with the highest posterior from detected and missing evidence.

    ``evidence`` maps each feature type to (looks, sightings) at the object's
    place (:func:`victimfusion.evidence.object_evidence`). The log posterior
    of object type o is (eq. (E2) of the README)

        log P(o | data) = log prior_o + sum_X log P(k_X of n_X | o) - log Z

    over the non-verification feature types X, plus, for each measured
    physical attribute A in ``attributes`` (the object's heat temperature,
    face size) that the type has a band for, eq. (E3): ``log P(A | o)``. The
    scores are the posteriors (they sum to 1). Ties go to the type listed first.

    Evidence is asymmetric (E4): for a feature type in the object type's
    ``optional`` (a sign it need not show: a victim's motion, voice, CO2 out
    of the sensor's reach), the term is the larger of E1 with the type's
    presence and E1 with the lowest presence any type has ("absent"). Looks
    that saw nothing then never score the type below a type without the sign,
    while sightings still count for it: adding any number of empty looks of
    such a sign never moves a face + body-heat object out of the victim types
    (tests/fusion/test_asymmetric_evidence.py).

    Returns:
        (best object type, posterior per object type; 0 for the operator's types).
    """
    names = evidence_object_types(config)
    # The "absent" presence of each feature type: the lowest any object type has.
    absent = {
        ftype: min(config.object_types[n].presence_of(ftype) for n in names)
        for ftype in evidence
    }
    logp: dict[str, float] = {}
    for name in names:
        obj = config.object_types[name]
        total = math.log(obj.prior)
        for ftype, (looks, seen) in evidence.items():
            ft = config.feature_types.get(ftype)
            if ft is None or ft.verification:
                continue
            term = feature_log_likelihood(
                looks, seen, obj.presence_of(ftype), ft.detection_rate, ft.false_alarm_rate
            )
            if ftype in obj.optional:
                # Asymmetric evidence (E4): a sign this type need not show is scored
                # as present or as absent, whichever explains the looks better.
                term = max(
                    term,
                    feature_log_likelihood(
                        looks, seen, absent[ftype], ft.detection_rate, ft.false_alarm_rate
                    ),
                )
            total += term
        for attr, value in (attributes or {}).items():
            band = obj.attributes.get(attr)  # type: ignore[call-overload]
            if band is not None:
                total += attribute_log_likelihood(band.min, band.max, band.sigma, value)
        logp[name] = total
    top = max(logp.values())
    norm = sum(math.exp(v - top) for v in logp.values())
    scores = {n: 0.0 for n in config.object_types}
    for name, v in logp.items():
        scores[name] = math.exp(v - top) / norm
    best = max(names, key=lambda n: logp[n])  # first listed wins a tie
    return recall_operating_point(config, best, scores), scores


def recall_operating_point(config: Config, best: str, scores: Mapping[str, float]) -> str:
    """``classify.possible_victim_at``: an uncertain place is a possible victim, never silence.

    A missed victim costs a life, a false possible victim a look by the
    operator: when the victim types together hold at least
    ``possible_victim_at`` of the posterior but another type is the single
    best (body heat and CO2 where no face was seen: heat source 0.28,
    possible victim 0.28, victim 0.27), the object is reported as
    ``possible_victim_type``.
    """
    at = config.classify.possible_victim_at
    victims = config.classify.victim_types
    if at is None or best in victims:
        return best
    if sum(scores.get(n, 0.0) for n in victims) >= at:
        return config.classify.possible_victim_type
    return best


def _logaddexp(a: float, b: float) -> float:
    m = max(a, b)
    return m + math.log(math.exp(a - m) + math.exp(b - m))


# ---------------------------------------------------------------------------- the registry

#: The classification methods by name (the config's ``classify.method``).
CLASSIFY: Registry[Classifier] = Registry("classification", default="thesis")


class Classifier(Component):
    """A classification method (4.5): the object type of a fused object.

    ``counts_evidence``: the world model counts, per track, how often a sensor
    of each feature type looked at its place and saw something there
    (:class:`victimfusion.evidence.EvidenceCounter`) and physical attributes,
    and hands them to :meth:`classify`. An object holding an operator's
    verification is classified by eq. 4.29/4.30 whatever the method.
    """

    counts_evidence: ClassVar[bool] = False

    def classify(
        self,
        config: Config,
        tracks: Sequence[tuple[str, float]],
        evidence: Mapping[str, tuple[int, int]] | None,
        attributes: Mapping[str, float] | None,
    ) -> tuple[str, dict[str, float]]:
        """The best object type and every type's score.

        Args:
            tracks: (feature type, probability) of the object's tracks.
            evidence: (looks, sightings) per feature type (when ``counts_evidence``).
            attributes: the object's physical attributes (when ``counts_evidence``).
        """
        return classify(config, list(tracks))


class ThesisSettings(ComponentSettings):
    """``thesis``: eq. 4.29/4.30 with the Table 4.1 weights."""

    method: Literal["thesis"] = Field(default="thesis", description="thesis (eq. 4.29/4.30).")


@CLASSIFY.register
class ThesisClassifier(Classifier):
    """Eq. 4.29/4.30: the weighted sum of the best probability per feature type."""

    name = "thesis"
    Settings = ThesisSettings


class EvidenceSettings(ComponentSettings):
    """``evidence``: the posterior of eq. E1/E2 from detected and missing evidence."""

    method: Literal["evidence"] = Field(
        default="evidence", description="evidence (eq. E1/E2, beyond 4.5)."
    )


@CLASSIFY.register
class EvidenceClassifier(Classifier):
    """The posterior of eq. E1/E2/E3 (:func:`classify_evidence`)."""

    name = "evidence"
    Settings = EvidenceSettings
    counts_evidence = True

    def classify(self, config, tracks, evidence, attributes):  # noqa: D102
        if evidence is None:
            return classify(config, list(tracks))
        return classify_evidence(config, evidence, attributes)


def classifier(config: Config) -> Classifier:
    """The classifier of ``config.classify.method``."""
    return _classifier_named(config.classify.method)


@functools.cache
def _classifier_named(name: str) -> Classifier:
    return CLASSIFY[name](CLASSIFY.settings_model(name)(method=name))
