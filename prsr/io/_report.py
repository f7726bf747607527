"""The ``prsr.decision/1`` report of a decision (``docs/schema.md``)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from .. import __version__
from ._schema import DECISION_SCHEMA


def _json_value(value, ids: Sequence[str]):
    """JSON form of a diagnostic: (n, n) arrays keyed by id, other arrays as lists, NaN null."""
    n = len(ids)
    if isinstance(value, np.ndarray) or (
        isinstance(value, (list, tuple)) and value and isinstance(value[0], (list, tuple))
    ):
        arr = np.asarray(value)
        if arr.dtype.kind in "biuf":
            # Only (n, n) arrays are keyed by id: a 1-D array of length n may just as
            # well be per chain, so it stays a list.
            if arr.shape == (n, n):
                return _pair_dict(arr, ids)
        return _nan_to_none(arr.tolist())
    if isinstance(value, Mapping):
        return {str(k): _json_value(v, ids) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_value(v, ids) for v in value]
    return _json_scalar(value)


def _json_scalar(value):
    if isinstance(value, (np.generic,)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


def _nan_to_none(obj):
    if isinstance(obj, list):
        return [_nan_to_none(v) for v in obj]
    return _json_scalar(obj)


def _pair_dict(arr: np.ndarray, ids: Sequence[str]) -> dict:
    """``{ids[i]: {ids[j]: arr[i, j]}}`` over i != j (the diagonal means nothing)."""
    return {
        a: {b: _json_scalar(arr[i, j].item()) for j, b in enumerate(ids) if j != i}
        for i, a in enumerate(ids)
    }


def _per_box(values, ids: Sequence[str]) -> dict | None:
    if values is None:
        return None
    return {i: _json_scalar(float(v)) for i, v in zip(ids, np.asarray(values, dtype=np.float64))}


def decision_to_dict(
    decision, ids: Sequence[str], P, *, probabilities_source: str, domain_warnings=()
) -> dict:
    """The ``prsr.decision/1`` report of a :class:`~prsr.posterior.Decision`.

    Parameters
    ----------
    decision : Decision
    ids : sequence of str
        Box ids in the order of the rows of ``P``.
    P : ndarray of shape (n, n)
        The support probabilities the decision was made from, ``P[i, j]`` =
        P(i supports j).
    probabilities_source : str
        Where ``P`` came from (``"classifier"`` or the file it was read from).
    domain_warnings : sequence of DomainWarning, optional
        What in the scene lies outside the classifier's training data
        (``prsr._domain.domain_warnings``); box indices are written as ids.

    Returns
    -------
    dict
        JSON-ready: finite floats, NaN written as null, matrices keyed by id.
    """
    ids = [str(i) for i in ids]
    post = decision.posterior
    diagnostics = _json_value(dict(post.diagnostics), ids)
    if post.num_worlds is not None:
        diagnostics.setdefault("num_worlds", int(post.num_worlds))
    if post.log_normalizer is not None:
        diagnostics.setdefault("log_normalizer", _json_scalar(float(post.log_normalizer)))
    runner_up = decision.runner_up
    prob_chosen = decision.prob_chosen_best
    return {
        "schema": DECISION_SCHEMA,
        "prsr_version": __version__,
        "chosen": ids[int(decision.action)],
        "method": str(decision.method),
        "ids": ids,
        "expected_costs": {
            i: _json_scalar(float(c)) for i, c in zip(ids, np.asarray(decision.expected_costs))
        },
        "expected_cost_mcse": _per_box(decision.expected_cost_mcse, ids),
        "prob_best": _per_box(decision.prob_best, ids),
        "prob_zero_cost": _per_box(decision.prob_zero_cost, ids),
        "choice": {
            "runner_up": None if runner_up is None else ids[int(runner_up)],
            "margin": None if decision.margin is None else _json_scalar(float(decision.margin)),
            "margin_mcse": None
            if decision.margin_mcse is None
            else _json_scalar(float(decision.margin_mcse)),
            "prob_chosen_best": None if prob_chosen is None else _json_scalar(prob_chosen),
            "close_call": bool(decision.is_close_call),
        },
        "domain_warnings": [
            {"kind": w.kind, "boxes": [ids[int(k)] for k in w.boxes], "message": w.message}
            for w in domain_warnings
        ],
        "marginals": _pair_dict(np.asarray(post.marginals, dtype=np.float64), ids),
        "probabilities": _pair_dict(np.asarray(P, dtype=np.float64), ids),
        "probabilities_source": probabilities_source,
        "diagnostics": diagnostics,
    }
