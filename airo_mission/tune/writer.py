"""The tuned mission: the original file with the searched keys changed, and comments saying so.

The file is edited with ruamel.yaml's round trip, so everything the tuner
did not search (comments, key order, flow style, the other steps) stays as
written; a changed mapping turns to block style so each changed key can
carry its own comment (``# tune: was 1.6``). The same function produces the
text every candidate is evaluated from (without comments), so the mission
the tuner measured is exactly the mission it writes.
"""

from __future__ import annotations

import io
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.mission.loader import LoadedMission
from airo_mission.mission.model import THRESHOLD_FIELDS, TBranchParams, TBranchStep
from airo_mission.tune.space import Dimension

__all__ = ["Change", "apply_setting", "tuned_text", "effective_value", "tbranch_steps", "turning_steps"]

_COMMENT_GAP = re.compile(r"(\S) # tune:")

#: retry.adapt lists that would override a tuned value on some attempt (element k is attempt k+1).
_ADAPTED = {"omega_rad_s": "omega_rad_s", "backoff_m": "backoff_m"}


def _yaml() -> Any:
    try:
        from ruamel.yaml import YAML
    except ImportError:
        raise ConfigError(
            "tune needs its extra: install it with \"pip install 'airo-mission[tune]'\""
        ) from None
    y = YAML(typ="rt")
    y.preserve_quotes = True
    y.width = 4096
    y.indent(mapping=2, sequence=4, offset=2)  # the style of missions/*.yaml (a round trip keeps them byte for byte)
    return y


@dataclass(frozen=True)
class Change:
    """One key the tuner changed in one T-branch step: ``old`` is what the step used before."""

    step_index: int | None  # None: a mission-wide key ("control.torque_nm")
    key: str  # dotted path inside the tbranch mapping ("trajectory.omega_rad_s") or from the file's top
    old: Any
    new: Any
    added: bool  # the key was not in the file (the step used a default)

    def comment(self) -> str:
        if self.old is None:
            return "tune: added"
        return f"tune: was {_show(self.old)}" + (" (inherited)" if self.added else "")


def _show(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {_show(v)}" for k, v in value.items()) + "}"
    return str(value)


def tbranch_steps(loaded: LoadedMission) -> list[tuple[int, TBranchParams]]:
    """``(step index, params)`` of every T-branch step of the mission."""
    return [(i, step.tbranch) for i, step in enumerate(loaded.mission.steps) if isinstance(step, TBranchStep)]


def turning_steps(loaded: LoadedMission) -> list[tuple[int, TBranchParams]]:
    """``(step index, params)`` of the T-branch steps that turn at their tee: the only ones tune writes into.

    A tee passed straight along the main line (``passed_straight`` of
    campaign.tbranch_meta: entered and left by the main line by the pipe map)
    neither bends nor feeds a detector, and the objective leaves it out
    (campaign.aggregate.branch_turns): a searched setting written there
    would change nothing the tuner scored, yet make the step look tuned.
    """
    from airo_mission.campaign.campaign import tbranch_meta

    meta = tbranch_meta(loaded)
    return [(i, p) for i, p in tbranch_steps(loaded) if not meta.get(i, {}).get("passed_straight")]


def _detector_default(detector: str, field: str) -> Any:
    from airo_mission.registry import DETECTORS, Registry

    try:
        model = Registry(DETECTORS, "detector").get(detector).Params
        return model.model_fields[field].default
    except (KeyError, AttributeError, LookupError):
        return None


def effective_value(loaded: LoadedMission, params: TBranchParams, name: str) -> Any:
    """The value a T-branch step uses for dimension ``name`` (its own, the mission's or the default)."""
    control = loaded.mission.control
    detector = next(iter(params.detector))
    if name == "detector":
        return detector
    if "." in name:  # a detector's threshold: "cusum.threshold_sigma"
        det, field = name.split(".", 1)
        if det != detector:
            return None
        value = params.detector[detector].get(field)
        return value if value is not None else _detector_default(det, field)
    if name == "torque_nm":  # the step's own value, else the mission's τ3d
        return params.torque_nm if params.torque_nm is not None else control.torque_nm
    if name == "speed_mps":
        return params.speed_mps if params.speed_mps is not None else control.speed_mps
    if name in ("alpha_deg", "beta_deg", "omega_rad_s"):
        return getattr(params.trajectory, name)
    if name == "backoff_m":
        return params.retry.backoff_m
    return getattr(params, name, None)


def _mission_value(loaded: LoadedMission, path: Sequence[str]) -> Any:
    """A mission-wide value (``control.torque_nm``) as the validated model has it."""
    node: Any = loaded.mission
    for key in path:
        node = getattr(node, key, None)
    return node


def _block(node: Any) -> None:
    fa = getattr(node, "fa", None)
    if fa is not None:
        fa.set_block_style()


def _mapping(parent: Any, key: str) -> Any:
    """``parent[key]`` as a round-trip mapping, created (block style) when absent."""
    from ruamel.yaml.comments import CommentedMap

    node = parent.get(key)
    if not isinstance(node, CommentedMap):
        node = CommentedMap()
        parent[key] = node
    return node


def _set(tb: Any, path: Sequence[str], value: Any, comment: str | None) -> None:
    node = tb
    _block(node)
    for key in path[:-1]:
        node = _mapping(node, key)
        _block(node)
    node[path[-1]] = value
    if comment:
        node.yaml_add_eol_comment(comment, path[-1])


def _drop_adaptations(tb: Any, names: Sequence[str], notes: list[str]) -> None:
    adapt = (tb.get("retry") or {}).get("adapt") if isinstance(tb.get("retry"), Mapping) else None
    if not isinstance(adapt, Mapping):
        return
    for name in names:
        if name in adapt:
            del adapt[name]  # type: ignore[attr-defined]
            notes.append(f"retry.adapt.{name} removed (it would override the tuned value)")


def apply_setting(
    doc: Any,
    loaded: LoadedMission,
    setting: Mapping[str, Any],
    dims: Sequence[Dimension],
    *,
    comments: bool = False,
) -> tuple[list[Change], list[str]]:
    """Write ``setting`` into every T-branch step that turns (``turning_steps``) of the round-trip ``doc``.

    Returns the changes and notes. A step that passes its tee straight keeps
    its text (the mission-wide keys, ``control.torque_nm``, still apply to it).

    A key whose value the step already uses is left alone, so the file
    changes only where the setting differs. A new detector replaces the
    step's detector (its other parameters at their defaults); the same
    detector keeps its other parameters. Per-attempt adaptations of a tuned
    value are removed, or they would override it on the first attempt.
    """
    by_name = {d.name: d for d in dims}
    changes = _apply_mission_scope(doc, loaded, setting, by_name, comments)
    notes: list[str] = []
    steps = doc["steps"]
    for index, params in turning_steps(loaded):
        tb = steps[index]["tbranch"]
        detector = str(setting.get("detector", next(iter(params.detector))))
        adapted: list[str] = []
        for name, new in setting.items():
            if name == "detector":
                adapted += _apply_detector(tb, index, params, loaded, new, changes, comments)
            else:
                adapted += _apply_step_value(tb, index, params, loaded, by_name[name], new, detector,
                                             changes, comments)
        _drop_unpriced(tb, index, dims, setting, detector, changes, notes)
        _drop_adaptations(tb, sorted(set(adapted)), notes)
    return changes, notes


def _apply_mission_scope(doc: Any, loaded: LoadedMission, setting: Mapping[str, Any],
                         by_name: Mapping[str, Dimension], comments: bool) -> list[Change]:
    """The mission-wide keys of ``setting`` (e.g. the robot's speed), written once at their path."""
    changes: list[Change] = []
    for name, new in setting.items():
        dim = by_name[name]
        if dim.scope != "mission":
            continue
        old = _mission_value(loaded, dim.path)
        if old is not None and _same(old, new):
            continue
        change = Change(None, ".".join(dim.path), old, new, not _has(doc, dim.path))
        _set(doc, dim.path, new, change.comment() if comments else None)
        changes.append(change)
    return changes


def _apply_detector(tb: Any, index: int, params: Any, loaded: LoadedMission, new: Any,
                    changes: list[Change], comments: bool) -> list[str]:
    """A different detector replaces the step's one (its parameters at their defaults); adapted names."""
    old = effective_value(loaded, params, "detector")
    if new == old:
        return []
    from ruamel.yaml.comments import CommentedMap

    change = Change(index, "detector", {old: dict(params.detector[old])}, new, False)
    _block(tb)
    tb["detector"] = CommentedMap({new: CommentedMap()})
    if comments:
        tb.yaml_add_eol_comment(change.comment(), "detector")
    changes.append(change)
    return list(THRESHOLD_FIELDS)


def _apply_step_value(tb: Any, index: int, params: Any, loaded: LoadedMission, dim: Dimension,
                      new: Any, detector: str, changes: list[Change], comments: bool) -> list[str]:
    """One tuned value in one T-branch step; the per-attempt adaptations it makes stale."""
    if dim.detector is not None and dim.detector != detector:
        return []
    old = effective_value(loaded, params, dim.name)
    if old is not None and _same(old, new):
        return []
    if dim.scope == "mission":  # the step follows only where it sets the key itself
        if not _has(tb, dim.path[-1:]):
            return []
        path: tuple[str, ...] = dim.path[-1:]
    else:
        path = ("detector", *dim.path) if dim.detector is not None else dim.path
    change = Change(index, ".".join(path), old, new, not _has(tb, path))
    _set(tb, path, new, change.comment() if comments else None)
    changes.append(change)
    if dim.detector is not None:
        return [dim.path[-1]]
    if dim.name == "false_trigger_budget":  # it sets the threshold: no per-attempt threshold beside it
        return list(THRESHOLD_FIELDS)
    if dim.name in _ADAPTED:
        return [_ADAPTED[dim.name]]
    return []


def _drop_unpriced(tb: Any, index: int, dims: Sequence[Dimension], setting: Mapping[str, Any],
                   detector: str, changes: list[Change], notes: list[str]) -> None:
    """A budget the new detector cannot price would make the step invalid: removed, with a note."""
    if "detector" not in setting:
        return
    for dim in dims:
        priced = dim.only_detectors
        if priced is not None and detector not in priced and dim.path[0] in tb:
            old = tb[dim.path[0]]
            del tb[dim.path[0]]
            changes.append(Change(index, dim.path[0], old, None, False))
            notes.append(f"step {index}: {dim.path[0]} removed ({detector} sets its own threshold)")


def _same(old: Any, new: Any) -> bool:
    if isinstance(old, int | float) and isinstance(new, int | float):
        return abs(float(old) - float(new)) <= 1e-12 * max(1.0, abs(float(old)))
    return bool(old == new)


def _has(tb: Any, path: Sequence[str]) -> bool:
    node = tb
    for key in path:
        if not isinstance(node, Mapping) or key not in node:
            return False
        node = node[key]
    return True


def tuned_text(
    loaded: LoadedMission,
    setting: Mapping[str, Any],
    dims: Sequence[Dimension],
    header: Sequence[str] = (),
) -> tuple[str, list[Change], list[str]]:
    """The mission's text with ``setting`` applied; with ``header`` lines, commented for a reader.

    The header goes in a comment block just before the first T-branch step
    that turns (the first the tuner writes into); each changed key gets
    ``# tune: was OLD``.
    """
    y = _yaml()
    doc = y.load(loaded.text)
    changes, notes = apply_setting(doc, loaded, setting, dims, comments=bool(header))
    if header:
        first = (turning_steps(loaded) or tbranch_steps(loaded))[0][0]
        lines = [*header, *notes]
        doc["steps"].yaml_set_comment_before_after_key(first, before="\n".join(lines), indent=2)
    buf = io.StringIO()
    y.dump(doc, buf)
    # ruamel puts later comments of a mapping in the first one's column, one space after a longer value
    text = _COMMENT_GAP.sub(r"\1  # tune:", buf.getvalue())
    return text, changes, notes
