"""The evaluation of thesis chapter 6: detection rates (eq. 6.1-6.4), noise, position
errors and N_correct/N_false/N_missing/N_wrong_type of tracks and objects.

    from victimfusion.evaluation import evaluate_run, to_markdown
    evaluation = evaluate_run(messages, ground_truth, tracks_doc, objects_doc, config)
    print(to_markdown(evaluation))
"""

from .metrics import (
    detection_rates,
    evaluate_run,
    feature_noise,
    match,
    match_objects,
    match_tracks,
    p_tn,
    p_tp,
    type_label,
)
from .tables import Table, tables, to_markdown

__all__ = [
    "Table",
    "detection_rates",
    "evaluate_run",
    "feature_noise",
    "match",
    "match_objects",
    "match_tracks",
    "p_tn",
    "p_tp",
    "tables",
    "to_markdown",
    "type_label",
]
