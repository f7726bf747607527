"""All options of one simulation (:class:`SimulationOptions`), and flat keyword options
turned into them (:func:`make_options`).

Every public function of :mod:`prsr.sim` takes its options as flat keyword
arguments (``generate_scene(0, min_boxes=10, resolution=(80, 60))``) or as whole
option objects (``sensor=SensorOptions(...)``).  Field names are unique across
the option classes, so a flat keyword names exactly one field.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields

from ..exceptions import InvalidInputError
from .options import (
    LEGACY_LABELLER,
    Container,
    GroundTruthOptions,
    LayoutOptions,
    PhysicsOptions,
    SensorOptions,
)

_GROUPS = {
    "container": Container,
    "layout": LayoutOptions,
    "physics": PhysicsOptions,
    "sensor": SensorOptions,
    "ground_truth": GroundTruthOptions,
}


_FIELD_GROUP = {f.name: g for g, cls in _GROUPS.items() for f in fields(cls)}


@dataclass(frozen=True)
class SimulationOptions:
    """All the options of a simulation, one object per concern."""

    container: Container = field(default_factory=Container)
    layout: LayoutOptions = field(default_factory=LayoutOptions)
    physics: PhysicsOptions = field(default_factory=PhysicsOptions)
    sensor: SensorOptions = field(default_factory=SensorOptions)
    ground_truth: GroundTruthOptions = field(default_factory=GroundTruthOptions)

    def __post_init__(self):
        # Checked here, before any simulation: a scene that cannot hold min_boxes
        # cartons would otherwise fail only after max_attempts full draws.
        c, layout = self.container, self.layout
        inside = sorted((c.width, c.length, c.height))
        if not any(
            all(a < b for a, b in zip(sorted(size), inside)) for size, _ in layout.box_types
        ):
            smallest = min((size for size, _ in layout.box_types), key=lambda s: sorted(s))
            raise InvalidInputError(
                f"no carton type fits in the container ({c.width:g} x {c.length:g} x "
                f"{c.height:g} m, width x length x height) whichever way up: the smallest is "
                f"{' x '.join(f'{v:g}' for v in smallest)} m. Give a larger container (width, "
                "length, height) or smaller box_types."
            )
        volume = c.width * c.length * c.height
        smallest = min(sx * sy * sz for (sx, sy, sz), _ in layout.box_types)
        most = int(volume // smallest)
        for name in ("min_boxes", "max_boxes"):
            asked = getattr(layout, name)
            if asked <= most:
                continue
            raise InvalidInputError(
                f"{name}={asked} cartons cannot fit in the container: it holds "
                f"{volume:.3g} m^3 ({c.width:g} x {c.length:g} x {c.height:g} m) and the "
                f"smallest box type has {smallest:.3g} m^3, so at most {most} would fit even "
                "packed without gaps (a random stack holds far fewer). Ask for fewer boxes or "
                "a larger container."
            )

    def to_dict(self) -> dict:
        return {g: getattr(self, g).to_dict() for g in _GROUPS}

    @classmethod
    def from_dict(cls, data: dict) -> SimulationOptions:
        unknown = sorted(set(data) - set(_GROUPS))
        if unknown:
            raise InvalidInputError(
                f"unknown option group(s) {unknown}; valid ones are {sorted(_GROUPS)}."
            )
        return cls(**{g: _GROUPS[g].from_dict(v) for g, v in data.items()})


def with_labeller(params: dict) -> dict:
    """``params`` (a :meth:`SimulationOptions.to_dict`) with the labelling rule filled in.

    Files written before the rule was recorded were all labelled by
    ``LEGACY_LABELLER``; their missing labeller options get that rule and the
    defaults of its other options, so that they read as what made them.
    """
    params = dict(params)
    gt = dict(params.get("ground_truth", {}))
    if "labeller" not in gt:
        gt["labeller"] = LEGACY_LABELLER
        for f in fields(GroundTruthOptions):
            if f.name.endswith("_fraction"):
                gt.setdefault(f.name, f.default)
        params["ground_truth"] = gt
    return params


def valid_option_names(groups=tuple(_GROUPS)) -> list[str]:
    """Sorted flat option names (and group names) accepted by the given groups."""
    names = set(groups)
    for g in groups:
        names.update(f.name for f in fields(_GROUPS[g]))
    return sorted(names)


def make_options(options: dict, groups=tuple(_GROUPS), *, where: str = "") -> SimulationOptions:
    """Route flat keyword options (and whole group objects) to a :class:`SimulationOptions`.

    Raises :class:`InvalidInputError` naming an unknown option and listing the
    valid ones.
    """
    per_group: dict[str, dict] = {g: {} for g in groups}
    objects: dict[str, object] = {}
    for name, value in options.items():
        if name in groups:
            objects[name] = _GROUPS[name].from_dict(value)
        elif name in _FIELD_GROUP and _FIELD_GROUP[name] in groups:
            per_group[_FIELD_GROUP[name]][name] = value
        else:
            prefix = f"{where}: " if where else ""
            raise InvalidInputError(
                f"{prefix}unknown option {name!r}; valid options are "
                f"{', '.join(valid_option_names(groups))}."
            )
    built = {}
    for g in groups:
        if g in objects and per_group[g]:
            built[g] = dataclasses.replace(objects[g], **per_group[g])
        elif g in objects:
            built[g] = objects[g]
        else:
            built[g] = _GROUPS[g](**per_group[g])
    return SimulationOptions(**built)
