"""The classifiers of ``prsr train`` (private): the SupportClassifier its options describe,
and the ones ``--evaluate --models`` compares.  scikit-learn loads only when one is made:
the CLI refuses bad arguments before it loads (tests/test_cli_checks.py)."""

from __future__ import annotations

from ..exceptions import InvalidInputError


def make_classifier(args=None):
    """The SupportClassifier the options describe (defaults without ``args``)."""
    from ..learning.classifier import SupportClassifier

    if args is None:
        return SupportClassifier(scoring="roc_auc", random_state=0)
    return SupportClassifier(
        C=args.C,
        gamma=args.gamma,
        cv=args.cv,
        class_weight=None if args.class_weight == "none" else "balanced",
        calibration=args.calibration,
        scoring=args.scoring,
        random_state=args.model_seed,
    )


def classifiers(args) -> dict:
    """The classifiers --evaluate compares, by name (checked before any work starts)."""
    from sklearn.ensemble import HistGradientBoostingClassifier

    available = {
        "svm": lambda: make_classifier(args),
        "svm-libsvm": lambda: make_classifier(args).set_params(calibration="libsvm"),
        "svm-balanced": lambda: make_classifier(args).set_params(class_weight="balanced"),
        "hist-gradient-boosting": lambda: HistGradientBoostingClassifier(
            random_state=args.model_seed
        ),
    }
    names = [name.strip() for name in args.models.split(",") if name.strip()]
    unknown = [name for name in names if name not in available]
    if unknown or not names:
        raise InvalidInputError(
            f"--models must list some of {sorted(available)}; got {args.models!r}."
        )
    classifiers = {name: available[name]() for name in names}
    return classifiers
