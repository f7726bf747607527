"""Names the unloading commands check before anything heavy loads (private): no
simulator, classifier or sampler is imported here, so ``prsr unload --help`` and a
refused argument stay fast."""

#: Policy names accepted by :func:`prsr.experiments.unload.unload` (the decision makers
#: of :mod:`prsr.policies`).
POLICIES = (
    "payoff",
    "independent",
    "height",
    "random",
    "oracle",
    "recommended",
    "recommended-nophysics",
)
#: Detection model names accepted by :func:`prsr.experiments.detection.detection_model`.
DETECTIONS = ("perfect", "incomplete", "noisy", "incomplete+noisy")
#: The parts of an unloading step that are timed.
STAGES = ("sensing", "features", "inference", "decision", "physics")
