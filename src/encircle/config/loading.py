"""Load a scenario (built-in name or YAML file), apply ``--set`` overrides, explain errors.

Every problem is raised as :class:`ScenarioError` with one line that names the field or file and
what was expected, e.g. ``vehicles[1].gains.k_gamma: must be > 0, got -1``.
"""

from __future__ import annotations

import re
from pathlib import Path as FsPath
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from encircle import registry
from encircle.config.builtins import BUILTINS
from encircle.config.scenario import ASVSpec, Scenario
from encircle.errors import FaultError, OutlineError, PluginError, ScenarioError

__all__ = ["ScenarioError", "apply_override", "load_scenario", "scenario_to_yaml"]


def scenario_to_yaml(scenario: Scenario) -> str:
    """The complete YAML of a scenario, every default explicit."""
    data = scenario.model_dump(mode="json")
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)


def _flow(value: Any) -> str:
    text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip()
    return text[: -len("...")].strip() if text.endswith("...") else text


def _emit(model: Any, data: Any, indent: str, lines: list[str]) -> None:
    """``data`` (a model's dump) as block YAML, each field with its description as a comment."""
    fields = getattr(type(model), "model_fields", {}) if model is not None else {}
    for key, value in data.items():
        info = fields.get(key)
        note = f"  # {info.description}" if info is not None and info.description else ""
        child = getattr(model, key, None) if model is not None else None
        if isinstance(value, dict) and value and isinstance(child, BaseModel):
            lines.append(f"{indent}{key}:{note}")
            _emit(child, value, indent + "  ", lines)
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            lines.append(f"{indent}{key}:{note}")
            items = child if isinstance(child, list) else [None] * len(value)
            for item, entry in zip(items, value, strict=False):
                sub: list[str] = []
                _emit(item if isinstance(item, BaseModel) else None, entry, indent + "  ", sub)
                if sub:
                    sub[0] = f"{indent}- " + sub[0][len(indent) + 2 :]
                lines += sub
        else:
            lines.append(f"{indent}{key}: {_flow(value)}{note}")


def scenario_to_commented_yaml(scenario: Scenario) -> str:
    """The complete YAML of a scenario with each field's unit and meaning as a comment (what
    ``encircle scenarios show`` prints; ``encircle run`` reads it back)."""
    lines: list[str] = []
    _emit(scenario, scenario.model_dump(mode="json"), "", lines)
    return "\n".join(lines) + "\n"


def _describe(err: Any, data: Any) -> str:
    """One line for one pydantic error, with the location written as a path."""
    parts: list[str] = []
    node = data
    for item in err["loc"]:
        # tagged unions put the tag in the location: skip it when the data has no such key
        if isinstance(item, str) and isinstance(node, dict) and item not in node:
            if item in (node.get("kind"), node.get("type")):
                continue
        if isinstance(item, int):
            parts.append(f"[{item}]")
        else:
            parts.append(("." if parts else "") + str(item))
        try:
            node = node[item]
        except (KeyError, IndexError, TypeError):
            node = None
    where = "".join(parts) or "scenario"
    kind, ctx = err["type"], err.get("ctx", {})
    got = err.get("input")
    if kind == "union_tag_invalid":
        where += f".{ctx.get('discriminator', 'type').strip(chr(39))}"
        got = ctx.get("tag")

    def num(key: str) -> str:
        value = ctx.get(key)
        return f"{value:g}" if isinstance(value, int | float) else str(value)

    messages = {
        "greater_than": f"must be > {num('gt')}",
        "greater_than_equal": f"must be >= {num('ge')}",
        "less_than": f"must be < {num('lt')}",
        "less_than_equal": f"must be <= {num('le')}",
        "missing": "is required",
        "extra_forbidden": "is not a known field",
        "literal_error": f"must be one of {ctx.get('expected')}",
        "union_tag_invalid": f"must be one of {ctx.get('expected_tags')}",
        "too_short": f"needs at least {ctx.get('min_length')} item(s)",
    }
    msg = messages.get(kind)
    if msg is None:
        msg = err["msg"]
        msg = msg[0].lower() + msg[1:] if msg else kind
        msg = re.sub(r"^value error, ", "", msg)
    if kind not in ("missing", "extra_forbidden") and not isinstance(got, dict | list):
        msg += f", got {got!r}"
    if not parts and kind == "value_error":
        return msg  # a check across fields: its message names the fields itself
    return f"{where}: {msg}"


def validate_scenario(data: Any, source: str = "scenario") -> Scenario:
    """A validated scenario, its plug-ins resolved and their parameters complete."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: expected a mapping of scenario fields at the top level")
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        first = _describe(errors[0], data)
        more = f" (and {len(errors) - 1} more problem(s))" if len(errors) > 1 else ""
        raise ScenarioError(f"{source}: {first}{more}") from None
    try:
        _validate_plugins(scenario)
    except PluginError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    return scenario


def _validate_plugins(scenario: Scenario) -> None:
    """Resolve every part a scenario names (registered, entry point or import path), check its
    contract and parameters, and write the complete parameters back."""
    for i, v in enumerate(scenario.vehicles):
        where = f"vehicles[{i}]"
        if isinstance(v, ASVSpec):
            v.model = registry.validate("vessel_model", v.model, f"{where}.model")
            v.guidance = registry.validate("vessel_guidance", v.guidance, f"{where}.guidance")
        else:
            v.model = registry.validate("aircraft_model", v.model, f"{where}.model")
            v.guidance = registry.validate("aircraft_guidance", v.guidance, f"{where}.guidance")
            v.detector = registry.validate("detector", v.detector, f"{where}.detector")
    if scenario.spill is not None:
        scenario.spill.model = registry.validate("spill_model", scenario.spill.model, "spill.model")
    registry.resolve("mission", scenario.mission.kind, "mission.kind")


def load_scenario_data(name_or_path: str) -> tuple[dict, str]:
    """Raw scenario data and a label for messages, from a built-in name or a YAML file."""
    if name_or_path in BUILTINS:
        return BUILTINS[name_or_path]().model_dump(mode="json"), name_or_path
    path = FsPath(name_or_path)
    if path.is_dir():
        raise ScenarioError(f"{name_or_path}: is a folder, expected a YAML scenario file")
    if not path.exists():
        known = ", ".join(sorted(BUILTINS))
        raise ScenarioError(
            f"{name_or_path}: no such built-in scenario or file (built-ins: {known})"
        )
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read the file ({exc})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ScenarioError(f"{path}: not valid YAML{where}") from None
    if not isinstance(data, dict):
        kind = "empty" if data is None else f"a {type(data).__name__}"
        raise ScenarioError(f"{path}: expected a mapping of scenario fields, the file is {kind}")
    return data, str(path)


def _plugin_files_relative_to(data: Any, base: FsPath) -> None:
    """Plug-ins given as ``file.py:Class`` are found beside the scenario file that names them."""
    if isinstance(data, list):
        for item in data:
            _plugin_files_relative_to(item, base)
        return
    if not isinstance(data, dict):
        return
    for key, value in data.items():
        if key == "type" and isinstance(value, str) and ".py:" in value:
            file, _, attr = value.rpartition(":")
            if not FsPath(file).is_absolute() and (base / file).is_file():
                data[key] = f"{(base / file).resolve()}:{attr}"
        elif (
            key in ("model", "guidance", "detector") and isinstance(value, str) and ".py:" in value
        ):
            data[key] = {"type": value}
            _plugin_files_relative_to(data[key], base)
        else:
            _plugin_files_relative_to(value, base)


_KEY = re.compile(r"([^.\[\]]+)|\[([^\]]+)\]")


def _split_key(key: str) -> list[str]:
    tokens = [m.group(1) or m.group(2) for m in _KEY.finditer(key)]
    if not tokens or "".join(f".{t}" for t in tokens).lstrip(".") == "":
        raise ScenarioError(f"--set {key!r}: expected path.to.field=VALUE")
    return tokens


def apply_override(data: dict, assignment: str) -> None:
    """Apply ``path.to.field=VALUE`` (VALUE parsed as YAML) to raw scenario data in place.

    List items are addressed by index (``vehicles[1]`` or ``vehicles.1``) or, for vehicles, by
    name (``vehicles.medusa.gains.k_gamma=0.4``).
    """
    if "=" not in assignment:
        raise ScenarioError(f"--set {assignment!r}: expected path.to.field=VALUE")
    key, raw = assignment.split("=", 1)
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        raise ScenarioError(f"--set {key}: the value {raw!r} is not valid YAML") from None
    tokens = _split_key(key.strip())
    node: Any = data
    walked = ""
    for i, tok in enumerate(tokens):
        last = i == len(tokens) - 1
        if isinstance(node, list):
            index = None
            if re.fullmatch(r"-?\d+", tok):
                index = int(tok)
            else:
                names = [x.get("name") if isinstance(x, dict) else None for x in node]
                if tok in names:
                    index = names.index(tok)
            if index is None or not -len(node) <= index < len(node):
                raise ScenarioError(
                    f"--set {key}: {walked or 'scenario'} has no item {tok!r} ({len(node)} item(s))"
                )
            walked += f"[{index}]"
            if last:
                node[index] = value
            else:
                node = node[index]
        elif isinstance(node, dict):
            if tok not in node:
                known = ", ".join(map(str, node)) or "none"
                raise ScenarioError(
                    f"--set {key}: {walked or 'scenario'} has no field {tok!r} (fields: {known})"
                )
            walked += ("." if walked else "") + tok
            if last:
                node[tok] = value
            else:
                node = node[tok]
        else:
            raise ScenarioError(f"--set {key}: {walked} is a value, not a group of fields")


def load_scenario(
    name_or_path: str,
    overrides: list[str] | None = None,
    *,
    seed: int | None = None,
    duration_s: float | None = None,
    faults: list[str] | None = None,
) -> Scenario:
    """A validated scenario: built-in or file, then ``--set`` overrides, seed, duration and
    ``--faults`` (preset names or YAML files) added to its ``faults``. Seed, duration and
    faults by keyword only: a test once passed ``150.0`` meaning the duration, and ran the
    whole mission with seed 150."""
    data, source = load_scenario_data(name_or_path)
    if overrides:
        # validate first so that override paths can rely on every default being present
        data = validate_scenario(data, source).model_dump(mode="json")
        for assignment in overrides:
            apply_override(data, assignment)
    if faults:
        from encircle.config.faults import load_faults

        data = validate_scenario(data, source).model_dump(mode="json")
        for item in faults:
            try:
                data["faults"] = list(data.get("faults") or []) + load_faults(item)
            except FaultError as exc:
                raise ScenarioError(str(exc)) from None
    if seed is not None:
        data["seed"] = seed
    if duration_s is not None:
        data["duration_s"] = duration_s
    base = FsPath(name_or_path).parent if FsPath(name_or_path).exists() else FsPath(".")
    if base != FsPath("."):
        _plugin_files_relative_to(data, base)
    scenario = validate_scenario(data, source)
    if scenario.spill is not None and scenario.spill.outline is not None:
        from encircle.io.outline import read_outline

        outline = FsPath(scenario.spill.outline)
        if not outline.is_absolute() and (base / outline).exists():
            outline = base / outline  # relative to the scenario file first (a run folder's copy)
        try:
            origin = scenario.world.origin
            read_outline(outline, (origin.lat, origin.lon) if origin else None)
        except OutlineError as exc:
            raise ScenarioError(f"spill.outline: {exc}") from None
        scenario.spill.outline = str(outline)
    from encircle.config.feasibility import check_feasibility

    check_feasibility(scenario)  # refuses what can never work; its warnings come with the run
    return scenario
